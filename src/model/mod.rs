//! Model files: one self-describing safetensors file per network.
//!
//! Tensors (row-major, PyTorch `nn.Linear` layout):
//!
//! | name                     | f32 file     | int8 file        |
//! |--------------------------|--------------|------------------|
//! | `layers.{k}.weight`      | F32 `[out, in]` | I8 `[out, in]`    |
//! | `layers.{k}.weight_scale`| -            | F32 `[out]`      |
//! | `layers.{k}.bias`        | F32 `[out]`  | F32 `[out]`      |
//!
//! Metadata (the safetensors `__metadata__` string map; JSON for arrays):
//! `format` = `scoop-toss-mlp`, `format_version` = `1`, `role`
//! (`approach` | `scoop_toss` | `meta`), `dims` (e.g. `[49,256,128,64,12]`),
//! `activation` (`elu`), `precision` (`f32` | `int8`), `obs_scale` (49
//! floats), `obs_clip`, `action_scale`, `default_pose` (12 floats),
//! `joint_order` (12 names), `provenance` (free text: how it was trained),
//! for int8 files `input_digits` (per layer 1 or 2: how many u8 digits its
//! input is rounded to, [`QuantizedLayer::two_digit_input`]; a file without
//! it has 2 for the first layer and 1 for the rest), for int8 files whose
//! weights have a second digit in some layer `weight_digits` (per layer 1
//! or 2, [`QuantizedLayer::weight_residual`]; each layer with 2 has an I8
//! `[out, in]` tensor `layers.{k}.weight_residual`; a file without the entry
//! has one digit everywhere), and `content_hash` (`sha256:` + hex over
//! every other metadata entry and every tensor, see [`content_hash`]).
//!
//! Loading checks all of it and refuses a bad file with a [`ModelError`]
//! that names the problem; it never panics and never builds a network from
//! weights it could not verify.

pub mod rsl_rl;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use safetensors::SafeTensors;
use safetensors::tensor::{Dtype, TensorView};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::mlp::int8::{QuantizedLayer, QuantizedMlp};
use crate::mlp::{Activation, DenseLayer, DenseMlp};
use crate::observation::{OBS_DIM, ObservationScales};
use crate::robot::{ACTION_SCALE, DEFAULT_POSE, JOINT_NAMES, NUM_JOINTS};

/// Value of the `format` metadata entry.
pub const FORMAT: &str = "scoop-toss-mlp";
/// The format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// Widest layer accepted (guards against absurd shapes in a corrupt file).
pub const MAX_WIDTH: usize = 4096;

/// What a network does in the hierarchy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// pi_approach: walks the scoop to the target.
    Approach,
    /// pi_scoop_toss: scoops the target and tosses it into the tray.
    ScoopToss,
    /// pi_meta: 2 logits choosing the expert.
    Meta,
}

/// The hidden layers of every network (paper: 256, 128, 64, ELU): the
/// shape the kernels are tuned for, the trainers build and the bench runs.
pub const HIDDEN: [usize; 3] = [256, 128, 64];

impl Role {
    /// The layer widths of this role's network: the observation, [`HIDDEN`],
    /// the output.
    pub fn dims(self) -> [usize; 5] {
        [crate::observation::OBS_DIM, HIDDEN[0], HIDDEN[1], HIDDEN[2], self.out_dim()]
    }

    /// Output width the role requires.
    pub fn out_dim(self) -> usize {
        match self {
            Role::Approach | Role::ScoopToss => NUM_JOINTS,
            Role::Meta => 2,
        }
    }

    /// Name as written in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Role::Approach => "approach",
            Role::ScoopToss => "scoop_toss",
            Role::Meta => "meta",
        }
    }

    /// Parses [`Role::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        [Role::Approach, Role::ScoopToss, Role::Meta].into_iter().find(|r| r.name() == s)
    }
}

/// Weights of a model, in the precision the file holds.
#[derive(Clone, Debug, PartialEq)]
pub enum Weights {
    /// Plain f32 weights.
    F32(DenseMlp),
    /// int8 weights with per-output-channel scales.
    Int8(QuantizedMlp),
}

impl Weights {
    /// Layer widths, input first.
    pub fn dims(&self) -> Vec<usize> {
        let (ins, last): (Vec<usize>, Option<usize>) = match self {
            Weights::F32(n) => (n.layers.iter().map(|l| l.in_dim).collect(), n.layers.last().map(|l| l.out_dim)),
            Weights::Int8(n) => (n.layers.iter().map(|l| l.in_dim).collect(), n.layers.last().map(|l| l.out_dim)),
        };
        ins.into_iter().chain(last).collect()
    }

