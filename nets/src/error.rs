//! Errors of the networks crate.

use std::path::PathBuf;

/// Result with [`NetError`].
pub type Result<T, E = NetError> = std::result::Result<T, E>;

/// What can go wrong loading, training or running a network.
#[derive(Debug, Clone, thiserror::Error)]
pub enum NetError {
    /// An error of the deepcloth core (a garment, a map, a file it read or wrote).
    #[error(transparent)]
    Core(#[from] deepcloth::Error),
    /// A weights or optimizer file could not be written or read back; check the path, or
    /// retrain if the file is damaged.
    #[error("{path}: {message}")]
    Record {
        /// The file.
        path: PathBuf,
        /// What burn said.
        message: String,
    },
    /// A run folder or model file does not fit what was asked (another network, another
    /// recipe, a missing checkpoint); the message says what differs.
    #[error("{path}: {message}")]
    Run {
        /// The folder or file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Input tensors of the wrong shape or with values that are not finite.
    #[error("input: {0}")]
    Input(String),
}

impl NetError {
    /// A run-folder error at `path`.
    pub fn run(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        NetError::Run {
            path: path.into(),
            message: message.into(),
        }
    }

    /// A record error at `path`.
    pub fn record(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        NetError::Record {
            path: path.into(),
            message: e.to_string(),
        }
    }
}

impl From<NetError> for deepcloth::Error {
    fn from(e: NetError) -> Self {
        match e {
            NetError::Core(e) => e,
            other => deepcloth::Error::InvalidArgument(other.to_string()),
        }
    }
}
