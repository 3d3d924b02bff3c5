//! Contact-force regression baselines: `assets/baselines/<scenario>.json`, one entry per mode, with
//! the settings that produced them and a tolerance per metric; and the commands on them
//! (`cdsim bless`, `cdsim check`, `cdsim compare`).
//!
//! Tolerances have a provenance (`metrics::regression`): each is `k · spread + floor`, the spread
//! measured by `cdsim bless` over runs from float-level perturbations of the start posture, and
//! stored with it; success must match exactly. The same machine reproduces every metric bit for
//! bit (determinism test); the tolerances absorb what rounding differences across machines and
//! compilers do to a chaotic contact, while a physical change (friction ×2, another clearance)
//! moves the forces well past them, and a change of 20 % in any pinned metric fails (tested).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use cdsim_controller::controller::Mode;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::metrics::regression::{PERTURBATION_RAD, PIN_LIMIT, SPREAD_K, SPREAD_RUNS};
use crate::run::controllers::Registry;
use crate::run::paper::PaperController;
use crate::run::runner::{RunJob, completed};
use crate::run::summary::Summary;
use crate::scenario::loaded::Scenario;

/// Format version of the baseline files.
pub const FORMAT: u32 = 2;

/// One metric's baseline value and tolerance, with where the tolerance comes from.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Metric {
    /// NaN (`null`) for a metric the run did not reach (no insertion: no time to insert).
    #[serde(deserialize_with = "crate::json_matrix::nan_as_null::number")]
    pub value: f64,
    /// A run passes when |now − value| ≤ tolerance (the metric's unit).
    pub tolerance: f64,
    /// The largest |perturbed − value| over the provenance's runs.
    pub spread: f64,
    /// The metric's floor (its resolution).
    pub floor: f64,
    /// Why a tolerance ≥ 50 % of the value stands, written by the bless that made it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

impl Metric {
    /// Whether `now` is within tolerance.
    pub fn passes(&self, now: f64) -> bool {
        (now - self.value).abs() <= self.tolerance
    }
}

/// How a baseline's tolerances were measured.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// Perturbed runs per mode.
    pub runs: usize,
    /// Each start joint angle moved by a seeded uniform draw in ± this (rad).
    pub perturbation_rad: f64,
    /// tolerance = k · spread + floor.
    pub k: f64,
    /// A metric whose tolerance would be this fraction of its value or more is not pinned.
    pub pin_limit: f64,
}

impl Default for Provenance {
    fn default() -> Self {
        Self {
            runs: SPREAD_RUNS,
            perturbation_rad: PERTURBATION_RAD,
            k: SPREAD_K,
            pin_limit: PIN_LIMIT,
        }
    }
}

/// What a baseline entry ran: the paper's controller in a mode, or another registered
/// controller kind (`[controller] kind`); written as its name (`cds_cms`, `spiral_search`).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Entry {
    Paper(Mode),
    Kind(String),
}

impl Entry {
    /// `cds_cms`, `cms_only`, `fixed`, or the kind's name.
    pub fn name(&self) -> &str {
        match self {
            Entry::Paper(m) => m.name(),
            Entry::Kind(k) => k,
        }
    }

    /// The entries a scenario's baseline has by default: the paper's three modes, or its own
    /// kind.
    pub fn of(scenario: &Scenario) -> Vec<Entry> {
        let kind = &scenario.spec().controller.kind;
        if kind == PaperController::NAME {
            Mode::ALL.into_iter().map(Entry::Paper).collect()
        } else {
            vec![Entry::Kind(kind.clone())]
        }
    }
}

impl std::fmt::Display for Entry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Entry {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Entry {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Ok(match name.parse::<Mode>() {
            Ok(m) => Entry::Paper(m),
            Err(_) => Entry::Kind(name),
        })
    }
}

/// The baseline of one mode.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModeBaseline {
    pub success: bool,
    pub metrics: BTreeMap<String, Metric>,
    /// The metrics left unpinned, each with why (its measured spread).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub unpinned: BTreeMap<String, String>,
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
    /// How the tolerances were measured.
    pub provenance: Provenance,
    /// Keyed by mode (`cds_cms`, `cms_only`, `fixed`) or controller kind.
    pub modes: BTreeMap<Entry, ModeBaseline>,
}