    /// `"f32"` or `"int8"`.
    pub fn precision(&self) -> &'static str {
        match self {
            Weights::F32(_) => "f32",
            Weights::Int8(_) => "int8",
        }
    }
}

/// Everything in a model file besides the weights.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelMeta {
    /// The network's role.
    pub role: Role,
    /// Observation scales and clip the network was trained with.
    pub obs: ObservationScales,
    /// Action scale the network was trained with.
    pub action_scale: f32,
    /// Default pose the actions are relative to.
    pub default_pose: [f32; NUM_JOINTS],
    /// Joint order of the action and observation vectors.
    pub joint_order: Vec<String>,
    /// How the weights came to be (trainer, steps, seed, date, ...).
    pub provenance: String,
}

impl ModelMeta {
    /// Metadata with this project's contract values.
    pub fn contract(role: Role, provenance: impl Into<String>) -> Self {
        Self {
            role,
            obs: ObservationScales::default(),
            action_scale: ACTION_SCALE,
            default_pose: DEFAULT_POSE,
            joint_order: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            provenance: provenance.into(),
        }
    }
}

/// A loaded (verified) or to-be-written model.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Metadata.
    pub meta: ModelMeta,
    /// Weights.
    pub weights: Weights,
}

/// Why a model file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not parseable as safetensors (truncated, corrupt header, ...).
    #[error("not a valid safetensors file (truncated or corrupt?): {0}")]
    Container(String),
    /// A safetensors file, but not one of ours.
    #[error("unknown format {found:?} (expected {FORMAT:?})")]
    UnknownFormat {
        /// The `format` entry found, if any.
        found: Option<String>,
    },
    /// Our format, another version.
    #[error("unsupported format version {found:?} (this build reads version {FORMAT_VERSION})")]
    UnsupportedVersion {
        /// The `format_version` entry found.
        found: String,
    },
    /// A required metadata entry is absent.
    #[error("missing metadata entry {0:?}")]
    MissingMetadata(&'static str),
    /// A metadata entry does not parse or is out of range.
    #[error("bad metadata entry {key:?}: {reason}")]
    BadMetadata {
        /// The entry.
        key: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The stored hash does not match the content.
    #[error("content hash mismatch: file says {stored}, content is {computed} (file modified or corrupt)")]
    HashMismatch {
        /// Hash in the file.
        stored: String,
        /// Hash of what was read.
        computed: String,
    },
    /// A tensor the architecture needs is absent.
    #[error("missing tensor {0:?}")]
    MissingTensor(String),
    /// A tensor nobody asked for (a different network or a mix-up).
    #[error("unexpected tensor {0:?}")]
    UnexpectedTensor(String),
    /// A tensor of the wrong shape.
    #[error("tensor {name:?} has shape {found:?}, expected {expected:?}")]
    Shape {
        /// Tensor name.
        name: String,
        /// Expected shape.
        expected: Vec<usize>,
        /// Shape in the file.
        found: Vec<usize>,
    },
    /// A tensor of the wrong element type.
    #[error("tensor {name:?} has dtype {found}, expected {expected}")]
    Dtype {
        /// Tensor name.
        name: String,
        /// Expected type.
        expected: String,
        /// Type in the file.
        found: String,
    },
    /// A NaN or infinite value (or a non-positive scale).
    #[error("tensor {name:?} element {index} is {value} (weights must be finite, scales positive)")]
    BadValue {
        /// Tensor name.
        name: String,
        /// Flat element index.
        index: usize,
        /// The value.
        value: f32,
    },
    /// Loadable, but not for this robot or this slot of the hierarchy.
    #[error("incompatible model: {0}")]
    Incompatible(String),
}

impl Model {
    /// Reads and verifies a model file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io { path: path.to_owned(), source })?;
        Self::from_bytes(&bytes)
    }

    /// Parses and verifies a model from the bytes of a file.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ModelError> {
        let st = SafeTensors::deserialize(bytes).map_err(|e| ModelError::Container(e.to_string()))?;
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| ModelError::Container(e.to_string()))?;
        let md = header.metadata().clone().unwrap_or_default();

        let format = md.get("format").cloned();
        if format.as_deref() != Some(FORMAT) {
            return Err(ModelError::UnknownFormat { found: format });
        }
        let version = get(&md, "format_version")?;
        if version.trim() != FORMAT_VERSION.to_string() {
            return Err(ModelError::UnsupportedVersion { found: version.to_owned() });
        }
        let stored = get(&md, "content_hash")?.to_owned();
        let computed = content_hash(&md, &st);
        if stored != computed {
            return Err(ModelError::HashMismatch { stored, computed });
        }

        let role =
            Role::from_name(get(&md, "role")?).ok_or_else(|| bad("role", "expected approach, scoop_toss or meta"))?;
        let dims: Vec<usize> = json(&md, "dims")?;
        if dims.len() < 2 || dims.iter().any(|&d| d == 0 || d > MAX_WIDTH) {
            return Err(bad("dims", format!("{dims:?}: need at least 2 widths in 1..={MAX_WIDTH}")));
        }
        let activation: Activation = serde_json::from_value(serde_json::Value::String(get(&md, "activation")?.into()))
            .map_err(|_| bad("activation", "expected \"elu\""))?;
        let scale: Vec<f32> = json(&md, "obs_scale")?;
        if scale.len() != dims[0] || scale.iter().any(|s| !s.is_finite()) {
            return Err(bad("obs_scale", format!("need {} finite values, got {}", dims[0], scale.len())));
        }
        let clip: f32 = json(&md, "obs_clip")?;
        if !(clip.is_finite() && clip > 0.0) {
            return Err(bad("obs_clip", format!("{clip} is not a positive finite number")));
        }
        let action_scale: f32 = json(&md, "action_scale")?;
        if !(action_scale.is_finite() && action_scale > 0.0) {
            return Err(bad("action_scale", format!("{action_scale} is not a positive finite number")));
        }
        let pose: Vec<f32> = json(&md, "default_pose")?;
        let default_pose: [f32; NUM_JOINTS] = pose
            .as_slice()
            .try_into()
            .ok()
            .filter(|p: &[f32; NUM_JOINTS]| p.iter().all(|v| v.is_finite()))
            .ok_or_else(|| bad("default_pose", format!("need {NUM_JOINTS} finite values, got {}", pose.len())))?;
        let joint_order: Vec<String> = json(&md, "joint_order")?;
        let provenance = md.get("provenance").cloned().unwrap_or_default();

        let weights = match get(&md, "precision")? {
            "f32" => Weights::F32(read_f32_layers(&st, &dims, activation)?),
            "int8" => {
                let mut net = read_int8_layers(&st, &dims, activation)?;
                if let Some(digits) = layer_digits(&md, "input_digits", net.layers.len())? {
                    for (l, d) in net.layers.iter_mut().zip(digits) {
                        l.two_digit_input = d == 2;
                    }
                }
                if let Some(digits) = layer_digits(&md, "weight_digits", net.layers.len())? {
                    for (k, (l, d)) in net.layers.iter_mut().zip(digits).enumerate() {
                        if d == 2 {
                            l.weight_residual =
                                Some(read_i8(&st, &format!("layers.{k}.weight_residual"), &[l.out_dim, l.in_dim])?);
                        }
                    }
                }
                Weights::Int8(net)
            }
            other => return Err(bad("precision", format!("{other:?}: expected f32 or int8"))),
        };
        let expected: usize = dims.len() - 1;
        let names = match &weights {
            Weights::F32(_) => layer_tensor_names(expected, None),
            Weights::Int8(net) => layer_tensor_names(expected, Some(&net.weight_digits())),
        };
        if st.len() != names.len() {
            let known = |n: &str| names.iter().any(|k| k == n);
            let extra = st.names().into_iter().find(|n| !known(n)).unwrap_or("?").to_owned();
            return Err(ModelError::UnexpectedTensor(extra));
        }
        let meta = ModelMeta {
            role,
            obs: ObservationScales { scale, clip },
            action_scale,
            default_pose,
            joint_order,
            provenance,
        };
        Ok(Model { meta, weights })
    }

    /// Serializes to the bytes of a file (computing the content hash).
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let mut md: HashMap<String, String> = HashMap::new();
        let m = &self.meta;
        md.insert("format".into(), FORMAT.into());
        md.insert("format_version".into(), FORMAT_VERSION.to_string());
        md.insert("role".into(), m.role.name().into());
        md.insert("dims".into(), to_json(&self.weights.dims()));
        md.insert("activation".into(), "elu".into());
        md.insert("precision".into(), self.weights.precision().into());
        md.insert("obs_scale".into(), to_json(&m.obs.scale));
        md.insert("obs_clip".into(), to_json(&m.obs.clip));
        md.insert("action_scale".into(), to_json(&m.action_scale));
        md.insert("default_pose".into(), to_json(&m.default_pose));
        md.insert("joint_order".into(), to_json(&m.joint_order));
        md.insert("provenance".into(), m.provenance.clone());

        let mut tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
        match &self.weights {
            Weights::F32(net) => {
                for (k, l) in net.layers.iter().enumerate() {
                    tensors.push((
                        format!("layers.{k}.weight"),
                        Dtype::F32,
                        vec![l.out_dim, l.in_dim],
                        f32_bytes(&l.weight),
                    ));
                    tensors.push((format!("layers.{k}.bias"), Dtype::F32, vec![l.out_dim], f32_bytes(&l.bias)));
                }
            }
            Weights::Int8(net) => {
                md.insert("input_digits".into(), to_json(&net.input_digits()));
                // Only where a layer has them, so a file with one digit
                // everywhere is written as before.
                if net.layers.iter().any(|l| l.weight_residual.is_some()) {
                    md.insert("weight_digits".into(), to_json(&net.weight_digits()));
                }
                for (k, l) in net.layers.iter().enumerate() {
                    let q = l.weight.iter().map(|&v| v as u8).collect();
                    tensors.push((format!("layers.{k}.weight"), Dtype::I8, vec![l.out_dim, l.in_dim], q));
                    if let Some(r) = &l.weight_residual {
                        let r = r.iter().map(|&v| v as u8).collect();
                        tensors.push((format!("layers.{k}.weight_residual"), Dtype::I8, vec![l.out_dim, l.in_dim], r));
                    }
                    tensors.push((
                        format!("layers.{k}.weight_scale"),
                        Dtype::F32,
                        vec![l.out_dim],
                        f32_bytes(&l.scale),
                    ));
                    tensors.push((format!("layers.{k}.bias"), Dtype::F32, vec![l.out_dim], f32_bytes(&l.bias)));
                }
            }
        }
        let views: Vec<(String, TensorView<'_>)> = tensors
            .iter()
            .map(|(n, d, s, b)| TensorView::new(*d, s.clone(), b).map(|v| (n.clone(), v)))
            .collect::<Result<_, _>>()
            .map_err(|e| ModelError::Container(e.to_string()))?;
        // Hash exactly what a reader will see: serialize once without the
        // hash, parse it back, hash, then write the final file.
        let draft = safetensors::serialize(views.clone(), Some(md.clone()))
            .map_err(|e| ModelError::Container(e.to_string()))?;
        let st = SafeTensors::deserialize(&draft).map_err(|e| ModelError::Container(e.to_string()))?;
        md.insert("content_hash".into(), content_hash(&md, &st));
        let bytes = safetensors::serialize(views, Some(md)).map_err(|e| ModelError::Container(e.to_string()))?;
        sorted_header(bytes)
    }

    /// Writes the file atomically (temporary file + rename), so a crash
    /// never leaves a half-written model where a good one was.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        let path = path.as_ref();
        let bytes = self.to_bytes()?;
        let io = |source| ModelError::Io { path: path.to_owned(), source };
        let tmp = path.with_extension("safetensors.tmp");
        std::fs::write(&tmp, &bytes).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// The stored content hash of this model (as [`Model::to_bytes`] writes it).
    pub fn content_hash(&self) -> Result<String, ModelError> {
        let bytes = self.to_bytes()?;
        let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| ModelError::Container(e.to_string()))?;
        Ok(header.metadata().as_ref().and_then(|m| m.get("content_hash").cloned()).unwrap_or_default())
    }

    /// Checks this model can run on this robot in the slot `role`: the
    /// role, input/output widths, joint order, default pose and action
    /// scale must match the contract ([`crate::robot`]).
    pub fn check_compatible(&self, role: Role) -> Result<(), ModelError> {
        let m = &self.meta;
        let inc = |s: String| Err(ModelError::Incompatible(s));
        if m.role != role {
            return inc(format!("file is a {} network, the slot needs {}", m.role.name(), role.name()));
        }
        let dims = self.weights.dims();
        if dims[0] != OBS_DIM || dims[dims.len() - 1] != role.out_dim() {
            return inc(format!("dims {dims:?}: a {} network maps {OBS_DIM} -> {}", role.name(), role.out_dim()));
        }
        if m.joint_order.iter().map(String::as_str).ne(JOINT_NAMES.iter().copied()) {
            return inc(format!("joint order {:?} differs from the robot's {:?}", m.joint_order, JOINT_NAMES));
        }
        if m.default_pose.iter().zip(&DEFAULT_POSE).any(|(a, b)| (a - b).abs() > 1e-6) {
            return inc(format!("default pose {:?} differs from the robot's {:?}", m.default_pose, DEFAULT_POSE));
        }
        if (m.action_scale - ACTION_SCALE).abs() > 1e-6 {
            return inc(format!("action scale {} differs from the robot's {ACTION_SCALE}", m.action_scale));
        }
        Ok(())
    }
}

