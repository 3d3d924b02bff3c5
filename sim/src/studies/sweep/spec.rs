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

/// A loaded sweep file, its expansion computed case by case: the case at an index is a pure
/// function of the sweep file, so a shard expands, checks and holds only its own cases.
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
    pub expansion: Expansion,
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
        let spec = parse(text, &path)?;
        let base_path = base_path(&spec, &path);
        let base_text = std::fs::read_to_string(&base_path).map_err(|cause| Error::Io {
            path: base_path.clone(),
            what: "cannot read the sweep's base scenario",
            cause,
        })?;
        Self::from_texts(text, path, &base_text, base_path)
    }

    /// A sweep from its text and its base scenario's text (as a manifest stores them): `path`
    /// and `base_path` name them in messages, and the base's path anchors its own files.
    pub fn from_texts(
        text: &str,
        path: impl Into<PathBuf>,
        base_text: &str,
        base_path: impl Into<PathBuf>,
    ) -> Result<Self> {
        let path = path.into();
        let base_path = base_path.into();
        let spec = parse(text, &path)?;
        let base = Scenario::from_toml(base_text, &base_path)?;
        check_paths(&spec, base.table()).map_err(|m| fail(&path, m))?;
        let expansion = Expansion::new(&spec).map_err(|m| fail(&path, m))?;
        Ok(Self {
            path,
            text: text.to_owned(),
            spec,
            base_path,
            base_text: base_text.to_owned(),
            base,
            expansion,
        })
    }

    /// The number of cases.
    pub fn len(&self) -> usize {
        self.expansion.len()
    }

    /// Whether the sweep has no case (it never has: every axis has a value).
    pub fn is_empty(&self) -> bool {
        self.expansion.len() == 0
    }

    /// Case `index` of the expansion (`index < len()`).
    pub fn case(&self, index: usize) -> Case {
        self.expansion.case(index)
    }

    /// The scenario of one case: the base with the case's values set, every field checked; an
    /// error names the sweep file, the case and its parameters, and the field.
    pub fn scenario(&self, case: &Case) -> Result<Scenario> {
        self.base.with(&case.edits).map_err(|e| {
            // The base scenario's own path would point at a file that does not hold the value.
            let what = match &e {
                Error::Parse { path, message } if *path == self.base_path => message.clone(),
                Error::Field { path, cause } if *path == self.base_path => cause.to_string(),
                other => other.to_string(),
            };
            fail(
                &self.path,
                format!(
                    "case {} ({}): {what} (the base scenario {} with the case's values)",
                    case.index,
                    describe(&case.params),
                    self.base_path.display()
                ),
            )
        })
    }

    /// Loads every case as a scenario (parsing, every field's check, the URDF limits) before
    /// anything runs; the first bad case is an error naming the sweep file, the case and its
    /// parameters, and the field. (For a whole sweep held in memory; a run checks its shard's
    /// cases one at a time.)
    pub fn validate(&self) -> Result<Vec<Scenario>> {
        (0..self.len())
            .map(|i| self.scenario(&self.case(i)))
            .collect()
    }

    /// The parameter names, in column order.
    pub fn param_names(&self) -> Vec<String> {
        self.expansion.param_names()
    }
}

/// The sweep file's tables, an error naming the file.
pub fn parse(text: &str, path: &Path) -> Result<SweepSpec> {
    toml::from_str(text).map_err(|e| fail(path, e.to_string().trim_end().to_owned()))
}

/// `base`, relative to the sweep file unless absolute.
fn base_path(spec: &SweepSpec, sweep_file: &Path) -> PathBuf {
    if spec.base.is_absolute() {
        spec.base.clone()
    } else {
        sweep_file
            .parent()
            .unwrap_or(Path::new("."))
            .join(&spec.base)
    }
}