/// The baseline entry for the nominal summary, its tolerances from the spread of the `perturbed`
/// summaries (runs of the same entry from perturbed start postures). Fails when a perturbed run
/// does not end as the nominal one (success, or a metric reached in one and not the other): a
/// baseline on that edge would pass or fail by rounding.
pub fn mode_baseline(
    nominal: &Summary,
    perturbed: &[Summary],
    provenance: &Provenance,
) -> std::result::Result<ModeBaseline, String> {
    let success = |s: &Summary| s.physics.as_ref().is_some_and(|p| p.success);
    if let Some(i) = perturbed
        .iter()
        .position(|p| success(p) != success(nominal))
    {
        return Err(format!(
            "perturbed run {} (start posture moved by ≤ {:e} rad) {} where the nominal run {}: the outcome is on a knife edge, not a baseline",
            i + 1,
            provenance.perturbation_rad,
            if success(&perturbed[i]) {
                "inserted"
            } else {
                "did not insert"
            },
            if success(nominal) {
                "inserted"
            } else {
                "did not"
            },
        ));
    }
    let runs: Vec<BTreeMap<&str, f64>> = perturbed
        .iter()
        .map(|p| {
            let metrics = p.regression_metrics().into_iter();
            metrics.map(|x| (x.name, x.value)).collect()
        })
        .collect();
    let (mut metrics, mut unpinned) = (BTreeMap::new(), BTreeMap::new());
    for m in nominal.regression_metrics() {
        let mut spread = 0.0_f64;
        for (i, run) in runs.iter().enumerate() {
            let v = run.get(m.name).copied().unwrap_or(f64::NAN);
            match (v.is_nan(), m.value.is_nan()) {
                (true, true) => {}
                (false, false) => spread = spread.max((v - m.value).abs()),
                _ => {
                    return Err(format!(
                        "{}: perturbed run {} {} it, the nominal run {}",
                        m.name,
                        i + 1,
                        if v.is_nan() {
                            "did not reach"
                        } else {
                            "reached"
                        },
                        if m.value.is_nan() { "did not" } else { "did" }
                    ));
                }
            }
        }
        let tolerance = provenance.k * spread + m.floor;
        let share = 100.0 * tolerance / m.value.abs();
        if tolerance >= provenance.pin_limit * m.value.abs() && spread > 0.0 {
            unpinned.insert(
                m.name.to_owned(),
                format!(
                    "not pinned: its spread over {} perturbed starts is {spread:.4} ({:.1} % of {:.4}), so a tolerance of {} × that + floor {} would be {share:.0} % of the value, too wide to catch a {:.0} % regression",
                    perturbed.len(),
                    100.0 * spread / m.value.abs(),
                    m.value,
                    provenance.k,
                    m.floor,
                    100.0 * provenance.pin_limit
                ),
            );
            continue;
        }
        let note = (tolerance >= 0.5 * m.value.abs()).then(|| {
            format!(
                "tolerance {tolerance:.4} is {share:.0} % of the value {:.4}: the perturbed starts do not move it; the floor {} is the metric's resolution",
                m.value, m.floor
            )
        });
        metrics.insert(
            m.name.to_owned(),
            Metric {
                value: m.value,
                tolerance,
                spread,
                floor: m.floor,
                note,
            },
        );
    }
    Ok(ModeBaseline {
        success: success(nominal),
        metrics,
        unpinned,
    })
}

/// `scenario` with every start joint angle moved by a draw in ±`amplitude` (seeded by `seed`).
pub fn perturbed_start(scenario: &Scenario, amplitude: f64, seed: u64) -> Result<Scenario> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let s = scenario.spec();
    let mut moved = |q: &[f64]| {
        toml::Value::Array(
            q.iter()
                .map(|v| toml::Value::Float(v + rng.random_range(-amplitude..=amplitude)))
                .collect(),
        )
    };
    let (a, b) = (moved(&s.arm_a.q_init), moved(&s.arm_b.q_init));
    scenario.with(&[("arm_a.q_init", a), ("arm_b.q_init", b)])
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

/// Why a baseline cannot be used, with the command that fixes it.
fn unusable(path: &Path, scenario: &str, why: &str) -> Error {
    Error::Baseline {
        path: path.to_owned(),
        message: format!("{why}; re-bless with `cdsim bless {scenario}`"),
    }
}

