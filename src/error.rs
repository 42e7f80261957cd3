//! Typed errors. Every error that comes from user input names the file and the place in it.

use std::path::PathBuf;
use std::sync::Arc;

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Where in a file a problem was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Place {
    /// A 1-based line of a text file.
    Line(usize),
    /// A 0-based frame of a motion clip.
    Frame(usize),
    /// A named entry (a JSON key, an archive member, a bone).
    Entry(String),
    /// The file as a whole.
    Whole,
}

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Place::Line(l) => write!(f, "line {l}"),
            Place::Frame(i) => write!(f, "frame {i}"),
            Place::Entry(e) => write!(f, "entry `{e}`"),
            Place::Whole => write!(f, "whole file"),
        }
    }
}

/// Errors of the deepcloth core.
#[derive(Debug, Clone, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written; check the path and permissions.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error (shared, so that errors can be cloned into every item they fail).
        source: Arc<std::io::Error>,
    },
    /// A file's content is malformed at the given place; the message says what was expected.
    #[error("{path} ({place}): {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Where in the file.
        place: Place,
        /// What is wrong.
        message: String,
    },
    /// An asset the program needs is missing; rebuild it with the command the message names.
    #[error("missing asset {path}: {hint}")]
    MissingAsset {
        /// The expected path.
        path: PathBuf,
        /// How to get it.
        hint: String,
    },
    /// A body-shape parameter is outside its range; pass a value in the stated range.
    #[error("shape parameter `{name}` = {value} is outside [{min}, {max}]")]
    ShapeParameter {
        /// The parameter.
        name: String,
        /// The given value.
        value: f32,
        /// Lowest allowed.
        min: f32,
        /// Highest allowed.
        max: f32,
    },
    /// A pose was refused at the boundary (NaN, a non-unit rotation, a wrong bone count, a jump).
    #[error("invalid pose{}: {message}", .frame.map(|f| format!(" at frame {f}")).unwrap_or_default())]
    InvalidPose {
        /// The frame, when the pose came from a clip.
        frame: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// Arguments that do not fit together (a resolution that is not supported, an empty range).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// A dataset's stored garment is not the one today's code prepares under its name (the
    /// code changed since the data was made); regenerate the dataset to use its sequences.
    #[error("{path}: `{garment}` {message}")]
    GarmentChanged {
        /// The stored garment's file.
        path: PathBuf,
        /// The garment's name.
        garment: String,
        /// How it differs.
        message: String,
    },
    /// A cloth simulation blew up; a smaller step or a smoother motion keeps it stable.
    #[error("simulation of {garment}{} {reason}", .frame.map(|f| format!(" at frame {f}")).unwrap_or_default())]
    Diverged {
        /// The garment simulated.
        garment: String,
        /// The source frame of the step, when the motion came from a clip.
        frame: Option<usize>,
        /// How it blew up.
        reason: Divergence,
    },
}

/// How a cloth simulation blew up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Divergence {
    /// A position or velocity is not finite.
    NotFinite,
    /// A particle moves faster than any garment on a body does.
    TooFast {
        /// Its speed, m/s.
        speed_m_s: f32,
    },
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Divergence::NotFinite => write!(f, "diverged (NaN)"),
            Divergence::TooFast { speed_m_s } => {
                write!(f, "is unstable: a particle moves at {speed_m_s:.0} m/s")
            }
        }
    }
}

impl Error {
    /// A parse error in `path` at `place`.
    pub fn parse(path: impl Into<PathBuf>, place: Place, message: impl Into<String>) -> Self {
        Error::Parse {
            path: path.into(),
            place,
            message: message.into(),
        }
    }

    /// The error with the source frame it names (if any) moved `by` frames later: a clip
    /// simulated from a later start counts frames from the clip's start, as its user does.
    pub fn offset_frames(self, by: usize) -> Self {
        match self {
            Error::InvalidPose {
                frame: Some(f),
                message,
            } => Error::InvalidPose {
                frame: Some(f + by),
                message,
            },
            Error::Diverged {
                garment,
                frame: Some(f),
                reason,
            } => Error::Diverged {
                garment,
                frame: Some(f + by),
                reason,
            },
            other => other,
        }
    }

    /// An IO error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source: Arc::new(source),
        }
    }
}
