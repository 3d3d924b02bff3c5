//! The sweep file: a base scenario, and the axes over its fields that expand it into cases.
//!
//! ```toml
//! base = "../scenarios/hole_z.toml"   # relative to the sweep file
//! seed = 1                            # of the random draws
//! samples = 8                         # draws per grid point (1 without [draw])
//!
//! [set]                               # applied to every case
//! "task.duration" = 8.0
//!
//! [grid]                              # every combination (paths alphabetical, the last fastest)
//! "physics.friction" = [0.2, 0.4, 0.8]
//! "hole.clearance" = [1e-4, 2e-4, 4e-4]
//!
//! [[variant]]                         # named sets of values: one curve each in the plots
//! label = "cds_cms"
//! set = { "controller.mode" = "cds_cms" }
//!
//! [draw]                              # seeded random values, one per sample
//! "task.hole_position_error[0]" = { uniform = [0.0, 0.002] }
//! "task.hole_orientation_error[1]" = { normal = [0.0, 0.005] }
//! ```
//!
//! A field is named by its dotted path in the scenario file, with `[i]` for an element of an
//! array. Cases are the variants × the grid × the samples, the variant outermost and the sample
//! innermost; a case's index in that expansion names it everywhere (tables, shards, resume).
//! Draw `j` is the same for every variant and grid point (common random numbers: strategies
//! are compared on the same uncertainties), from a ChaCha8 stream seeded by `seed` and `j`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::scenario::loaded::{Scenario, set_path};

/// A distribution of one drawn field.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum Distribution {
    /// Uniform on `[low, high]`.
    Uniform([f64; 2]),
    /// Gaussian `[mean, standard deviation]`.
    Normal([f64; 2]),
}

impl Distribution {
    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        match *self {
            Distribution::Uniform([lo, hi]) => lo + (hi - lo) * rng.random::<f64>(),
            Distribution::Normal([mean, sd]) => {
                // Box–Muller; 1 − u keeps the logarithm finite.
                let (u, v): (f64, f64) = (rng.random(), rng.random());
                mean + sd * (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
            }
        }
    }

    fn check(&self, field: &str) -> std::result::Result<(), String> {
        let (a, b) = match *self {
            Distribution::Uniform(p) | Distribution::Normal(p) => (p[0], p[1]),
        };
        if !(a.is_finite() && b.is_finite()) {
            return Err(format!("draw.\"{field}\": parameters must be finite"));
        }
        match self {
            Distribution::Uniform(_) if a > b => Err(format!(
                "draw.\"{field}\": uniform needs low ≤ high, got [{a}, {b}]"
            )),
            Distribution::Normal(_) if b < 0.0 => Err(format!(
                "draw.\"{field}\": the standard deviation must be ≥ 0, got {b}"
            )),
            _ => Ok(()),
        }
    }
}

/// One named variant: values set together.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    pub label: String,
    pub set: BTreeMap<String, toml::Value>,
}

/// The sweep file's tables.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The base scenario, relative to the sweep file.
    pub base: PathBuf,
    #[serde(default)]
    pub seed: u64,
    /// Draws per grid point; defaults to 1.
    pub samples: Option<usize>,
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<toml::Value>>,
    #[serde(default)]
    pub variant: Vec<Variant>,
    #[serde(default)]
    pub draw: BTreeMap<String, Distribution>,
}

/// A value of a swept parameter, as it goes into the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParamValue {
    Number(f64),
    Text(String),
}

impl ParamValue {
    fn of(v: &toml::Value) -> Self {
        match v {
            toml::Value::Float(f) => ParamValue::Number(*f),
            toml::Value::Integer(i) => ParamValue::Number(*i as f64),
            toml::Value::String(s) => ParamValue::Text(s.clone()),
            other => ParamValue::Text(other.to_string()),
        }
    }
}

/// One case of the expansion.
#[derive(Clone, Debug)]
pub struct Case {
    /// Index in the full expansion.
    pub index: usize,
    /// The swept parameters: `variant` first (if any), then the grid, then the draws.
    pub params: Vec<(String, ParamValue)>,
    /// The values this case sets on the base scenario, in order (`set`, the variant's, the
    /// grid's, the draws): dotted paths as [`Scenario::with`] takes them.
    pub edits: Vec<(String, toml::Value)>,
}

/// A loaded sweep file, expanded.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub path: PathBuf,
    /// The sweep file's text (a shard's manifest carries it, so merge can refuse a different one).
    pub text: String,
    pub spec: SweepSpec,
    /// The base scenario's path and text.
    pub base_path: PathBuf,
    pub base_text: String,
    /// The base scenario, loaded and checked.
    pub base: Scenario,
    pub cases: Vec<Case>,
}

