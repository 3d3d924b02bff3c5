//! Contact-force regression baselines: `assets/baselines/<scenario>.json`, one entry per mode, with
//! the settings that produced them and a tolerance per metric.
//!
//! Tolerances (a metric passes when |now − baseline| ≤ abs + rel·|baseline|): forces 0.2 N + 10 %,
//! contact impulse 0.02 N·s + 10 %, time to insert 0.02 s, e_K 0.005, k_cms 2 %, depth 0.5 mm,
//! success exactly. The same machine reproduces every metric bit for bit (determinism test); the
//! tolerances absorb floating-point differences across machines and compilers, while a physical change
//! (friction ×2, another clearance) moves the forces well past them.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use cdsim_controller::controller::Mode;
use serde::{Deserialize, Serialize};

use crate::summary::Summary;

/// Format version of the baseline files.
pub const FORMAT: u32 = 1;

/// One metric's baseline value and tolerance.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Metric {
    pub value: f64,
    /// Absolute tolerance (the metric's unit).
    pub abs: f64,
    /// Relative tolerance (fraction of |value|).
    pub rel: f64,
}

impl Metric {
    /// Whether `now` is within tolerance.
    pub fn passes(&self, now: f64) -> bool {
        (now - self.value).abs() <= self.abs + self.rel * self.value.abs()
    }
}

/// The baseline of one mode.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModeBaseline {
    pub success: bool,
    pub metrics: BTreeMap<String, Metric>,
}

/// A baseline file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BaselineFile {
    pub format: u32,
    pub scenario: String,
    /// The rapier version that produced the numbers.
    pub rapier_version: String,
    /// The scenario settings that produced them (the scenario file as parsed).
    pub settings: serde_json::Value,
    /// Keyed by mode name (`cds_cms`, `cms_only`, `fixed`).
    pub modes: BTreeMap<String, ModeBaseline>,
}

/// Why a baseline cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    #[error("{path}: no baseline; create it with `cdsim bless {scenario}`")]
    Missing { path: PathBuf, scenario: String },
    #[error("{path}: malformed baseline ({message}); re-bless with `cdsim bless {scenario}`")]
    Malformed {
        path: PathBuf,
        scenario: String,
        message: String,
    },
    #[error(
        "{path}: baseline made with rapier {found}, this build has {expected}; re-bless with `cdsim bless {scenario}`"
    )]
    OtherRapier {
        path: PathBuf,
        scenario: String,
        found: String,
        expected: String,
    },
    #[error("{path}: no `{mode}` entry; bless it with `cdsim bless {scenario} --mode {mode}`")]
    MissingMode {
        path: PathBuf,
        scenario: String,
        mode: String,
    },
}

fn tolerance(name: &str) -> (f64, f64) {
    match name {
        n if n.ends_with("_n") => (0.2, 0.10),
        "contact_impulse_ns" => (0.02, 0.10),
        "peak_ft_torque_nm" => (0.01, 0.10),
        "time_to_insert_s" => (0.02, 0.0),
        "e_K_final" => (0.005, 0.0),
        n if n.starts_with("k_cms") => (0.0, 0.02),
        "insertion_depth_m" => (0.0005, 0.0),
        _ => (0.0, 0.05),
    }
}

/// The regression metrics of a physics summary.
pub fn metrics_of(s: &Summary) -> (bool, BTreeMap<String, f64>) {
    let p = s.physics.clone().unwrap_or_default();
    let mut m = BTreeMap::new();
    m.insert("peak_contact_force_n".into(), p.peak_contact_force_n);
    m.insert("peak_lateral_force_n".into(), p.peak_lateral_force_n);
    m.insert("peak_axial_force_n".into(), p.peak_axial_force_n);
    m.insert("mean_contact_force_n".into(), p.mean_contact_force_n);
    m.insert("contact_impulse_ns".into(), p.contact_impulse_ns);
    m.insert("peak_ft_force_n".into(), p.peak_ft_force_n);
    m.insert("peak_ft_torque_nm".into(), p.peak_ft_torque_nm);
    m.insert(
        "time_to_insert_s".into(),
        p.time_to_insert_s.unwrap_or(f64::NAN),
    );
    m.insert("insertion_depth_m".into(), p.insertion_depth_m);
    m.insert("e_K_final".into(), s.e_k_final);
    m.insert("k_cms1_final".into(), s.k_cms_final[0]);
    m.insert("k_cms2_final".into(), s.k_cms_final[1]);
    (p.success, m)
}

/// The baseline entry for a summary, with the documented tolerances.
pub fn mode_baseline(s: &Summary) -> ModeBaseline {
    let (success, m) = metrics_of(s);
    ModeBaseline {
        success,
        metrics: m
            .into_iter()
            .map(|(k, v)| {
                let (abs, rel) = tolerance(&k);
                (k, Metric { value: v, abs, rel })
            })
            .collect(),
    }
}