fn get<'a>(md: &'a HashMap<String, String>, key: &'static str) -> Result<&'a str, ModelError> {
    md.get(key).map(String::as_str).ok_or(ModelError::MissingMetadata(key))
}

/// Rewrites a safetensors header with its keys sorted. The metadata is a
/// `HashMap`, so the writer's key order changes from run to run: the same
/// model would give different bytes (and a spurious diff in version
/// control) on every export. Tensor data and offsets are untouched.
fn sorted_header(bytes: Vec<u8>) -> Result<Vec<u8>, ModelError> {
    use std::collections::BTreeMap;
    let bad = |e: String| ModelError::Container(format!("re-reading the written header: {e}"));
    let n =
        u64::from_le_bytes(bytes.get(..8).ok_or_else(|| bad("short".into()))?.try_into().expect("8 bytes")) as usize;
    let header = bytes.get(8..8 + n).ok_or_else(|| bad("truncated".into()))?;
    let mut map: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(header).map_err(|e| bad(e.to_string()))?;
    if let Some(md) = map.remove("__metadata__") {
        let md: BTreeMap<String, String> = serde_json::from_value(md).map_err(|e| bad(e.to_string()))?;
        map.insert("__metadata__".into(), serde_json::to_value(md).map_err(|e| bad(e.to_string()))?);
    }
    let mut out = serde_json::to_vec(&map).map_err(|e| bad(e.to_string()))?;
    // The format pads the header with spaces to a multiple of 8.
    out.resize(out.len().next_multiple_of(8), b' ');
    let mut file = Vec::with_capacity(8 + out.len() + bytes.len() - 8 - n);
    file.extend_from_slice(&(out.len() as u64).to_le_bytes());
    file.extend_from_slice(&out);
    file.extend_from_slice(&bytes[8 + n..]);
    Ok(file)
}