fn fail(path: &Path, message: String) -> Error {
    Error::Parse {
        path: path.to_owned(),
        message,
    }
}

impl Sweep {
    /// Reads and expands a sweep file; nothing is validated against the scenario yet
    /// ([`Self::validate`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_owned();
        let text = std::fs::read_to_string(&path).map_err(|cause| Error::Io {
            path: path.clone(),
            what: "cannot read the sweep file",
            cause,
        })?;
        Self::from_toml(&text, path)
    }

    /// As [`Self::load`], from text; `path` names it and anchors `base`.
    pub fn from_toml(text: &str, path: impl Into<PathBuf>) -> Result<Self> {
        let path = path.into();
        let spec: SweepSpec =
            toml::from_str(text).map_err(|e| fail(&path, e.to_string().trim_end().to_owned()))?;
        let base_path = if spec.base.is_absolute() {
            spec.base.clone()
        } else {
            path.parent().unwrap_or(Path::new(".")).join(&spec.base)
        };
        let base_text = std::fs::read_to_string(&base_path).map_err(|cause| Error::Io {
            path: base_path.clone(),
            what: "cannot read the sweep's base scenario",
            cause,
        })?;
        let base = Scenario::from_toml(&base_text, &base_path)?;
        check_paths(&spec, base.table()).map_err(|m| fail(&path, m))?;
        let cases = expand(&spec).map_err(|m| fail(&path, m))?;
        Ok(Self {
            path,
            text: text.to_owned(),
            spec,
            base_path,
            base_text,
            base,
            cases,
        })
    }

    /// Loads every case as a scenario (parsing, every field's check, the URDF limits) before
    /// anything runs; the first bad case is an error naming the sweep file, the case and its
    /// parameters, and the field.
    pub fn validate(&self) -> Result<Vec<Scenario>> {
        self.cases
            .iter()
            .map(|c| {
                self.base.with(&c.edits).map_err(|e| {
                    fail(
                        &self.path,
                        format!("case {} ({}): {e}", c.index, describe(&c.params)),
                    )
                })
            })
            .collect()
    }

    /// The parameter names, in column order.
    pub fn param_names(&self) -> Vec<String> {
        self.cases
            .first()
            .map(|c| c.params.iter().map(|(k, _)| k.clone()).collect())
            .unwrap_or_default()
    }
}

