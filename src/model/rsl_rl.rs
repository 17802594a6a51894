//! Import of an rsl_rl actor (Isaac Gym / Isaac Lab `legged_gym` style
//! training) saved as safetensors.
//!
//! rsl_rl's `ActorCritic.actor` is an `nn.Sequential` of `Linear, ELU,
//! Linear, ELU, ..., Linear`, so its state dict holds `actor.0.weight`,
//! `actor.0.bias`, `actor.2.*`, `actor.4.*`, ... (even indices; the ELUs have
//! no parameters). Critic tensors and the action `std` are ignored. Export
//! from PyTorch with `safetensors.torch.save_file(policy.state_dict(), path)`
//! (or `{k: v.contiguous() for ...}`).

use std::path::Path;

use safetensors::SafeTensors;

use super::{Model, ModelError, ModelMeta, Role, Weights, read_f32};
use crate::mlp::{Activation, DenseLayer, DenseMlp};

/// Reads the actor of an rsl_rl state dict and wraps it as a model with this
/// project's contract metadata for `role` (observation scales, action
/// scale, default pose, joint order). The policy must have been trained on
/// this project's observation layout and scales.
pub fn import_actor(bytes: &[u8], role: Role, provenance: &str) -> Result<Model, ModelError> {
    let st = SafeTensors::deserialize(bytes).map_err(|e| ModelError::Container(e.to_string()))?;
    if let Some(n) = st.names().into_iter().find(|n| n.contains("normalizer")) {
        return Err(ModelError::Incompatible(format!(
            "{n}: empirical observation normalization is not supported; export a policy without it"
        )));
    }
    let mut layers = Vec::new();
    let mut index = 0;
    loop {
        let name = format!("actor.{index}.weight");
        let Ok(t) = st.tensor(&name) else { break };
        let shape = t.shape().to_vec();
        let [out_dim, in_dim] = shape[..] else {
            return Err(ModelError::Shape { name, expected: vec![0, 0], found: shape });
        };
        if let Some(prev) = layers.last().map(|l: &DenseLayer| l.out_dim)
            && prev != in_dim
        {
            return Err(ModelError::Shape { name, expected: vec![out_dim, prev], found: shape });
        }
        let weight = read_f32(&st, &name, &[out_dim, in_dim])?;
        let bias = read_f32(&st, &format!("actor.{index}.bias"), &[out_dim])?;
        layers.push(DenseLayer { in_dim, out_dim, weight, bias });
        index += 2;
    }
    if layers.is_empty() {
        return Err(ModelError::MissingTensor("actor.0.weight".into()));
    }
    let model = Model {
        meta: ModelMeta::contract(role, provenance),
        weights: Weights::F32(DenseMlp { layers, activation: Activation::Elu }),
    };
    model.check_compatible(role)?;
    Ok(model)
}

/// [`import_actor`] from a file.
pub fn import_actor_file(path: impl AsRef<Path>, role: Role, provenance: &str) -> Result<Model, ModelError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| ModelError::Io { path: path.to_owned(), source })?;
    import_actor(&bytes, role, provenance)
}
