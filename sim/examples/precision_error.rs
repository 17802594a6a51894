//! How far the int8 and bf16 networks are from the f32 one on the
//! observations an expert meets on the job: scoop_toss (f32) runs from the
//! approach expert's hand-over states (`sti::arrival_states`), approach
//! (`--role approach`) walks to cubes within 5 m, and every observation of
//! those rollouts goes through all three precisions. Prints
//! the mean and the largest |output - f32 output|, and the share of steps
//! where some joint's action differs by more than 0.1 (0.025 rad).
//!
//! Then the int8 error taken apart, in an f64 simulation of the int8
//! arithmetic: the weights' rounding alone, the activations' alone, and
//! each layer's of either alone (which layer to keep in higher precision),
//! and a second weight digit layer by layer.
//!
//! `cargo run -p scoop-sim --release --example precision_error -- [--models models/handover] [--episodes 200] [--role approach]`

use clap::Parser;
use scoop_toss::mlp::DenseMlp;
use scoop_toss::mlp::int8::QuantizedMlp;
use scoop_toss::model::{Model, Role, Weights};
use scoop_toss::observation::Observation;
use scoop_toss::policy::{PolicyNetwork, Precision};
use scoop_toss::robot::NUM_JOINTS;

#[derive(Parser)]
struct Args {
    /// Directory with approach and scoop_toss model files (f32 and int8).
    #[arg(long, default_value = "models/handover")]
    models: String,
    /// Approach episodes run for hand-over states (cubes within 1.5 m).
    #[arg(long, default_value_t = 200)]
    episodes: u64,
    /// Steps of scoop_toss recorded from each hand-over.
    #[arg(long, default_value_t = 150)]
    steps: usize,
    /// The network measured: scoop_toss (on its hand-over rollouts) or
    /// approach (on its own walks to cubes within 5 m, `--episodes` of
    /// them, up to 20 s each).
    #[arg(long, default_value = "scoop_toss")]
    role: String,
}

fn load(dir: &str, p: Precision, role: Role) -> PolicyNetwork {
    scoop_sim::load_network(std::path::Path::new(dir).join(p.file_name(role)), role, p).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    })
}

fn main() {
    let a = Args::parse();
    let role = Role::from_name(&a.role).filter(|r| *r != Role::Meta).unwrap_or_else(|| {
        eprintln!("--role {}: expected approach or scoop_toss", a.role);
        std::process::exit(2)
    });
    let seen = match role {
        Role::Approach => approach_walks(&a),
        _ => scoop_toss_handovers(&a),
    };
    let mut f32_net = load(&a.models, Precision::F32, role);
    for p in [Precision::Bf16, Precision::Int8] {
        let mut net = load(&a.models, p, role);
        let (mut sum, mut max, mut off) = (0.0f64, 0.0f32, 0usize);
        let (mut x, mut y) = ([0.0; NUM_JOINTS], [0.0; NUM_JOINTS]);
        for o in &seen {
            f32_net.run(o, &mut x);
            net.run(o, &mut y);
            let d: Vec<f32> = x.iter().zip(&y).map(|(a, b)| (a - b).abs()).collect();
            sum += d.iter().sum::<f32>() as f64 / NUM_JOINTS as f64;
            max = d.iter().fold(max, |m, v| m.max(*v));
            off += d.iter().any(|v| *v > 0.1) as usize;
        }
        println!(
            "{}: mean |action - f32| {:.4}, largest {:.3}, steps with a joint off by > 0.1: {:.1}%",
            p.name(),
            sum / seen.len().max(1) as f64,
            max,
            100.0 * off as f32 / seen.len().max(1) as f32
        );
    }
    breakdown(&a.models, role, &seen);
}

/// Every observation of scoop_toss (f32) run from the approach expert's
/// hand-over states.
fn scoop_toss_handovers(a: &Args) -> Vec<Observation> {
    let approach = load(&a.models, Precision::F32, Role::Approach);
    let mut net = load(&a.models, Precision::F32, Role::ScoopToss);
    let states = scoop_sim::starts::sti::arrival_states(&approach, (0.045, 0.2, 0.33), 1.5, a.episodes, 20.0, 7000);
    let mut seen = Vec::new();
    for s in &states {
        let mut w = scoop_sim::World::new(scoop_sim::SceneConfig::default(), 0);
        w.restore(s);
        w.start_fresh_episode();
        let mut info = w.current_info();
        let mut act = [0.0; NUM_JOINTS];
        for _ in 0..a.steps {
            seen.push(info.observation);
            net.run(&info.observation, &mut act);
            info = w.step(&act);
            if info.fallen {
                break;
            }
        }
    }
    println!("{} observations from {} hand-overs", seen.len(), states.len());
    seen
}

/// Every observation of approach (f32) walking from the default pose to a
/// cube within 5 m, one episode per seed, until it arrives, falls or 20 s.
fn approach_walks(a: &Args) -> Vec<Observation> {
    let mut net = load(&a.models, Precision::F32, Role::Approach);
    let scene = scoop_sim::tasks::approach::Approach::new(Default::default()).scene_with_radius(5.0);
    let rule = scoop_sim::tasks::approach::Arrival::fixed(0.045, 0.2, 0.33);
    let mut seen = Vec::new();
    for seed in 7000..7000 + a.episodes {
        let mut w = scoop_sim::World::new(scene.clone(), seed);
        let mut info = w.current_info();
        let mut act = [0.0; NUM_JOINTS];
        for _ in 0..1000 {
            seen.push(info.observation);
            if info.fallen || info.target.is_some_and(|i| rule.reached_in(0, &w, i, &info.state.q)) {
                break;
            }
            net.run(&info.observation, &mut act);
            info = w.step(&act);
        }
    }
    println!("{} observations from {} approach walks", seen.len(), a.episodes);
    seen
}