/// `a = 1, b = "x"`.
pub fn describe(params: &[(String, ParamValue)]) -> String {
    params
        .iter()
        .map(|(k, v)| match v {
            ParamValue::Number(x) => format!("{k} = {x}"),
            ParamValue::Text(s) => format!("{k} = {s:?}"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Every path of the sweep set once on the base scenario's table, in the order a case sets them
/// (`set`, each variant's, the grid's, the draws'): a path that is not the scenario's is named
/// before anything is expanded. (The values are checked per case, by [`Scenario::with`].)
fn check_paths(spec: &SweepSpec, base: &toml::Table) -> std::result::Result<(), String> {
    let mut common = base.clone();
    for (field, value) in &spec.set {
        set_path(&mut common, field, value.clone()).map_err(|m| format!("set.\"{field}\": {m}"))?;
    }
    let variants: Vec<Option<&Variant>> = if spec.variant.is_empty() {
        vec![None]
    } else {
        spec.variant.iter().map(Some).collect()
    };
    for variant in variants {
        let mut t = common.clone();
        if let Some(v) = variant {
            for (field, value) in &v.set {
                set_path(&mut t, field, value.clone())
                    .map_err(|m| format!("variant {:?}: \"{field}\": {m}", v.label))?;
            }
        }
        for (field, values) in &spec.grid {
            if let Some(value) = values.first() {
                set_path(&mut t, field, value.clone())
                    .map_err(|m| format!("grid.\"{field}\": {m}"))?;
            }
        }
        for field in spec.draw.keys() {
            set_path(&mut t, field, toml::Value::Float(0.0))
                .map_err(|m| format!("draw.\"{field}\": {m}"))?;
        }
    }
    Ok(())
}

/// The most cases a sweep file may expand to: each case is checked (about 2.6 ms and 16 KB) and
/// held before any runs, so ten million cases are hours and gigabytes before the first.
pub const MAX_CASES: usize = 1_000_000;

/// Variants × grid points × samples in checked arithmetic, refused past [`MAX_CASES`] naming
/// what makes the count, before anything proportional to it is allocated.
pub fn case_count(spec: &SweepSpec) -> std::result::Result<usize, String> {
    let variants = spec.variant.len().max(1);
    let samples = spec.samples.unwrap_or(1);
    let axes: Vec<String> = spec
        .grid
        .iter()
        .map(|(k, v)| format!("grid.\"{k}\" {}", v.len()))
        .collect();
    let too_many = || {
        format!(
            "the sweep expands to more than {MAX_CASES} cases ({variants} variant(s) × {} × samples {samples}): split it into sweep files or shards of fewer",
            if axes.is_empty() {
                "no grid".to_owned()
            } else {
                axes.join(" × ")
            }
        )
    };
    let count = spec
        .grid
        .values()
        .try_fold(variants, |n, v| n.checked_mul(v.len()))
        .and_then(|n| n.checked_mul(samples))
        .ok_or_else(too_many)?;
    if count > MAX_CASES {
        return Err(too_many());
    }
    Ok(count)
}

fn expand(spec: &SweepSpec) -> std::result::Result<Vec<Case>, String> {
    for (field, d) in &spec.draw {
        d.check(field)?;
    }
    for (field, values) in &spec.grid {
        if values.is_empty() {
            return Err(format!("grid.\"{field}\" has no values"));
        }
    }
    let samples = spec.samples.unwrap_or(1);
    if samples == 0 {
        return Err("samples must be ≥ 1".into());
    }
    let mut labels = std::collections::HashSet::new();
    for v in &spec.variant {
        if !labels.insert(&v.label) {
            return Err(format!("variant label {:?} appears twice", v.label));
        }
    }
    // One path, one source: a value set twice would be silently overridden by the later.
    let mut sources: BTreeMap<&str, &str> = BTreeMap::new();
    let sections = spec
        .set
        .keys()
        .map(|k| (k, "set"))
        .chain(spec.grid.keys().map(|k| (k, "grid")))
        .chain(spec.draw.keys().map(|k| (k, "draw")));
    for (path, section) in sections {
        if let Some(first) = sources.insert(path, section) {
            return Err(format!(
                "\"{path}\" is in [{first}] and in [{section}]: give each path one source"
            ));
        }
    }
    for v in &spec.variant {
        for path in v.set.keys() {
            if let Some(section) = sources.get(path.as_str()).filter(|s| **s != "set") {
                return Err(format!(
                    "variant {:?} sets \"{path}\", which [{section}] varies: give each path one source",
                    v.label
                ));
            }
        }
    }
    let count = case_count(spec)?;
    let common: Vec<(String, toml::Value)> = spec
        .set
        .iter()
        .map(|(f, v)| (f.clone(), v.clone()))
        .collect();
    let variants: Vec<Option<&Variant>> = if spec.variant.is_empty() {
        vec![None]
    } else {
        spec.variant.iter().map(Some).collect()
    };
    let grid: Vec<(&String, &Vec<toml::Value>)> = spec.grid.iter().collect();
    let grid_points: usize = grid.iter().map(|(_, v)| v.len()).product();
    debug_assert!(variants.len() * grid_points * samples == count);
    let draws: Vec<Vec<(String, f64)>> = (0..samples)
        .map(|j| {
            let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
            rng.set_stream(j as u64);
            spec.draw
                .iter()
                .map(|(f, d)| (f.clone(), d.sample(&mut rng)))
                .collect()
        })
        .collect();
    let mut cases = Vec::with_capacity(variants.len() * grid_points * samples);
    for variant in &variants {
        for g in 0..grid_points {
            for draw in &draws {
                let mut edits = common.clone();
                let mut params = Vec::new();
                if let Some(v) = variant {
                    for (field, value) in &v.set {
                        edits.push((field.clone(), value.clone()));
                    }
                    params.push(("variant".to_owned(), ParamValue::Text(v.label.clone())));
                }
                // Mixed radix over the grid, the last path fastest.
                let mut rest = g;
                let mut picks = vec![0; grid.len()];
                for (i, (_, values)) in grid.iter().enumerate().rev() {
                    picks[i] = rest % values.len();
                    rest /= values.len();
                }
                for ((field, values), &k) in grid.iter().zip(&picks) {
                    edits.push(((*field).clone(), values[k].clone()));
                    params.push(((*field).clone(), ParamValue::of(&values[k])));
                }
                for (field, x) in draw {
                    edits.push((field.clone(), toml::Value::Float(*x)));
                    params.push((field.clone(), ParamValue::Number(*x)));
                }
                let index = cases.len();
                cases.push(Case {
                    index,
                    params,
                    edits,
                });
            }
        }
    }
    Ok(cases)
}
