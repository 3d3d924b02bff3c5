//! The baseline file: `assets/baselines/<scenario>.json`, one entry per mode with the settings
//! that produced it and a tolerance per metric; read and checked before a check runs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cdsim_controller::controller::Mode;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::metrics::regression::{PERTURBATION_RAD, PIN_LIMIT, SPREAD_K, SPREAD_RUNS};
use crate::run::paper::PaperController;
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

/// `assets/baselines/<name>.json` next to a scenario in `assets/scenarios/`; a scenario in a
/// folder under it keeps that folder (`scenarios/nist/` → `baselines/nist/`).
pub fn baseline_path(scenario_path: &Path, name: &str) -> PathBuf {
    let dir = scenario_path.parent().unwrap_or(Path::new("."));
    let mut sub = Vec::new();
    let mut at = dir;
    while let (Some(n), Some(up)) = (at.file_name(), at.parent()) {
        if n == "scenarios" {
            let mut file = up.join("baselines");
            file.extend(sub.iter().rev());
            return file.join(format!("{name}.json"));
        }
        sub.push(n.to_owned());
        at = up;
    }
    dir.join("..")
        .join("baselines")
        .join(format!("{name}.json"))
}

/// Why a baseline cannot be used, with the command that fixes it.
pub(super) fn unusable(path: &Path, scenario: &str, why: &str) -> Error {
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
    // The controller kind the blessed scenario ran: an entry is one of the paper's modes (a
    // scenario of the paper's controller) or that kind, and nothing else, so a misspelt mode is
    // refused by name instead of read as a kind.
    let kind = file.settings["controller"]["kind"]
        .as_str()
        .unwrap_or(PaperController::NAME);
    for (mode, entry) in &file.modes {
        let known = match mode {
            Entry::Paper(_) => kind == PaperController::NAME,
            Entry::Kind(k) => k == kind && k != PaperController::NAME,
        };
        if !known {
            return Err(unusable(
                path,
                scenario,
                &format!(
                    "malformed baseline (modes.{mode}: not an entry of a scenario whose controller.kind is `{kind}`; {})",
                    if kind == PaperController::NAME {
                        format!(
                            "the paper's controller is entered by its mode: {}",
                            Mode::ALL.map(Mode::name).join(", ")
                        )
                    } else {
                        format!("its entry is `{kind}`")
                    }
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