/// Reads and checks a baseline file; `scenario` (its scenario file) names the fix in errors.
pub fn load(path: &Path, scenario: &str) -> Result<BaselineFile> {
    let text = std::fs::read_to_string(path).map_err(|_| Error::Baseline {
        path: path.to_owned(),
        message: format!("no baseline; create it with `cdsim bless {scenario}`"),
    })?;
    let file: BaselineFile = serde_json::from_str(&text)
        .map_err(|e| unusable(path, scenario, &format!("malformed baseline ({e})")))?;
    if file.format != FORMAT {
        return Err(unusable(
            path,
            scenario,
            &format!(
                "malformed baseline (format {}, expected {FORMAT})",
                file.format
            ),
        ));
    }
    // A baseline that would compare nothing, or pass anything, is not a baseline.
    if file.modes.is_empty() {
        return Err(unusable(path, scenario, "malformed baseline (no modes)"));
    }
    for (mode, entry) in &file.modes {
        if let Entry::Kind(k) = mode
            && (k == PaperController::NAME || k.is_empty())
        {
            return Err(unusable(
                path,
                scenario,
                &format!(
                    "malformed baseline (unknown mode `{k}`; the paper's controller is entered by its mode: {})",
                    Mode::ALL.map(Mode::name).join(", ")
                ),
            ));
        }
        if entry.metrics.is_empty() {
            return Err(unusable(
                path,
                scenario,
                &format!("malformed baseline (`{mode}` has no metrics)"),
            ));
        }
        for (name, m) in &entry.metrics {
            let k = file.provenance.k;
            let derived = k * m.spread + m.floor;
            let sane = [m.tolerance, m.spread, m.floor, k]
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0)
                && (m.tolerance - derived).abs() <= 1e-9 * derived.max(1.0);
            if !sane {
                return Err(unusable(
                    path,
                    scenario,
                    &format!(
                        "malformed baseline (`{mode}` `{name}`: tolerance {} is not k·spread + floor = {k}·{} + {}, all finite and ≥ 0)",
                        m.tolerance, m.spread, m.floor
                    ),
                ));
            }
            if m.tolerance >= 0.5 * m.value.abs() && m.note.is_none() {
                return Err(unusable(
                    path,
                    scenario,
                    &format!(
                        "malformed baseline (`{mode}` `{name}`: tolerance {} is ≥ 50 % of the value {} with no note saying why)",
                        m.tolerance, m.value
                    ),
                ));
            }
        }
    }
    if file.rapier_version != rapier3d::VERSION {
        return Err(unusable(
            path,
            scenario,
            &format!(
                "baseline made with rapier {}, this build has {}",
                file.rapier_version,
                rapier3d::VERSION
            ),
        ));
    }
    Ok(file)
}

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

/// Runs `scenario` in the physics with `mode` (no recording) and returns its summary; a run that
/// stopped early is an error.
pub fn run_physics(scenario: &Scenario, mode: Mode) -> Result<Summary> {
    run_entry(scenario, &Entry::Paper(mode), &Registry::builtin())
}

/// Runs `entry` of `scenario` in the physics (the paper's controller in its mode, or the
/// scenario's own controller kind from `registry`); a run that stopped early is an error.
pub fn run_entry(scenario: &Scenario, entry: &Entry, registry: &Registry) -> Result<Summary> {
    let job = RunJob::default().registry(registry);
    match entry {
        Entry::Paper(mode) => {
            let paper = scenario.with(&[("controller.kind", PaperController::NAME.into())])?;
            completed(job.mode(*mode), &paper, mode.name())
        }
        Entry::Kind(kind) if *kind == scenario.spec().controller.kind => {
            completed(job, scenario, kind)
        }
        Entry::Kind(kind) => Err(Error::Request {
            path: scenario.path.clone(),
            message: format!(
                "the baseline has `{kind}`, the scenario runs controller.kind = `{}`",
                scenario.spec().controller.kind
            ),
        }),
    }
}