/// `assets/baselines/<name>.json` next to a scenario in `assets/scenarios/`.
pub fn baseline_path(scenario_path: &Path, name: &str) -> PathBuf {
    let dir = scenario_path.parent().unwrap_or(Path::new("."));
    let assets = match (dir.file_name(), dir.parent()) {
        (Some(n), Some(up)) if n == "scenarios" => up.to_owned(),
        _ => dir.join(".."),
    };
    assets.join("baselines").join(format!("{name}.json"))
}

/// Reads and checks a baseline file.
pub fn load(path: &Path, scenario: &str) -> Result<BaselineFile, BaselineError> {
    let text = std::fs::read_to_string(path).map_err(|_| BaselineError::Missing {
        path: path.to_owned(),
        scenario: scenario.to_owned(),
    })?;
    let file: BaselineFile = serde_json::from_str(&text).map_err(|e| BaselineError::Malformed {
        path: path.to_owned(),
        scenario: scenario.to_owned(),
        message: e.to_string(),
    })?;
    if file.format != FORMAT {
        return Err(BaselineError::Malformed {
            path: path.to_owned(),
            scenario: scenario.to_owned(),
            message: format!("format {} (expected {FORMAT})", file.format),
        });
    }
    if file.rapier_version != rapier3d::VERSION {
        return Err(BaselineError::OtherRapier {
            path: path.to_owned(),
            scenario: scenario.to_owned(),
            found: file.rapier_version,
            expected: rapier3d::VERSION.into(),
        });
    }
    Ok(file)
}

/// One row of a check.
#[derive(Clone, Debug)]
pub struct CheckRow {
    pub mode: String,
    pub metric: String,
    pub baseline: f64,
    pub now: f64,
    pub tolerance: f64,
    pub pass: bool,
}

/// Compares a summary with a mode's baseline.
pub fn compare(mode: Mode, base: &ModeBaseline, now: &Summary) -> Vec<CheckRow> {
    let (success, m) = metrics_of(now);
    let mut rows = vec![CheckRow {
        mode: mode.name().into(),
        metric: "success".into(),
        baseline: f64::from(u8::from(base.success)),
        now: f64::from(u8::from(success)),
        tolerance: 0.0,
        pass: base.success == success,
    }];
    for (name, b) in &base.metrics {
        let v = m.get(name).copied().unwrap_or(f64::NAN);
        let both_nan = v.is_nan() && b.value.is_nan();
        rows.push(CheckRow {
            mode: mode.name().into(),
            metric: name.clone(),
            baseline: b.value,
            now: v,
            tolerance: b.abs + b.rel * b.value.abs(),
            pass: both_nan || b.passes(v),
        });
    }
    rows
}

/// The readable table of a check (metric, baseline, now, difference, tolerance).
pub fn table(rows: &[CheckRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "  {:<9} {:<22} {:>12} {:>12} {:>12} {:>11}  ",
        "mode", "metric", "baseline", "now", "difference", "tolerance"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "  {:<9} {:<22} {:>12.5} {:>12.5} {:>+12.5} {:>11.5}  {}",
            r.mode,
            r.metric,
            r.baseline,
            r.now,
            r.now - r.baseline,
            r.tolerance,
            if r.pass { "ok" } else { "FAIL" }
        );
    }
    out
}

/// Runs `scenario` in the physics with `mode` (no recording) and returns its summary; a run that
/// stopped early is an error.
pub fn run_physics(scenario: &crate::Scenario, mode: Mode) -> anyhow::Result<Summary> {
    let mut run = crate::run::Run::new(scenario.clone(), Some(mode))?;
    let s = crate::physics::simulate(&mut run, |_, _, _, _| {})?;
    if let Some(e) = &s.error {
        anyhow::bail!("{}: {e}", scenario.path.display());
    }
    Ok(s)
}

/// The `fixed` baseline of the comparison: the scenario's K_J profile scaled so that the start's
/// translational K_c has the trace of K_des (the same stiffness budget, not shaped).
pub fn same_trace_fixed(scenario: &crate::Scenario) -> anyhow::Result<crate::Scenario> {
    let cell = scenario.cell()?;
    let q0 = scenario.start_configuration(&cell)?;
    let k0 = scenario.joint_stiffness();
    let k_c = cdsim_controller::stiffness::cartesian_stiffness(&cell.state(&q0).j_rel, &k0, None)?;
    let k_des = scenario.k_desired()?;
    let c = k_des.fixed_view::<3, 3>(0, 0).trace() / k_c.fixed_view::<3, 3>(0, 0).trace();
    let mut s = scenario.clone();
    for k in s
        .spec
        .arm_a
        .joint_stiffness
        .iter_mut()
        .chain(s.spec.arm_b.joint_stiffness.iter_mut())
    {
        *k *= c;
    }
    s.spec.controller.mode = Mode::Fixed;
    Ok(s)
}
