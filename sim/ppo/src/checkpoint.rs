//! Checkpoint files: the trainer's config, its whole [`TrainerState`] and
//! the environment's state, serde-encoded with bincode 2 (f32 values are
//! stored as their exact bits), written atomically.
//!
//! Layout: an 8-byte magic `SCOOPPPO`, then the bincode (standard config)
//! encoding of the private `File` struct (version, config, state,
//! environment state). The format version inside lets a newer build
//! refuse an older file clearly instead of decoding garbage.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::PpoConfig;
use crate::state::TrainerState;

/// First bytes of every checkpoint.
pub const MAGIC: &[u8; 8] = b"SCOOPPPO";
/// Format version this build writes (it also reads version 1, see [`load`]).
pub const VERSION: u32 = 2;

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// File system error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not a checkpoint of this crate (wrong magic).
    #[error("{0}: not a scoop-ppo checkpoint")]
    NotACheckpoint(PathBuf),
    /// A checkpoint of another format version.
    #[error("{path}: checkpoint format version {found}, this build reads 1 and {VERSION}")]
    Version {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: u32,
    },
    /// Truncated or corrupt.
    #[error("{path}: corrupt checkpoint: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Decoder message.
        reason: String,
    },
    /// Encoding failed (should not happen for plain data).
    #[error("encoding the checkpoint failed: {0}")]
    Encode(String),
}

/// What the file holds after the magic.
#[derive(Serialize, Deserialize)]
struct File {
    version: u32,
    config: PpoConfig,
    state: TrainerState,
    env_state: Option<Vec<u8>>,
}

/// [`PpoConfig`] as version 1 first had it: without `separate_grad_clip`
/// and `critic_learning_rate` (both off, as those runs trained).
#[derive(Deserialize)]
struct LegacyConfig {
    seed: u64,
    num_steps_per_env: usize,
    actor_hidden: Vec<usize>,
    critic_hidden: Vec<usize>,
    init_noise_std: f32,
    gamma: f32,
    lam: f32,
    clip_param: f32,
    value_loss_coef: f32,
    use_clipped_value_loss: bool,
    entropy_coef: f32,
    num_learning_epochs: usize,
    num_mini_batches: usize,
    max_grad_norm: f32,
    learning_rate: f32,
    schedule: crate::config::Schedule,
    desired_kl: f32,
    lr_min: f32,
    lr_max: f32,
    normalize_advantage: bool,
    adam_beta1: f32,
    adam_beta2: f32,
    adam_eps: f32,
    num_threads: usize,
}

/// A version 1 file with the [`LegacyConfig`].
#[derive(Deserialize)]
struct LegacyFile {
    version: u32,
    config: LegacyConfig,
    state: TrainerState,
    env_state: Option<Vec<u8>>,
}

impl LegacyFile {
    fn into_file(self) -> File {
        let c = self.config;
        File {
            version: self.version,
            config: PpoConfig {
                seed: c.seed,
                num_steps_per_env: c.num_steps_per_env,
                actor_hidden: c.actor_hidden,
                critic_hidden: c.critic_hidden,
                init_noise_std: c.init_noise_std,
                gamma: c.gamma,
                lam: c.lam,
                clip_param: c.clip_param,
                value_loss_coef: c.value_loss_coef,
                use_clipped_value_loss: c.use_clipped_value_loss,
                entropy_coef: c.entropy_coef,
                num_learning_epochs: c.num_learning_epochs,
                num_mini_batches: c.num_mini_batches,
                max_grad_norm: c.max_grad_norm,
                separate_grad_clip: false,
                critic_learning_rate: None,
                learning_rate: c.learning_rate,
                schedule: c.schedule,
                desired_kl: c.desired_kl,
                lr_min: c.lr_min,
                lr_max: c.lr_max,
                normalize_advantage: c.normalize_advantage,
                adam_beta1: c.adam_beta1,
                adam_beta2: c.adam_beta2,
                adam_eps: c.adam_eps,
                num_threads: c.num_threads,
            },
            state: self.state,
            env_state: self.env_state,
        }
    }
}

/// Writes a checkpoint: to `path.tmp` in the same directory, flushed to
/// disk, then renamed over `path`, so a crash leaves either the old file or
/// the new one, never a torn one.
pub(crate) fn save(
    path: &Path,
    config: &PpoConfig,
    state: &TrainerState,
    env_state: Option<&[u8]>,
) -> Result<(), CheckpointError> {
    let file = File {
        version: VERSION,
        config: config.clone(),
        state: state.clone(),
        env_state: env_state.map(<[u8]>::to_vec),
    };
    let body = bincode::serde::encode_to_vec(&file, bincode::config::standard())
        .map_err(|e| CheckpointError::Encode(e.to_string()))?;
    let io = |source| CheckpointError::Io { path: path.to_owned(), source };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(MAGIC).map_err(io)?;
    f.write_all(&body).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io)
}

/// Reads a checkpoint written by [`save`].
pub(crate) fn load(path: &Path) -> Result<(PpoConfig, TrainerState, Option<Vec<u8>>), CheckpointError> {
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io { path: path.to_owned(), source })?;
    let body = bytes.strip_prefix(MAGIC.as_slice()).ok_or_else(|| CheckpointError::NotACheckpoint(path.to_owned()))?;
    // The version is the first field: check it alone first, so a file of
    // another version gets a clear error rather than a decode failure.
    let (found, _): (u32, usize) = bincode::serde::decode_from_slice(body, bincode::config::standard())
        .map_err(|e| CheckpointError::Corrupt { path: path.to_owned(), reason: e.to_string() })?;
    if found != VERSION && found != 1 {
        return Err(CheckpointError::Version { path: path.to_owned(), found });
    }
    let corrupt = |reason: String| CheckpointError::Corrupt { path: path.to_owned(), reason };
    let whole = |used: usize| used == body.len();
    let current = bincode::serde::decode_from_slice::<File, _>(body, bincode::config::standard());
    let file = match current {
        Ok((file, used)) if whole(used) => file,
        // Version 1 files written before the config had its gradient-clip
        // and critic-rate options (2026-12-15) lack those two fields: read
        // them as the defaults they ran with. Version 2 has them always.
        other if found == 1 => {
            match bincode::serde::decode_from_slice::<LegacyFile, _>(body, bincode::config::standard()) {
                Ok((legacy, used)) if whole(used) => legacy.into_file(),
                _ => {
                    return Err(corrupt(match other {
                        Ok((_, used)) => format!("{} trailing bytes", body.len() - used),
                        Err(e) => e.to_string(),
                    }));
                }
            }
        }
        Ok((_, used)) => return Err(corrupt(format!("{} trailing bytes", body.len() - used))),
        Err(e) => return Err(corrupt(e.to_string())),
    };
    Ok((file.config, file.state, file.env_state))
}