/// The `fixed` baseline of the comparison: the scenario's K_J profile scaled so that the start's
/// translational K_c has the trace of K_des (the same stiffness budget, not shaped).
pub fn same_trace_fixed(scenario: &Scenario) -> Result<Scenario> {
    let cell = scenario.cell();
    let q0 = scenario.start_configuration(&cell)?;
    let k0 = scenario.joint_stiffness();
    let k_c = cdsim_controller::stiffness::cartesian_stiffness(&cell.state(&q0).j_rel, &k0, None)
        .map_err(|cause| Error::Controller {
        what: format!("{}: K_c at the start", scenario.path.display()),
        cause,
    })?;
    let k_des = scenario.k_desired()?;
    let c = k_des.fixed_view::<3, 3>(0, 0).trace() / k_c.fixed_view::<3, 3>(0, 0).trace();
    let scaled = |k: &[f64]| toml::Value::Array(k.iter().map(|k| (k * c).into()).collect());
    let spec = scenario.spec();
    scenario.with(&[
        ("arm_a.joint_stiffness", scaled(&spec.arm_a.joint_stiffness)),
        ("arm_b.joint_stiffness", scaled(&spec.arm_b.joint_stiffness)),
        ("controller.mode", Mode::Fixed.name().into()),
    ])
}

/// The isotropic run of the comparison: the scenario with K_des's translational block replaced by
/// its value along the hole axis in every direction (as stiff sideways as along the hole: what
/// pushing through friction needs without shaping), tracked by cds_cms.
pub fn isotropic(scenario: &Scenario) -> Result<Scenario> {
    let k_des = scenario.k_desired()?;
    let a = scenario.spec().object.hole_axis.index();
    let axial = k_des[(a, a)];
    let mut k = k_des;
    for i in 0..3 {
        for j in 0..3 {
            k[(i, j)] = if i == j { axial } else { 0.0 };
        }
    }
    let matrix = crate::json_matrix::rows(&k)
        .into_iter()
        .map(|row| toml::Value::Array(row.into_iter().map(toml::Value::from).collect()))
        .collect();
    let mut stiffness = toml::Table::new();
    stiffness.insert("matrix".into(), toml::Value::Array(matrix));
    let s = scenario.with(&[
        ("stiffness", toml::Value::Table(stiffness)),
        ("controller.mode", Mode::CdsCms.name().into()),
    ])?;
    s.k_desired()?;
    Ok(s)
}

fn stdout_error(cause: std::io::Error) -> Error {
    Error::Io {
        path: "<stdout>".into(),
        what: "cannot print",
        cause,
    }
}

/// `cdsim bless`: fresh physics runs of `modes` (all when empty) rewrite each scenario's
/// baseline, printing to `out` what changed.
pub fn bless(
    paths: &[PathBuf],
    modes: &[Mode],
    registry: &Registry,
    out: &mut dyn Write,
) -> Result<()> {
    for path in paths {
        let scenario = Scenario::load(path)?;
        let modes: Vec<Entry> = if modes.is_empty() {
            Entry::of(&scenario)
        } else {
            modes.iter().map(|m| Entry::Paper(*m)).collect()
        };
        let name = scenario.spec().name.clone();
        let file = baseline_path(path, &name);
        let old = load(&file, &path.display().to_string()).ok();
        let settings = serde_json::to_value(scenario.spec())
            .map_err(|e| Error::serialise(path, "the scenario's settings", e))?;
        let mut new = BaselineFile {
            format: FORMAT,
            scenario: name.clone(),
            rapier_version: rapier3d::VERSION.into(),
            settings,
            provenance: Provenance::default(),
            modes: old.as_ref().map(|o| o.modes.clone()).unwrap_or_default(),
        };
        let starts: Vec<Scenario> = (0..new.provenance.runs as u64)
            .map(|seed| perturbed_start(&scenario, new.provenance.perturbation_rad, seed))
            .collect::<Result<_>>()?;
        for mode in modes {
            use rayon::prelude::*;
            let summary = run_entry(&scenario, &mode, registry)?;
            let perturbed: Vec<Summary> = starts
                .par_iter()
                .map(|s| run_entry(s, &mode, registry))
                .collect::<Result<_>>()?;
            let entry = mode_baseline(&summary, &perturbed, &new.provenance).map_err(|why| {
                Error::Baseline {
                    path: path.clone(),
                    message: format!("{mode}: cannot bless: {why}"),
                }
            })?;
            let notes = entry
                .metrics
                .iter()
                .filter_map(|(k, m)| Some((k, m.note.as_ref()?)));
            for (metric, why) in notes.chain(&entry.unpinned) {
                writeln!(out, "{name} {mode}: {metric}: {why}").map_err(stdout_error)?;
            }
            let report = match old.as_ref().and_then(|o| o.modes.get(&mode)) {
                Some(prev) => {
                    let changed: Vec<_> = compare(&mode, prev, &summary)
                        .into_iter()
                        .filter(|r| r.now.to_bits() != r.baseline.to_bits())
                        .collect();
                    if changed.is_empty() {
                        format!("{name} {mode}: unchanged\n")
                    } else {
                        format!("{name} {mode}: changed\n{}", table(&changed))
                    }
                }
                None => format!("{name} {mode}: new baseline\n"),
            };
            out.write_all(report.as_bytes()).map_err(stdout_error)?;
            new.modes.insert(mode, entry);
        }
        let io = |cause| Error::Io {
            path: file.clone(),
            what: "cannot write the baseline",
            cause,
        };
        if let Some(dir) = file.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let text = serde_json::to_string_pretty(&new)
            .map_err(|e| Error::serialise(&file, "the baseline", e))?;
        std::fs::write(&file, text + "\n").map_err(io)?;
        writeln!(out, "wrote {}", file.display()).map_err(stdout_error)?;
    }
    Ok(())
}

