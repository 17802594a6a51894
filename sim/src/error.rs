//! The simulator library's one error type: what went wrong, with the file
//! or option it concerns, so a command line can print it as it is.

use std::path::{Path, PathBuf};

use scoop_toss::model::ModelError;

/// Why a training run, an evaluation, an STI collection or an export could
/// not go on.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or directory could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A model file that is missing, malformed or does not fit its use.
    #[error("{}{source}", if context.is_empty() { String::new() } else { format!("{context}: ") })]
    Model {
        /// Which model (its file, or its part in the run).
        context: String,
        /// What is wrong with it.
        source: ModelError,
    },
    /// A JSON file (run settings, a scripted motion) that does not parse.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parse error.
        source: serde_json::Error,
    },
    /// Options that make no sense, alone or together.
    #[error("{0}")]
    Options(String),
    /// A saved state (a checkpoint's environment, a curriculum) of another
    /// shape than this build's.
    #[error("{0}")]
    State(String),
    /// A collection of states that could not be filled (an expert that
    /// falls everywhere, a rule nobody meets).
    #[error("{0}")]
    Collection(String),
    /// The PPO trainer refused its config, environment or warm start.
    #[error(transparent)]
    Trainer(#[from] scoop_ppo::TrainerError),
    /// A checkpoint could not be written or read.
    #[error(transparent)]
    Checkpoint(#[from] scoop_ppo::checkpoint::CheckpointError),
    /// A flight recording could not be read.
    #[error("{}: {source}", path.display())]
    Recording {
        /// The recording.
        path: PathBuf,
        /// What is wrong with it.
        source: scoop_toss::controller::recorder::RecordingError,
    },
    /// An MCAP file could not be written.
    #[error("{}: {source}", path.display())]
    Mcap {
        /// The MCAP file.
        path: PathBuf,
        /// The writer's error.
        source: mcap::McapError,
    },
}

/// The library's result.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// For `map_err`: an I/O error on `path`.
    pub fn io(path: impl AsRef<Path>) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.as_ref().to_path_buf();
        move |source| Error::Io { path, source }
    }

    /// For `map_err`: a model error, said of `context` (a file, or the
    /// model's part in the run).
    pub fn model(context: impl std::fmt::Display) -> impl FnOnce(ModelError) -> Error {
        let context = context.to_string();
        move |source| Error::Model { context, source }
    }

    /// For `map_err`: an error of the model file at `path`, said of
    /// `label` (a part in the run, or empty). The file is named once: a
    /// read error already names it.
    pub fn model_file(label: &str, path: impl AsRef<Path>) -> impl FnOnce(ModelError) -> Error {
        let (label, path) = (label.to_string(), path.as_ref().display().to_string());
        move |source| {
            let context = match (&source, label.is_empty()) {
                (ModelError::Io { .. }, _) => label,
                (_, true) => path,
                (_, false) => format!("{label} {path}"),
            };
            Error::Model { context, source }
        }
    }

    /// For `map_err`: a JSON error in `path`.
    pub fn json(path: impl AsRef<Path>) -> impl FnOnce(serde_json::Error) -> Error {
        let path = path.as_ref().to_path_buf();
        move |source| Error::Json { path, source }
    }

    /// For `map_err`: an MCAP writer error on `path`.
    pub fn mcap(path: impl AsRef<Path>) -> impl Fn(mcap::McapError) -> Error {
        let path = path.as_ref().to_path_buf();
        move |source| Error::Mcap { path: path.clone(), source }
    }

    /// An option error.
    pub fn options(message: impl Into<String>) -> Error {
        Error::Options(message.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_what_they_concern() {
        let e = std::fs::read("/nonexistent/run.json").map_err(Error::io("/nonexistent/run.json")).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/run.json: "), "{e}");
        let e = scoop_toss::model::Model::load("/nonexistent/m.safetensors")
            .map_err(Error::model("walk model"))
            .unwrap_err();
        assert!(e.to_string().starts_with("walk model: "), "{e}");
        assert!(matches!(e, Error::Model { .. }));
        // A model file's path appears once, whether or not the read names it.
        let e = scoop_toss::model::Model::load("/nonexistent/m.safetensors")
            .map_err(Error::model_file("", "/nonexistent/m.safetensors"))
            .unwrap_err()
            .to_string();
        assert_eq!(e.matches("/nonexistent/m.safetensors").count(), 1, "{e}");
        let e = scoop_toss::model::Model::load("/nonexistent/m.safetensors")
            .map_err(Error::model_file("STI source", "/nonexistent/m.safetensors"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("STI source: /nonexistent/m.safetensors: "), "{e}");
        let bad = Error::model_file("walk", "w.safetensors")(ModelError::MissingMetadata("role")).to_string();
        assert!(bad.starts_with("walk w.safetensors: "), "{bad}");
        let e = serde_json::from_str::<u32>("x").map_err(Error::json("run.json")).unwrap_err();
        assert!(e.to_string().starts_with("run.json: "), "{e}");
        assert_eq!(Error::options("--x: no").to_string(), "--x: no");
    }
}