/// What a label or a swept path becomes in a file name and an entity path: letters and digits
/// of any script kept, `-` kept, anything else one `_`, none at the ends (`"a b"` → `a_b`,
/// `"α"` → `α`).
pub fn stem(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_alphanumeric() || c == '-' {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_owned()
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

/// The most cases a sweep file may expand to. A shard expands only its own cases, but a merge
/// holds every record (a few KB each) and a single-shard run checks every case (about 2.6 ms)
/// before the first: a million is gigabytes and 45 minutes already.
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

/// The cases of a sweep file, computed one at a time: the variant outermost, then the grid
/// (mixed radix, the last path fastest), the sample innermost.
#[derive(Clone, Debug)]
pub struct Expansion {
    seed: u64,
    samples: usize,
    common: Vec<(String, toml::Value)>,
    variants: Vec<Variant>,
    grid: Vec<(String, Vec<toml::Value>)>,
    draw: Vec<(String, Distribution)>,
    grid_points: usize,
    count: usize,
}

impl Expansion {
    /// Checks the sweep's axes (draws, empty axes, samples, labels, one source per path) and
    /// counts the cases ([`case_count`]); nothing proportional to the count is allocated.
    pub fn new(spec: &SweepSpec) -> std::result::Result<Self, String> {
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
        // A label names a file and an entity path: two labels with one stem would overwrite
        // each other's plots and merge their series.
        let mut stems: BTreeMap<String, &str> = BTreeMap::new();
        for v in &spec.variant {
            let st = stem(&v.label);
            if st.is_empty() {
                return Err(format!(
                    "variant label {:?} has no letter or digit to name its files by",
                    v.label
                ));
            }
            if let Some(first) = stems.insert(st.clone(), &v.label) {
                return Err(if first == v.label {
                    format!("variant label {:?} appears twice", v.label)
                } else {
                    format!(
                        "variant labels {first:?} and {:?} would name the same files and entity paths ({st}): make them differ in a letter or digit",
                        v.label
                    )
                });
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
        let mut swept_stems: BTreeMap<String, &str> = BTreeMap::new();
        for (path, section) in sections {
            if let Some(first) = sources.insert(path, section) {
                return Err(format!(
                    "\"{path}\" is in [{first}] and in [{section}]: give each path one source"
                ));
            }
            if section != "set"
                && let Some(other) = swept_stems.insert(stem(path), path)
            {
                return Err(format!(
                    "\"{other}\" and \"{path}\" would name the same plot files ({})",
                    stem(path)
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
        let grid_points = spec.grid.values().map(Vec::len).product();
        Ok(Self {
            seed: spec.seed,
            samples,
            common: spec
                .set
                .iter()
                .map(|(f, v)| (f.clone(), v.clone()))
                .collect(),
            variants: spec.variant.clone(),
            grid: spec
                .grid
                .iter()
                .map(|(f, v)| (f.clone(), v.clone()))
                .collect(),
            draw: spec
                .draw
                .iter()
                .map(|(f, d)| (f.clone(), d.clone()))
                .collect(),
            grid_points,
            count,
        })
    }

    /// The number of cases.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether there is no case (never: every axis has a value and samples ≥ 1).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The parameter names, in column order: `variant` (if any), the grid's, the draws'.
    pub fn param_names(&self) -> Vec<String> {
        let variant = (!self.variants.is_empty()).then(|| "variant".to_owned());
        variant
            .into_iter()
            .chain(self.grid.iter().map(|(f, _)| f.clone()))
            .chain(self.draw.iter().map(|(f, _)| f.clone()))
            .collect()
    }

    /// Case `index` (`index < len()`, else a panic: the index is the caller's invariant).
    pub fn case(&self, index: usize) -> Case {
        assert!(index < self.count, "case {index} of {}", self.count);
        let j = index % self.samples;
        let g = (index / self.samples) % self.grid_points;
        let v = index / (self.samples * self.grid_points);
        let mut edits = self.common.clone();
        let mut params = Vec::new();
        if let Some(variant) = self.variants.get(v) {
            for (field, value) in &variant.set {
                edits.push((field.clone(), value.clone()));
            }
            params.push((
                "variant".to_owned(),
                ParamValue::Text(variant.label.clone()),
            ));
        }
        let mut rest = g;
        let mut picks = vec![0; self.grid.len()];
        for (i, (_, values)) in self.grid.iter().enumerate().rev() {
            picks[i] = rest % values.len();
            rest /= values.len();
        }
        for ((field, values), &k) in self.grid.iter().zip(&picks) {
            edits.push((field.clone(), values[k].clone()));
            params.push((field.clone(), ParamValue::of(&values[k])));
        }
        // Draw j is the same for every variant and grid point: a stream of its own.
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(j as u64);
        for (field, d) in &self.draw {
            let x = d.sample(&mut rng);
            edits.push((field.clone(), toml::Value::Float(x)));
            params.push((field.clone(), ParamValue::Number(x)));
        }
        Case {
            index,
            params,
            edits,
        }
    }

    /// The indices of a shard's cases, in order.
    pub fn indices(&self, shard: Shard) -> impl Iterator<Item = usize> + use<> {
        (shard.index..self.count).step_by(shard.count)
    }
}

/// Which cases a process runs: every `count`-th case of the expansion, from `index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// `I/N`, 0 ≤ I < N.
    pub fn parse(s: &str) -> std::result::Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s:?}: write I/N, e.g. 0/4"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s:?}: I is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s:?}: N is not a number"))?;
        Self::new(index, count).map_err(|m| format!("--shard {s:?}: {m}"))
    }

    fn new(index: usize, count: usize) -> std::result::Result<Self, String> {
        if count == 0 || index >= count {
            return Err(format!("needs 0 ≤ I < N, got {index}/{count}"));
        }
        Ok(Self { index, count })
    }

    /// The shard a cluster scheduler assigned, from its environment: Slurm job arrays
    /// (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT`) or a
    /// Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`, of `count`, the Job's `completions`,
    /// which Kubernetes does not export). `None` when neither is set.
    pub fn from_env(
        get: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> std::result::Result<Option<Self>, String> {
        let num = |name: &str| -> std::result::Result<Option<usize>, String> {
            get(name)
                .map(|v| {
                    v.trim()
                        .parse()
                        .map_err(|_| format!("{name}={v:?} is not a number"))
                })
                .transpose()
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let n = count
                .or(num("SLURM_ARRAY_TASK_COUNT")?)
                .ok_or("SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT (or --shards)")?;
            let i = id
                .checked_sub(min)
                .ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?;
            return Self::new(i, n)
                .map(Some)
                .map_err(|m| format!("Slurm array: {m}"));
        }
        if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let n = count
                .ok_or("JOB_COMPLETION_INDEX is set: give the Job's completions as --shards N")?;
            return Self::new(i, n)
                .map(Some)
                .map_err(|m| format!("Indexed Job: {m}"));
        }
        Ok(None)
    }

    pub fn contains(&self, case: usize) -> bool {
        case % self.count == self.index
    }
}