/// How `cdsim check` runs and what it writes beside its table.
#[derive(Clone, Debug, Default)]
pub struct CheckOptions {
    /// Modes to check (empty: every mode in the baseline).
    pub modes: Vec<Mode>,
    /// The baseline file (default: `assets/baselines/<name>.json` beside the scenario's folder);
    /// only with one scenario.
    pub baseline: Option<PathBuf>,
    /// Write a JUnit XML report here: a test case per metric per mode.
    pub junit: Option<PathBuf>,
    /// Print one JSON object instead of the text.
    pub json: bool,
    /// Check a scenario whose settings differ from the ones blessed (they are still reported).
    pub allow_changed_scenario: bool,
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

/// The leaves of two JSON values that differ, as dotted paths (`[i]` for array elements); a key
/// only `b` has is not a difference (`a` is the older).
pub fn differing_paths(a: &serde_json::Value, b: &serde_json::Value) -> Vec<String> {
    fn walk(prefix: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
        use serde_json::Value;
        let join = |k: &str| {
            if prefix.is_empty() {
                k.to_owned()
            } else {
                format!("{prefix}.{k}")
            }
        };
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    match (x.get(k), y.get(k)) {
                        (Some(u), Some(v)) => walk(&join(k), u, v, out),
                        // A field the blessed settings lack is one added to cdsim since (at
                        // its default then): not a change of the scenario.
                        (None, Some(_)) => {}
                        _ => out.push(join(k)),
                    }
                }
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
                for (i, (u, v)) in x.iter().zip(y).enumerate() {
                    walk(&format!("{prefix}[{i}]"), u, v, out);
                }
            }
            _ if a != b => out.push(prefix.to_owned()),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", a, b, &mut out);
    out
}

/// `cdsim check`: each scenario's modes run in the physics and compared with the baseline;
/// prints a line per mode (the table of a failing one), or one JSON object with `--json`, and
/// writes JUnit XML if asked. A scenario whose settings differ from the blessed ones is refused
/// (naming the fields) unless `allow_changed_scenario`. An error when any metric is past its
/// tolerance.
pub fn check(
    paths: &[PathBuf],
    opts: &CheckOptions,
    registry: &Registry,
    out: &mut dyn Write,
) -> Result<Vec<ScenarioCheck>> {
    if opts.baseline.is_some() && paths.len() != 1 {
        return Err(Error::Request {
            path: opts.baseline.clone().unwrap_or_default(),
            message: format!(
                "--baseline names one baseline: give one scenario, not {}",
                paths.len()
            ),
        });
    }
    if let Some(p) = &opts.junit {
        // Writable before anything runs (and left as it was).
        let existed = p.exists();
        std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(p)
            .and_then(|_| {
                if existed {
                    Ok(())
                } else {
                    std::fs::remove_file(p)
                }
            })
            .map_err(|cause| Error::Io {
                path: p.clone(),
                what: "cannot write the JUnit report",
                cause,
            })?;
    }
    let result = check_all(paths, opts, registry, out);
    if let Some(p) = &opts.junit {
        let xml = match &result {
            Ok((checks, _)) => junit(checks),
            Err(e) => junit_error(&e.to_string()),
        };
        crate::studies::sweep::table::write_atomically(p, xml.as_bytes())?;
    }
    let (checks, failed) = result?;
    if opts.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({
            "passed": failed.is_empty(),
            "scenarios": checks,
        }))
        .map_err(|e| Error::serialise(Path::new("stdout"), "the check", e))?;
        writeln!(out, "{text}").map_err(stdout_error)?;
    }
    if failed.is_empty() {
        Ok(checks)
    } else {
        Err(Error::Request {
            path: paths.first().cloned().unwrap_or_default(),
            message: format!("contact-force regression in {}", failed.join(", ")),
        })
    }
}

