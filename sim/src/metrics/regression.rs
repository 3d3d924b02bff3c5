//! The metrics a contact-force regression baseline pins. Each is listed where it is defined (the
//! summary's and the insertion metrics' `regression_metrics`), so adding one is one line there,
//! with its floor; its tolerance comes from a measured spread (`cdsim bless`):
//!
//! tolerance = [`SPREAD_K`] · spread + floor, spread = the largest |metric − nominal| over
//! [`SPREAD_RUNS`] runs whose start postures differ from the scenario's by float-level
//! perturbations (each joint of both arms by a seeded uniform draw in ±[`PERTURBATION_RAD`], the
//! f32 resolution of a joint angle near 1 rad: rapier works in f32). The floor is the metric's
//! resolution, what no physics should be asked to hold (a tick for a time, 1 % of the forces'
//! scale): a metric that the perturbations do not move at all still gets it. A metric whose
//! tolerance would reach [`PIN_LIMIT`] of its value is left unpinned, with the reason.

/// One regression metric of a summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegressionMetric {
    /// Its name in the summary and in baseline files.
    pub name: &'static str,
    pub value: f64,
    /// The smallest tolerance it is checked at (the metric's unit).
    pub floor: f64,
}

impl RegressionMetric {
    pub const fn new(name: &'static str, value: f64, floor: f64) -> Self {
        Self { name, value, floor }
    }
}

/// Multiple of the measured spread in a tolerance.
pub const SPREAD_K: f64 = 2.0;
/// Perturbed runs per mode behind a spread.
pub const SPREAD_RUNS: usize = 8;
/// Half-width of the uniform perturbation of each start joint angle (rad).
pub const PERTURBATION_RAD: f64 = 2e-7;
/// A metric whose tolerance would be this fraction of its value or more is not pinned (its
/// spread is too wide for the baseline to catch a regression of that size); `cdsim bless` says
/// which and why, and the baseline lists it with the reason.
pub const PIN_LIMIT: f64 = 0.2;
/// Floor of the forces (N): 1 % of the ~5 N peaks of the shipped insertions.
pub const FORCE_FLOOR_N: f64 = 0.05;
