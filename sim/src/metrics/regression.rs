//! The metrics a contact-force regression baseline pins, each with the tolerance it is checked
//! at. Each metric is listed where it is defined (the summary's and the insertion metrics'
//! `regression_metrics`), so adding one is one line there.

/// One regression metric of a summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegressionMetric {
    /// Its name in the summary and in baseline files.
    pub name: &'static str,
    pub value: f64,
    /// Absolute tolerance (the metric's unit).
    pub abs: f64,
    /// Relative tolerance (fraction of the baseline's |value|).
    pub rel: f64,
}

impl RegressionMetric {
    /// `name = value` passing when |now − value| ≤ abs + rel·|value|.
    pub const fn new(name: &'static str, value: f64, abs: f64, rel: f64) -> Self {
        Self {
            name,
            value,
            abs,
            rel,
        }
    }
}

/// Forces: 0.2 N + 10 % (peaks are on a 10 ms moving average; float-level perturbations moved
/// them by a few per cent, a physical change like friction × 2 by 50–80 %).
pub const FORCE: (f64, f64) = (0.2, 0.10);
