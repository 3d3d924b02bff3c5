//! The one error type of the `cdsim` library. Every variant names the file, and where it can the
//! table and field, or the simulated time; the command line adds nothing but `error: `.
//!
//! No variant keeps its cause as a `source` *and* prints it: a chain printer (`anyhow`'s `{:#}`)
//! would show the message twice.

use std::path::PathBuf;

/// Errors of loading scenarios, building worlds, running, recording and checking baselines.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {what}: {cause}")]
    Io {
        path: PathBuf,
        what: &'static str,
        cause: std::io::Error,
    },
    /// A scenario (or baseline) file is not valid TOML/JSON of the expected shape: syntax, an
    /// unknown or missing field, a wrong type.
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    /// A value out of range; the inner error names table and field.
    #[error("{path}: {cause}")]
    Field {
        path: PathBuf,
        cause: cdsim_controller::Error,
    },
    /// The URDF, as the controller's kinematics read it.
    #[error("{path}: {cause}")]
    Urdf {
        path: PathBuf,
        cause: cdsim_controller::Error,
    },
    /// The physics world cannot be built from the scenario (URDF for rapier, start in collision).
    #[error("{path}: {message}")]
    World { path: PathBuf, message: String },
    /// The controller refused its input or state.
    #[error("{what}: {cause}")]
    Controller {
        what: String,
        cause: cdsim_controller::Error,
    },
    /// The simulation diverged (NaN, a joint faster than `physics.max_joint_speed`).
    #[error("the simulation diverged: {0}")]
    Diverged(String),
    /// Writing the Rerun recording failed.
    #[error("{path}: recording: {message}")]
    Record { path: PathBuf, message: String },
    /// A contact-force regression baseline cannot be used; the message says how to re-bless.
    #[error("{path}: {message}")]
    Baseline { path: PathBuf, message: String },
    /// The run was stopped by a signal (SIGINT, SIGTERM).
    #[error("interrupted by {signal}")]
    Interrupted { signal: &'static str },
    /// A command was asked for something the scenario cannot give (e.g. a probe time).
    #[error("{path}: {message}")]
    Request { path: PathBuf, message: String },
}

/// Result alias of the `cdsim` library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A recording error from rerun, naming the file.
    pub fn record(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        Error::Record {
            path: path.into(),
            message: e.to_string(),
        }
    }
}