fn json<T: serde::de::DeserializeOwned>(md: &HashMap<String, String>, key: &'static str) -> Result<T, ModelError> {
    serde_json::from_str(get(md, key)?).map_err(|e| bad(key, e.to_string()))
}

fn to_json<T: Serialize + ?Sized>(v: &T) -> String {
    serde_json::to_string(v).expect("plain data serializes")
}

fn bad(key: &'static str, reason: impl Into<String>) -> ModelError {
    ModelError::BadMetadata { key, reason: reason.into() }
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The tensors a file of `layers` layers holds: f32 (`None`) or int8 with
/// these weight digits per layer.
fn layer_tensor_names(layers: usize, int8_weight_digits: Option<&[u8]>) -> Vec<String> {
    (0..layers)
        .flat_map(|k| {
            let mut v = vec![format!("layers.{k}.weight"), format!("layers.{k}.bias")];
            if let Some(digits) = int8_weight_digits {
                v.push(format!("layers.{k}.weight_scale"));
                if digits[k] == 2 {
                    v.push(format!("layers.{k}.weight_residual"));
                }
            }
            v
        })
        .collect()
}

/// `sha256:` + hex digest over every metadata entry except `content_hash`
/// (sorted by key, `key \0 value \0`) and every tensor (sorted by name,
/// `name \0 dtype \0`, shape as little-endian u64s, then the raw bytes).
pub fn content_hash(md: &HashMap<String, String>, st: &SafeTensors<'_>) -> String {
    let mut h = Sha256::new();
    let sorted: BTreeMap<&String, &String> = md.iter().filter(|(k, _)| k.as_str() != "content_hash").collect();
    for (k, v) in sorted {
        h.update(k.as_bytes());
        h.update([0]);
        h.update(v.as_bytes());
        h.update([0]);
    }
    let mut names = st.names();
    names.sort_unstable();
    for name in names {
        let t = st.tensor(name).expect("name listed by the container");
        h.update(name.as_bytes());
        h.update([0]);
        h.update(format!("{:?}", t.dtype()).as_bytes());
        h.update([0]);
        for &d in t.shape() {
            h.update((d as u64).to_le_bytes());
        }
        h.update(t.data());
    }
    let digest = h.finalize();
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    format!("sha256:{hex}")
}

/// Reads a tensor as f32, checking dtype, shape and finiteness.
pub(crate) fn read_f32(st: &SafeTensors<'_>, name: &str, shape: &[usize]) -> Result<Vec<f32>, ModelError> {
    let t = tensor(st, name, shape)?;
    let values: Vec<f32> = match t.dtype() {
        Dtype::F32 => t.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect(),
        Dtype::F64 => {
            t.data().chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8-byte chunk")) as f32).collect()
        }
        other => {
            return Err(ModelError::Dtype { name: name.into(), expected: "F32".into(), found: format!("{other:?}") });
        }
    };
    if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ModelError::BadValue { name: name.into(), index, value });
    }
    Ok(values)
}

