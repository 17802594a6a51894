//! Quantizing an f32 model file to int8, and measuring what it costs on
//! observations.

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};

use crate::mlp::int8::QuantizedMlp;
use crate::model::{Model, ModelError, Weights};
use crate::observation::{Observation, RobotState, build_observation};
use crate::policy::PolicyNetwork;
use crate::robot::{DEFAULT_POSE, NUM_JOINTS};

/// The int8 model of an f32 model: per-output-channel symmetric weights,
/// same metadata, provenance extended. The network input gets two digits
/// ([`crate::mlp::int8::QuantizedLayer::two_digit_input`]); so does each
/// hidden layer's input where that cuts the mean output error over
/// `calibration` by at least [`TWO_DIGIT_GAIN`] (layers tried first to
/// last, each against the choice so far).
pub fn quantize_model(model: &Model, calibration: &[Observation]) -> Result<Model, ModelError> {
    let mut q = int8_model(model, QuantizedMlp::quantize(f32_net(model)?), String::new());
    let mut err = output_error(model, &q, calibration)?.mean;
    for k in 1..q.weights.dims().len() - 1 {
        let mut trial = q.clone();
        let Weights::Int8(t) = &mut trial.weights else { unreachable!("quantized above") };
        t.layers[k].two_digit_input = true;
        let e = output_error(model, &trial, calibration)?.mean;
        if e <= err * (1.0 - TWO_DIGIT_GAIN) {
            (q, err) = (trial, e);
        }
    }
    let Weights::Int8(chosen) = q.weights else { unreachable!("quantized above") };
    Ok(int8_model(model, chosen, format!("chosen over {} observations", calibration.len())))
}

/// The int8 model of an f32 model with two input digits exactly for the
/// layers `two_digit_inputs` (indices from 0, the network input's layer).
pub fn quantize_model_with(model: &Model, two_digit_inputs: &[usize]) -> Result<Model, ModelError> {
    let mut q = QuantizedMlp::quantize(f32_net(model)?);
    if let Some(&k) = two_digit_inputs.iter().find(|&&k| k >= q.layers.len()) {
        return Err(ModelError::Incompatible(format!("layer {k}: the network has {} layers", q.layers.len())));
    }
    for (k, l) in q.layers.iter_mut().enumerate() {
        l.two_digit_input = two_digit_inputs.contains(&k);
    }
    Ok(int8_model(model, q, "as asked".into()))
}

/// `q` (an int8 model of `model`) with a second digit for the weights of
/// the layers `layers` ([`crate::mlp::int8::QuantizedLayer::weight_residual`]),
/// the provenance saying so. For layers whose rows hold a few weights far
/// larger than the rest; the mean output error over observations does not
/// show them (a DART refit's int8 file with the same mean error as the
/// shipped one put joints off by more than 0.1 on 7 times as many steps),
/// so the layers are named, not chosen here.
pub fn with_weight_digits(model: &Model, mut q: Model, layers: &[usize]) -> Result<Model, ModelError> {
    let net = f32_net(model)?;
    let Weights::Int8(t) = &mut q.weights else {
        return Err(ModelError::Incompatible("the model to add weight digits to is not int8".into()));
    };
    if t.layers.len() != net.layers.len() {
        return Err(ModelError::Incompatible(format!(
            "{} int8 layers against {} f32 layers",
            t.layers.len(),
            net.layers.len()
        )));
    }
    if let Some(&k) = layers.iter().find(|&&k| k >= t.layers.len()) {
        return Err(ModelError::Incompatible(format!("layer {k}: the network has {} layers", t.layers.len())));
    }
    for &k in layers {
        t.layers[k].add_weight_residual(&net.layers[k]);
    }
    let digits = t.weight_digits();
    q.meta.provenance = format!("{}; weight digits per layer {digits:?}", q.meta.provenance);
    Ok(q)
}

/// The f32 network of a model to quantize.
fn f32_net(model: &Model) -> Result<&crate::mlp::DenseMlp, ModelError> {
    match &model.weights {
        Weights::F32(net) => Ok(net),
        Weights::Int8(_) => Err(ModelError::Incompatible("the model is already int8".into())),
    }
}

