//! What a check finds: a fresh run's metrics against a mode's baseline, row by row, and a
//! scenario's check as `cdsim check` reports it (text, JSON, JUnit).

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use crate::metrics::summary::Summary;
use crate::studies::baseline::file::{Entry, ModeBaseline};

/// One row of a check.
#[derive(Clone, Debug, Serialize)]
pub struct CheckRow {
    pub mode: String,
    pub metric: String,
    pub baseline: f64,
    pub now: f64,
    pub tolerance: f64,
    pub pass: bool,
}

/// Compares a summary with a mode's baseline.
pub fn compare(mode: &Entry, base: &ModeBaseline, now: &Summary) -> Vec<CheckRow> {
    let success = now.physics.as_ref().is_some_and(|p| p.success);
    let m: BTreeMap<&str, f64> = now
        .regression_metrics()
        .into_iter()
        .map(|m| (m.name, m.value))
        .collect();
    let mut rows = vec![CheckRow {
        mode: mode.name().into(),
        metric: "success".into(),
        baseline: f64::from(u8::from(base.success)),
        now: f64::from(u8::from(success)),
        tolerance: 0.0,
        pass: base.success == success,
    }];
    for (name, b) in &base.metrics {
        let v = m.get(name.as_str()).copied().unwrap_or(f64::NAN);
        let both_nan = v.is_nan() && b.value.is_nan();
        rows.push(CheckRow {
            mode: mode.name().into(),
            metric: name.clone(),
            baseline: b.value,
            now: v,
            tolerance: b.tolerance,
            pass: both_nan || b.passes(v),
        });
    }
    rows
}

/// The readable table of a check (metric, baseline, now, difference, tolerance).
pub fn table(rows: &[CheckRow]) -> String {
    let mut out = format!(
        "  {:<9} {:<22} {:>12} {:>12} {:>12} {:>11}  \n",
        "mode", "metric", "baseline", "now", "difference", "tolerance"
    );
    for r in rows {
        out.push_str(&format!(
            "  {:<9} {:<22} {:>12.5} {:>12.5} {:>+12.5} {:>11.5}  {}\n",
            r.mode,
            r.metric,
            r.baseline,
            r.now,
            r.now - r.baseline,
            r.tolerance,
            if r.pass { "ok" } else { "FAIL" }
        ));
    }
    out
}

/// What one scenario's check found.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioCheck {
    pub scenario: String,
    pub baseline: PathBuf,
    /// The dotted paths of the scenario's settings that differ from the blessed ones.
    pub changed_settings: Vec<String>,
    pub rows: Vec<CheckRow>,
    /// Wall-clock time of each mode's run (s).
    pub wall_time_s: BTreeMap<String, f64>,
}