/// A JUnit report of a check that could not run: one test case in error.
fn junit_error(message: &str) -> String {
    let m = xml_escape(message);
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"cdsim check\" tests=\"1\" failures=\"0\" errors=\"1\">\n  <testsuite name=\"cdsim check\" tests=\"1\" failures=\"0\" errors=\"1\">\n    <testcase classname=\"cdsim\" name=\"check\"><error message=\"{m}\" type=\"error\">{m}</error></testcase>\n  </testsuite>\n</testsuites>\n"
    )
}

type Checked = (Vec<ScenarioCheck>, Vec<String>);

fn check_all(
    paths: &[PathBuf],
    opts: &CheckOptions,
    registry: &Registry,
    out: &mut dyn Write,
) -> Result<Checked> {
    let mut failed = Vec::new();
    let mut checks = Vec::new();
    for path in paths {
        let scenario = Scenario::load(path)?;
        let name = scenario.spec().name.clone();
        let file = opts
            .baseline
            .clone()
            .unwrap_or_else(|| baseline_path(path, &name));
        let shown = path.display().to_string();
        let base = load(&file, &shown)?;
        let settings = serde_json::to_value(scenario.spec())
            .map_err(|e| Error::serialise(path, "the scenario's settings", e))?;
        let changed = differing_paths(&base.settings, &settings);
        if !changed.is_empty() {
            let list = changed.join(", ");
            if !opts.allow_changed_scenario {
                return Err(Error::Baseline {
                    path: file.clone(),
                    message: format!(
                        "{shown} differs from the scenario blessed in this baseline in {list}: \
                         re-bless with `cdsim bless {shown}`, or check anyway with \
                         --allow-changed-scenario"
                    ),
                });
            }
            if !opts.json {
                writeln!(
                    out,
                    "{name}: the scenario differs from the blessed one in {list}"
                )
                .map_err(stdout_error)?;
            }
        }
        let wanted: Vec<Entry> = if opts.modes.is_empty() {
            base.modes.keys().cloned().collect()
        } else {
            opts.modes.iter().map(|m| Entry::Paper(*m)).collect()
        };
        let mut rows_all = Vec::new();
        let mut wall = BTreeMap::new();
        for mode in wanted {
            let entry = base.modes.get(&mode).ok_or_else(|| Error::Baseline {
                path: file.clone(),
                message: format!(
                    "no `{mode}` entry; bless it with `cdsim bless {shown} --mode {mode}`"
                ),
            })?;
            let summary = run_entry(&scenario, &mode, registry)?;
            wall.insert(mode.name().to_owned(), summary.timing.wall_time_s);
            let rows = compare(&mode, entry, &summary);
            let bad = rows.iter().filter(|r| !r.pass).count();
            if bad > 0 {
                failed.push(format!("{name} {mode}"));
            }
            if !opts.json {
                let mut report = if bad == 0 {
                    format!("{name} {mode}: ok\n")
                } else {
                    format!("{name} {mode}: {bad} metric(s) past tolerance\n")
                };
                if bad > 0 {
                    report.push_str(&table(&rows));
                }
                out.write_all(report.as_bytes()).map_err(stdout_error)?;
            }
            rows_all.extend(rows);
        }
        checks.push(ScenarioCheck {
            scenario: name,
            baseline: file,
            changed_settings: changed,
            rows: rows_all,
            wall_time_s: wall,
        });
    }
    Ok((checks, failed))
}

