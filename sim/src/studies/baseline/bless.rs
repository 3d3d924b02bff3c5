//! `cdsim bless`: fresh physics runs rewrite a scenario's baseline, with tolerances measured
//! from perturbed runs.

use std::io::Write;
use std::path::PathBuf;

use cdsim_controller::controller::Mode;

use crate::error::{Error, Result};
use crate::metrics::summary::Summary;
use crate::run::controllers::Registry;
use crate::scenario::loaded::Scenario;
use crate::studies::baseline::file::{
    BaselineFile, Entry, FORMAT, Provenance, baseline_path, load,
};
use crate::studies::baseline::result::{compare, table};
use crate::studies::baseline::runs::{run_entry, stdout_error};
use crate::studies::baseline::tolerance::{mode_baseline, perturbed_start};

/// `cdsim bless`: fresh physics runs of `modes` (all when empty) rewrite each scenario's
/// baseline, printing to `out` what changed.
pub fn bless(
    paths: &[PathBuf],
    modes: &[Mode],
    registry: &Registry,
    out: &mut dyn Write,
) -> Result<()> {
    for path in paths {
        let scenario = registry.load(path)?;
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
