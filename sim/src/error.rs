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
    /// A robot model (URDF and its meshes) that the cell cannot use: a missing or unreadable
    /// mesh, a chain that is not 7 revolute joints, a joint value out of its limits, an
    /// implausible model; the message names the link or joint.
    #[error("{path}: {urdf}: {message}")]
    Model {
        path: PathBuf,
        urdf: PathBuf,
        message: String,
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
    Diverged(Divergence),
    /// Writing the Rerun recording failed.
    #[error("{path}: recording: {message}")]
    Record { path: PathBuf, message: String },
    /// A contact-force regression baseline cannot be used; the message says how to re-bless.
    #[error("{path}: {message}")]
    Baseline { path: PathBuf, message: String },
    /// Fresh runs moved past a baseline's tolerances: the check ran and found a contact-force
    /// regression (the CLI's exit code [`Error::REGRESSION_EXIT`], apart from an unusable
    /// baseline's 1).
    #[error("{path}: {message}")]
    Regression { path: PathBuf, message: String },
    /// A controller's command that the plant cannot take (NaN, a negative stiffness, a torque
    /// beyond the effort limit, …); the message names the joint and the value.
    #[error("the command was refused: {0}")]
    Command(String),
    /// A plant the caller wrote ([`crate::run::RunJob::with_plant`]) failed, or returned a
    /// sample that is not one; the message names the field.
    #[error("{0}")]
    Plant(String),
    /// A plot or figure could not be drawn or written.
    #[error("{path}: plot: {message}")]
    Plot { path: PathBuf, message: String },
    /// A results table (CSV, Parquet, JSON lines) could not be built or written.
    #[error("{path}: table: {message}")]
    Table { path: PathBuf, message: String },
    /// A value could not be serialised (JSON).
    #[error("{path}: cannot serialise {what}: {message}")]
    Serialise {
        path: PathBuf,
        what: &'static str,
        message: String,
    },
    /// The run was stopped by a signal (SIGINT, SIGTERM).
    #[error("interrupted by {}", signal.name())]
    Interrupted { signal: Signal },
    /// A command was asked for something the scenario cannot give (e.g. a probe time).
    #[error("{path}: {message}")]
    Request { path: PathBuf, message: String },
}

/// How a simulation diverged, joint by joint (1–14, arm A first, as the controller orders them).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "what", rename_all = "snake_case")]
pub enum Divergence {
    /// A joint's angle or velocity is not finite (NaN, ±∞).
    NotFinite { joint: usize },
    /// A joint moves faster than `physics.max_joint_speed` (rad/s).
    TooFast {
        joint: usize,
        speed: f64,
        limit: f64,
    },
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Divergence::NotFinite { joint } => write!(f, "joint {joint} is not finite"),
            Divergence::TooFast {
                joint,
                speed,
                limit,
            } => write!(
                f,
                "joint {joint} moves at {speed:.1} rad/s (limit {limit:.1})"
            ),
        }
    }
}

/// A signal that stops a run: SIGINT (Ctrl-C) or SIGTERM (a CI timeout, a scheduler).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Signal {
    #[serde(rename = "SIGINT")]
    Int,
    #[serde(rename = "SIGTERM")]
    Term,
}

impl Signal {
    /// `SIGINT` or `SIGTERM`.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Int => "SIGINT",
            Signal::Term => "SIGTERM",
        }
    }

    /// The exit code of a process stopped by it: 128 + the signal's number.
    pub fn exit_code(self) -> u8 {
        match self {
            Signal::Int => 130,
            Signal::Term => 143,
        }
    }
}

/// Result alias of the `cdsim` library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The exit code of `cdsim check` on a regression (1 is any other error, 2 a usage error).
    pub const REGRESSION_EXIT: u8 = 3;

    /// The `map_err` of an I/O call on `path`: `Error::Io` saying `what` failed.
    pub fn io<'a>(
        path: &'a std::path::Path,
        what: &'static str,
    ) -> impl Fn(std::io::Error) -> Error + 'a {
        move |cause| Error::Io {
            path: path.to_owned(),
            what,
            cause,
        }
    }

    /// A JSON serialisation error, naming the file it was for.
    pub fn serialise(
        path: impl Into<PathBuf>,
        what: &'static str,
        e: impl std::fmt::Display,
    ) -> Self {
        Error::Serialise {
            path: path.into(),
            what,
            message: e.to_string(),
        }
    }

    /// A recording error from rerun, naming the file.
    pub fn record(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        Error::Record {
            path: path.into(),
            message: e.to_string(),
        }
    }
}