/// `s` with the five characters XML and HTML reserve escaped.
pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// The checks as JUnit XML: a `testsuite` per scenario, a `testcase` per metric per mode
/// (`classname` `<scenario>.<mode>`), a `failure` with value, baseline and tolerance.
pub fn junit(checks: &[ScenarioCheck]) -> String {
    let total: usize = checks.iter().map(|c| c.rows.len()).sum();
    let failures: usize = checks
        .iter()
        .map(|c| c.rows.iter().filter(|r| !r.pass).count())
        .sum();
    let time: f64 = checks.iter().flat_map(|c| c.wall_time_s.values()).sum();
    let mut x = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"cdsim check\" tests=\"{total}\" failures=\"{failures}\" errors=\"0\" time=\"{time:.3}\">\n"
    );
    for c in checks {
        let fails = c.rows.iter().filter(|r| !r.pass).count();
        let t: f64 = c.wall_time_s.values().sum();
        x.push_str(&format!(
            "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{fails}\" errors=\"0\" skipped=\"0\" time=\"{t:.3}\">\n",
            xml_escape(&c.scenario),
            c.rows.len()
        ));
        if !c.changed_settings.is_empty() {
            x.push_str(&format!(
                "    <properties><property name=\"changed_settings\" value=\"{}\"/></properties>\n",
                xml_escape(&c.changed_settings.join(", "))
            ));
        }
        for r in &c.rows {
            let class = xml_escape(&format!("{}.{}", c.scenario, r.mode));
            let name = xml_escape(&r.metric);
            if r.pass {
                x.push_str(&format!(
                    "    <testcase classname=\"{class}\" name=\"{name}\" time=\"0\"/>\n"
                ));
            } else {
                let msg = xml_escape(&format!(
                    "{} = {} against the baseline {} (difference {:+}, tolerance {})",
                    r.metric,
                    r.now,
                    r.baseline,
                    r.now - r.baseline,
                    r.tolerance
                ));
                x.push_str(&format!(
                    "    <testcase classname=\"{class}\" name=\"{name}\" time=\"0\"><failure message=\"{msg}\" type=\"regression\">{msg}</failure></testcase>\n"
                ));
            }
        }
        x.push_str("  </testsuite>\n");
    }
    x.push_str("</testsuites>\n");
    x
}

/// `cdsim compare`: cds_cms, cms_only, the same-trace fixed profile and the isotropic stiffness of
/// each scenario in the physics, as a markdown table (e_K against each run's own target); each run's summary is also written to `summaries` if given
/// (`<scenario>_<label>.json`).
pub fn compare_modes(
    paths: &[PathBuf],
    summaries: Option<&Path>,
    registry: &Registry,
    out: &mut dyn Write,
) -> Result<()> {
    let header = "| scenario | mode | e_K final | success | jammed | time to insert (s) | peak lateral force (N) | peak axial force (N) |\n|---|---|---|---|---|---|---|---|\n";
    out.write_all(header.as_bytes()).map_err(stdout_error)?;
    for path in paths {
        let scenario = Scenario::load(path)?;
        let kind = scenario.spec().controller.kind.clone();
        let runs = [
            (
                "cds_cms",
                "cds_cms",
                scenario.clone(),
                Entry::Paper(Mode::CdsCms),
            ),
            (
                "cms_only",
                "cms_only",
                scenario.clone(),
                Entry::Paper(Mode::CmsOnly),
            ),
            (
                "fixed (same trace)",
                "fixed_same_trace",
                same_trace_fixed(&scenario)?,
                Entry::Paper(Mode::Fixed),
            ),
            (
                "isotropic (K_des axial in every direction)",
                "isotropic",
                isotropic(&scenario)?,
                Entry::Paper(Mode::CdsCms),
            ),
        ]
        .into_iter()
        // The scenario's own controller kind, when it is not the paper's.
        .chain((kind != PaperController::NAME).then(|| {
            (
                kind.as_str(),
                kind.as_str(),
                scenario.clone(),
                Entry::Kind(kind.clone()),
            )
        }));
        for (label, file_label, s, entry) in runs {
            let r = run_entry(&s, &entry, registry)?;
            if let Some(dir) = summaries {
                r.write(&dir.join(format!("{}_{file_label}.json", scenario.spec().name)))?;
            }
            let p = r.physics.clone().unwrap_or_default();
            let row = format!(
                "| {} | {label} | {:.1} % | {} | {} | {} | {:.2} | {:.2} |\n",
                scenario.spec().name,
                100.0 * r.e_k_final,
                if p.success { "yes" } else { "no" },
                p.jam_time_s.map_or("no".into(), |t| format!(
                    "{} at {t:.3} s",
                    if p.wedged { "wedged" } else { "yes" }
                )),
                p.time_to_insert_s.map_or("—".into(), |t| format!("{t:.3}")),
                p.peak_lateral_force_n,
                p.peak_axial_force_n
            );
            out.write_all(row.as_bytes()).map_err(stdout_error)?;
        }
    }
    Ok(())
}
