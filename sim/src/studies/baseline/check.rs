//! `cdsim check`: fresh physics runs against a scenario's baseline, metric by metric.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use cdsim_controller::controller::Mode;

use crate::error::{Error, Result};
use crate::run::controllers::Registry;
use crate::studies::baseline::file::{Entry, baseline_path, load};
use crate::studies::baseline::junit::{junit, junit_error};
use crate::studies::baseline::result::{ScenarioCheck, compare, table};
use crate::studies::baseline::runs::{run_entry, stdout_error};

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
        Err(Error::Regression {
            path: paths.first().cloned().unwrap_or_default(),
            message: format!("contact-force regression in {}", failed.join(", ")),
        })
    }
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
        let scenario = registry.load(path)?;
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
