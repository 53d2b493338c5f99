//! Errors of the library, one enum, so the binary alone decides exit codes.

use thiserror::Error;

/// What went wrong, with what would have been right.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// A scenario field is out of its allowed range.
    #[error("invalid parameter `{name}` = {value}: allowed {allowed}")]
    InvalidParameter {
        name: String,
        value: String,
        allowed: String,
    },
    /// The scenario text could not be read as TOML of the expected shape.
    #[error("cannot read scenario: {0}")]
    Parse(String),
    /// A name that is not one of the presets.
    #[error("unknown scenario preset `{name}`: known presets are {known}")]
    UnknownPreset { name: String, known: String },
    /// A convex sub-problem came back without a usable solution.
    #[error("{stage} sub-problem failed: solver status {status}")]
    SolverFailed { stage: &'static str, status: String },
    /// A compute backend that cannot run here.
    #[error("backend `{backend}` unavailable: {reason}")]
    BackendUnavailable { backend: String, reason: String },
    /// A configuration that the device's limits cannot hold even chunked.
    #[error(
        "{resource} needs {required} bytes in one binding, more than this device's {limit}; {hint}"
    )]
    DeviceLimit {
        resource: String,
        required: u64,
        limit: u64,
        hint: String,
    },
    /// The GPU reported an error (validation, out of memory, a lost device, a failed map).
    #[error("gpu {stage} failed: {message}")]
    GpuFailure { stage: String, message: String },
    /// Reading or writing a file.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// Drawing a figure.
    #[error("plot {path}: {message}")]
    Plot { path: String, message: String },
}

impl Error {
    /// True for errors caused by the user's input (exit status 2 in the CLI).
    pub fn is_invalid_input(&self) -> bool {
        matches!(
            self,
            Error::InvalidParameter { .. } | Error::Parse(_) | Error::UnknownPreset { .. }
        )
    }

    pub(crate) fn invalid(
        name: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            name: name.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
