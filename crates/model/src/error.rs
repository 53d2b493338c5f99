//! Errors of the library, one enum, so the binary alone decides exit codes.

use thiserror::Error;

/// What went wrong, with what would have been right.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// A scenario field is out of its allowed range.
    #[error("invalid parameter `{name}` = {value}: allowed {allowed}")]
    InvalidParameter {
        /// The field's name as written in the scenario file.
        name: String,
        /// The rejected value, as displayed.
        value: String,
        /// The allowed range or set of values.
        allowed: String,
    },
    /// The scenario text could not be read as TOML of the expected shape.
    #[error("cannot read scenario: {0}")]
    Parse(String),
    /// A study file (`irs-uav sweep`) that could not be read as TOML of the expected shape.
    #[error("cannot read study: {0}")]
    Study(String),
    /// Shard directories that do not make up one study (`irs-uav merge`).
    #[error("cannot merge: {0}")]
    Merge(String),
    /// A name that is not one of the presets.
    #[error("unknown scenario preset `{name}`: known presets are {known}")]
    UnknownPreset {
        /// The name that was asked for.
        name: String,
        /// The known preset names, comma-separated.
        known: String,
    },
    /// A convex sub-problem came back without a usable solution.
    #[error("{stage} sub-problem failed: solver status {status}")]
    SolverFailed {
        /// The block whose sub-problem failed (e.g. `"trajectory"`).
        stage: &'static str,
        /// The solver's status or setup error, with its residuals where it ran.
        status: SubproblemStatus,
    },
    /// A compute backend that cannot run here.
    #[error("backend `{backend}` unavailable: {reason}")]
    BackendUnavailable {
        /// The backend asked for (e.g. `"gpu"`).
        backend: String,
        /// Why it cannot run (no adapter, missing features, ...).
        reason: String,
    },
    /// A configuration that the device's limits cannot hold even chunked.
    #[error(
        "{resource} needs {required} bytes in one binding, more than this device's {limit}; {hint}"
    )]
    DeviceLimit {
        /// The buffer or binding that does not fit.
        resource: String,
        /// The bytes it needs in one binding.
        required: u64,
        /// The device's limit for one binding, in bytes.
        limit: u64,
        /// What to do instead (e.g. use the CPU backend).
        hint: String,
    },
    /// The GPU reported an error (validation, out of memory, a lost device, a failed map).
    #[error("gpu {stage} failed: {message}")]
    GpuFailure {
        /// The GPU operation that failed (a dispatch, a buffer map, ...).
        stage: String,
        /// The error message wgpu reported.
        message: String,
    },
    /// Reading or writing a file.
    #[error("{path}: {source}")]
    Io {
        /// The file that could not be read or written.
        path: String,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The model gave a number f64 cannot hold (inf or NaN) for this input, at `stage`.
    #[error(
        "{stage}: the model is not finite for this scenario ({what}); its values are too \
         extreme for f64 arithmetic"
    )]
    NotFinite {
        /// Where the non-finite value appeared (e.g. `"metrics"`).
        stage: &'static str,
        /// Which quantity, with its value.
        what: String,
    },
    /// A design that breaks a constraint of the problem (a solver defect, never reported as
    /// a result).
    #[error("infeasible design: {what}")]
    Infeasible {
        /// The first broken constraint, with the slot, device or value involved.
        what: String,
    },
    /// A solve that needs more host memory than the machine has available (the solver's
    /// memory estimate, checked before it starts).
    #[error(
        "this solve needs about {needed} of memory ({what}), and {available} is available; \
         lower N (a longer slot_s) or M, run it on a larger machine, or skip this check \
         (`irs-uav solve --no-memory-check`)"
    )]
    OutOfMemory {
        /// The estimate, e.g. `"34.0 GiB"`.
        needed: String,
        /// What the operating system reported as available.
        available: String,
        /// Where the estimate comes from (N·M and the bytes per phase value).
        what: String,
    },
    /// Drawing a figure.
    #[error("plot {path}: {message}")]
    Plot {
        /// The figure file being written.
        path: String,
        /// The plotting backend's error message.
        message: String,
    },
}

/// Why a convex sub-problem gave no usable solution ([`Error::SolverFailed`]).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SubproblemStatus {
    /// The solver refused its settings (the message it gave).
    Settings(String),
    /// The solver refused the problem's data before solving (the message it gave).
    Setup(String),
    /// The solver ran and ended without a solution.
    Ended {
        /// The solver's name for how it ended (`PrimalInfeasible`, `MaxIterations`, ...).
        status: String,
        /// The primal residual it ended at.
        primal_residual: f64,
        /// The dual residual it ended at.
        dual_residual: f64,
    },
}

impl std::fmt::Display for SubproblemStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SubproblemStatus::Settings(message) => write!(f, "settings: {message}"),
            SubproblemStatus::Setup(message) => write!(f, "setup: {message}"),
            SubproblemStatus::Ended {
                status,
                primal_residual,
                dual_residual,
            } => write!(
                f,
                "{status} (primal residual {primal_residual:.2e}, dual residual \
                 {dual_residual:.2e})"
            ),
        }
    }
}

impl Error {
    /// True for errors caused by the user's input (exit status 2 in the CLI).
    pub fn is_invalid_input(&self) -> bool {
        matches!(
            self,
            Error::InvalidParameter { .. }
                | Error::Parse(_)
                | Error::Study(_)
                | Error::Merge(_)
                | Error::UnknownPreset { .. }
                | Error::NotFinite { .. }
                | Error::OutOfMemory { .. }
        )
    }

    /// An [`Error::InvalidParameter`] for `name`, its `value` and what is `allowed`.
    pub fn invalid(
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

/// The library's result type, with [`Error`](enum@Error) as the error.
pub type Result<T> = std::result::Result<T, Error>;