/// `model`'s metadata around the int8 network `q`, the provenance saying
/// how its input digits were picked (`how`).
fn int8_model(model: &Model, q: QuantizedMlp, how: String) -> Model {
    let mut meta = model.meta.clone();
    meta.provenance = format!(
        "{} | quantized to int8 (per-output-channel symmetric weights; input digits per layer {:?}, {how})",
        meta.provenance,
        q.input_digits()
    );
    Model { meta, weights: Weights::Int8(q) }
}

/// A hidden layer's input gets a second digit where that cuts the mean
/// output error by at least this share (it costs one more pass over the
/// layer's weights).
pub const TWO_DIGIT_GAIN: f32 = 0.25;

/// Output difference between two models of one role over observations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputError {
    /// Largest absolute difference of any output.
    pub max: f32,
    /// Mean absolute difference over all outputs.
    pub mean: f32,
    /// Largest output magnitude of the reference (for scale).
    pub reference_max: f32,
    /// Observations evaluated.
    pub samples: usize,
}

/// Runs both models on every observation and compares their outputs.
pub fn output_error(reference: &Model, other: &Model, observations: &[Observation]) -> Result<OutputError, ModelError> {
    let role = reference.meta.role;
    let mut a = PolicyNetwork::new(reference, role)?;
    let mut b = PolicyNetwork::new(other, role)?;
    let n = role.out_dim();
    let (mut oa, mut ob) = (vec![0.0f32; n], vec![0.0f32; n]);
    let (mut max, mut sum, mut reference_max) = (0.0f32, 0.0f64, 0.0f32);
    for obs in observations {
        a.run(obs, &mut oa);
        b.run(obs, &mut ob);
        for (x, y) in oa.iter().zip(&ob) {
            max = max.max((x - y).abs());
            sum += (x - y).abs() as f64;
            reference_max = reference_max.max(x.abs());
        }
    }
    let count = (observations.len() * n).max(1);
    Ok(OutputError { max, mean: (sum / count as f64) as f32, reference_max, samples: observations.len() })
}

/// Observations a walking robot plausibly produces: small tilt, body rates
/// around 0.5 rad/s, joints within ~0.3 rad of the default pose, targets
/// within 5 m. For quantization error reports when no recording is at hand.
pub fn synthetic_observations(n: usize, seed: u64) -> Vec<Observation> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let normal = |s: f32| Normal::new(0.0f32, s).expect("finite std");
    let (tilt, rate, acc, joint, vel, act) =
        (normal(0.05), normal(0.5), normal(1.0), normal(0.3), normal(2.0), normal(0.5));
    (0..n)
        .map(|_| {
            let (roll, pitch, yaw) = (
                tilt.sample(&mut rng),
                tilt.sample(&mut rng),
                rng.random_range(-core::f32::consts::PI..core::f32::consts::PI),
            );
            let q = nalgebra::UnitQuaternion::from_euler_angles(roll, pitch, yaw);
            let mut state = RobotState {
                orientation: [q.w, q.i, q.j, q.k],
                gyro: [rate.sample(&mut rng), rate.sample(&mut rng), rate.sample(&mut rng)],
                accel: [acc.sample(&mut rng), acc.sample(&mut rng), 9.81 + acc.sample(&mut rng)],
                q: DEFAULT_POSE,
                dq: [0.0; NUM_JOINTS],
            };
            for j in 0..NUM_JOINTS {
                state.q[j] += joint.sample(&mut rng);
                state.dq[j] = vel.sample(&mut rng);
            }
            let prev: [f32; NUM_JOINTS] = core::array::from_fn(|_| act.sample(&mut rng));
            let r = 5.0 * rng.random::<f32>().sqrt();
            let a = rng.random_range(-core::f32::consts::PI..core::f32::consts::PI);
            build_observation(&state, &prev, &[r * a.cos(), r * a.sin(), -0.3])
        })
        .collect()
}