/// The int8 error by source: [`simulate`] with the weights' and the
/// activations' rounding switched on layer by layer.
fn breakdown(dir: &str, role: Role, seen: &[Observation]) {
    let path = std::path::Path::new(dir).join(Precision::F32.file_name(role));
    let model = Model::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let Weights::F32(net) = &model.weights else { panic!("{}: not f32", path.display()) };
    let q1 = QuantizedMlp::quantize(net);
    let q = q1.dequantize();
    // Every layer's weights with their second digit; a row picks the layers.
    let mut q2 = q1.clone();
    for (l, f) in q2.layers.iter_mut().zip(&net.layers) {
        l.add_weight_residual(f);
    }
    let q2 = q2.dequantize();
    let inputs: Vec<[f32; scoop_toss::observation::OBS_DIM]> = seen
        .iter()
        .map(|o| {
            let mut x = [0.0; scoop_toss::observation::OBS_DIM];
            model.meta.obs.apply(o, &mut x);
            x
        })
        .collect();
    let n = net.layers.len();
    let all = (1u32 << n) - 1;
    // (name, weights rounded, inputs rounded, inputs with two digits,
    // weights with two digits)
    let mut rows: Vec<(String, u32, u32, u32, u32)> = vec![
        ("all (int8 as shipped)".into(), all, all, 1, 0),
        ("weights only".into(), all, 0, 0, 0),
        ("activations only".into(), 0, all, 1, 0),
    ];
    for k in 0..n {
        rows.push((format!("layer {k} weights only"), 1 << k, 0, 0, 0));
        rows.push((format!("layer {k} input activations only"), 0, 1 << k, 1, 0));
        rows.push((format!("all but layer {k} (weights and input)"), all & !(1 << k), all & !(1 << k), 1, 0));
    }
    for k in 1..n {
        rows.push((format!("all, layers 0 and {k} inputs with two digits"), all, all, 1 | (1 << k), 0));
    }
    rows.push(("all, every input with two digits".into(), all, all, all, 0));
    for k in 0..n {
        rows.push((format!("all, inputs 0 and 2, layer {k} weights two digits"), all, all, 0b101, 1 << k));
    }
    println!("int8 error by source (f64 simulation, {} observations):", inputs.len());
    for (name, wq, aq, two, w2) in rows {
        let (mut sum, mut off) = (0.0f64, 0usize);
        for x in &inputs {
            let r = simulate(net, (&q, &q2), x, (0, 0), 0, 0);
            let y = simulate(net, (&q, &q2), x, (wq, w2), aq, two);
            let d: Vec<f64> = r.iter().zip(&y).map(|(a, b)| (a - b).abs()).collect();
            sum += d.iter().sum::<f64>() / d.len() as f64;
            off += d.iter().any(|v| *v > 0.1) as usize;
        }
        println!(
            "  {name:48} mean |action - f32| {:.4}, steps with a joint off by > 0.1: {:.1}%",
            sum / inputs.len().max(1) as f64,
            100.0 * off as f64 / inputs.len().max(1) as f64
        );
    }
}

/// The network on `x` in f64, layer k's weights rounded as int8 (per output
/// channel, `q.0`) where bit k of `wq.0` is set, with their second digit
/// (`q.1`) where bit k of `wq.1` is, and its input activations
/// rounded as the int8 kernel rounds them (u8 over the range with 0, per
/// call; a second digit for the rounding residual where bit k of `two` is,
/// as the kernel does for the network input) where bit k of `aq` is.
fn simulate(net: &DenseMlp, q: (&DenseMlp, &DenseMlp), x: &[f32], wq: (u32, u32), aq: u32, two: u32) -> Vec<f64> {
    let mut a: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    for (k, ((l, lq), lq2)) in net.layers.iter().zip(&q.0.layers).zip(&q.1.layers).enumerate() {
        if aq & (1 << k) != 0 {
            let lo = a.iter().fold(0.0f64, |m, &v| m.min(v));
            let hi = a.iter().fold(0.0f64, |m, &v| m.max(v));
            let s = if hi > lo { (hi - lo) / 255.0 } else { 1.0 };
            let z = (-lo / s).round();
            for v in &mut a {
                let d = ((*v / s).round() + z).clamp(0.0, 255.0) - z;
                let r = if two & (1 << k) != 0 {
                    ((*v - d * s) / (s / 127.0)).round().clamp(-127.0, 127.0) * s / 127.0
                } else {
                    0.0
                };
                *v = d * s + r;
            }
        }
        let w = if wq.1 & (1 << k) != 0 {
            &lq2.weight
        } else if wq.0 & (1 << k) != 0 {
            &lq.weight
        } else {
            &l.weight
        };
        let mut y: Vec<f64> = (0..l.out_dim)
            .map(|o| {
                let row = &w[o * l.in_dim..(o + 1) * l.in_dim];
                row.iter().zip(&a).map(|(&w, &v)| w as f64 * v).sum::<f64>() + l.bias[o] as f64
            })
            .collect();
        if k + 1 < net.layers.len() {
            for v in &mut y {
                *v = if *v > 0.0 { *v } else { v.exp_m1() };
            }
        }
        a = y;
    }
    a
}
