//! One error type for the controller crate. Every variant names the file, field or condition.

use std::path::PathBuf;

/// Errors of kinematics, stiffness mapping and control.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: cannot read URDF: {message}")]
    Urdf { path: PathBuf, message: String },
    #[error("{path}: link `{link}` not found in the URDF{similar}")]
    MissingLink {
        path: PathBuf,
        link: String,
        /// `"; links named like it: `a`, `b`"`, or empty.
        similar: String,
    },
    #[error("{path}: no joint path from base link `{base}` to tip link `{tip}`")]
    NoChain {
        path: PathBuf,
        base: String,
        tip: String,
    },
    #[error(
        "{path}: joint `{joint}` {what}; the chain must be 7 revolute joints (and any fixed ones)"
    )]
    UnsupportedJoint {
        path: PathBuf,
        joint: String,
        /// `` is of type prismatic, on the chain `base` → `tip` ``.
        what: String,
    },
    #[error(
        "{path}: the chain {chain} has {found} revolute joints ({joints}), expected {expected}"
    )]
    DofCount {
        path: PathBuf,
        /// `` `base` → `tip` ``.
        chain: String,
        found: usize,
        expected: usize,
        /// The revolute joints found, base first, comma-separated.
        joints: String,
    },
    #[error("{path}: joint `{joint}`: {message}")]
    BadJoint {
        path: PathBuf,
        joint: String,
        message: String,
    },
    #[error("{field}: expected {expected} values, got {found}")]
    WrongLength {
        field: String,
        expected: usize,
        found: usize,
    },
    #[error("{field}: value {index} is not finite ({value})")]
    NonFinite {
        field: String,
        index: usize,
        value: f64,
    },
    #[error("{field}: value {index} must be > 0, got {value}")]
    NonPositive {
        field: String,
        index: usize,
        value: f64,
    },
    #[error("{field}: matrix is not symmetric (max |A - Aᵀ| = {asymmetry:.3e})")]
    NotSymmetric { field: String, asymmetry: f64 },
    #[error("{field}: matrix is not positive definite (smallest eigenvalue {min_eigenvalue:.3e})")]
    NotPositiveDefinite { field: String, min_eigenvalue: f64 },
    #[error("singular configuration: {what} (reciprocal condition number {rcond:.3e})")]
    Singular { what: String, rcond: f64 },
    #[error(
        "unreachable pose for {what}: residual {residual_m:.3e} m / {residual_rad:.3e} rad after {iterations} iterations"
    )]
    Unreachable {
        what: String,
        residual_m: f64,
        residual_rad: f64,
        iterations: usize,
    },
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
}

/// Result alias of the controller crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The same error with its field named by its table: `k_scales_a` → `controller.k_scales_a`.
    #[must_use]
    pub fn with_field_prefix(mut self, prefix: &str) -> Self {
        if let Error::Invalid { field, .. }
        | Error::WrongLength { field, .. }
        | Error::NonPositive { field, .. }
        | Error::NonFinite { field, .. }
        | Error::NotSymmetric { field, .. }
        | Error::NotPositiveDefinite { field, .. } = &mut self
        {
            field.insert_str(0, prefix);
        }
        self
    }
}