fn tensor<'a>(st: &SafeTensors<'a>, name: &str, shape: &[usize]) -> Result<TensorView<'a>, ModelError> {
    let t = st.tensor(name).map_err(|_| ModelError::MissingTensor(name.into()))?;
    if t.shape() != shape {
        return Err(ModelError::Shape { name: name.into(), expected: shape.to_vec(), found: t.shape().to_vec() });
    }
    Ok(t)
}

fn read_f32_layers(st: &SafeTensors<'_>, dims: &[usize], activation: Activation) -> Result<DenseMlp, ModelError> {
    let layers = dims
        .windows(2)
        .enumerate()
        .map(|(k, w)| {
            let (in_dim, out_dim) = (w[0], w[1]);
            let weight = read_f32(st, &format!("layers.{k}.weight"), &[out_dim, in_dim])?;
            let bias = read_f32(st, &format!("layers.{k}.bias"), &[out_dim])?;
            Ok(DenseLayer { in_dim, out_dim, weight, bias })
        })
        .collect::<Result<_, ModelError>>()?;
    Ok(DenseMlp { layers, activation })
}

fn read_int8_layers(st: &SafeTensors<'_>, dims: &[usize], activation: Activation) -> Result<QuantizedMlp, ModelError> {
    let layers = dims
        .windows(2)
        .enumerate()
        .map(|(k, w)| {
            let (in_dim, out_dim) = (w[0], w[1]);
            let weight = read_i8(st, &format!("layers.{k}.weight"), &[out_dim, in_dim])?;
            let scale_name = format!("layers.{k}.weight_scale");
            let scale = read_f32(st, &scale_name, &[out_dim])?;
            if let Some((index, &value)) = scale.iter().enumerate().find(|(_, s)| **s <= 0.0) {
                return Err(ModelError::BadValue { name: scale_name, index, value });
            }
            let bias = read_f32(st, &format!("layers.{k}.bias"), &[out_dim])?;
            Ok(QuantizedLayer { in_dim, out_dim, weight, scale, bias, two_digit_input: k == 0, weight_residual: None })
        })
        .collect::<Result<_, ModelError>>()?;
    Ok(QuantizedMlp { layers, activation })
}

/// A per-layer digit count entry (`input_digits`, `weight_digits`): one
/// value of 1 or 2 per layer, or `None` where the file has no such entry.
fn layer_digits(md: &HashMap<String, String>, key: &'static str, layers: usize) -> Result<Option<Vec<u8>>, ModelError> {
    let Some(v) = md.get(key) else { return Ok(None) };
    let digits: Vec<u8> = serde_json::from_str(v).map_err(|e| bad(key, e.to_string()))?;
    if digits.len() != layers || digits.iter().any(|d| !(1..=2).contains(d)) {
        return Err(bad(key, format!("need {layers} values of 1 or 2, got {digits:?}")));
    }
    Ok(Some(digits))
}

/// Reads a tensor as int8, checking dtype and shape.
fn read_i8(st: &SafeTensors<'_>, name: &str, shape: &[usize]) -> Result<Vec<i8>, ModelError> {
    let t = tensor(st, name, shape)?;
    if t.dtype() != Dtype::I8 {
        return Err(ModelError::Dtype { name: name.into(), expected: "I8".into(), found: format!("{:?}", t.dtype()) });
    }
    Ok(t.data().iter().map(|&b| b as i8).collect())
}
