//! `cdsim plot DIR`: a sweep's results as pictures, PNG and SVG of each.
//!
//! For every numeric swept parameter: the success rate and the mean peak lateral force against
//! it, one curve per variant (or per `controller.mode` when the sweep has no variants), the
//! other parameters pooled, the run count of each point on it; a parameter drawn at random is
//! binned into 8 equal intervals. And for the first two numeric parameters, a heat map of the
//! success rate per variant.

//!
//! The parts: [`data`] (the table as the figures read it), [`draw`] (curves and heat maps),
//! [`rrd`] (the sweep's recording), [`front`] (`--front`). Their look is
//! [`crate::studies::figure`].

pub mod data;
pub mod draw;
pub mod front;
pub mod rrd;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::studies::figure::{both, register_font};
use crate::studies::sweep::spec::stem as file_stem;
use crate::studies::sweep::table::{self, CaseRecord, Table};
use data::{BINS, binned, curves, data, positions};
use draw::{heat_map, line_plot};
use rrd::log_rrd;

pub use data::{Curves, Point, axis_label, wilson};
pub use front::{OFFLINE_BUDGETS_DEG, PAPER_E_K, front, front_points};

/// Draws every plot of the sweep in `dir` into `dir/plots`; returns the files written.
pub fn plot_dir(dir: &Path) -> Result<Plots> {
    let not_a_sweep = |message: &str| Error::Request {
        path: dir.to_owned(),
        message: message.into(),
    };
    if !dir.is_dir() {
        return Err(not_a_sweep("no such folder"));
    }
    let manifest_path = dir.join("sweep.json");
    let log_path = dir.join("summaries.jsonl");
    if !manifest_path.exists() {
        return Err(not_a_sweep(
            "is not a sweep's output folder (no sweep.json)",
        ));
    }
    let manifest = crate::studies::sweep::read_manifest(&manifest_path)?;
    // A shard's figures show its cases only: say so on them.
    let shard_note = match manifest.shard {
        Some(sh) if sh.count > 1 => format!(" — shard {}/{} only", sh.index, sh.count),
        _ => String::new(),
    };
    let log = table::read_log(&log_path)?;
    table::check_records(
        &log_path,
        &log.records,
        manifest.cases_total,
        Some(&manifest.expansion(&manifest_path)?),
    )?;
    let records: Vec<CaseRecord> = log.records.into_iter().map(|(_, r)| r).collect();
    if records.is_empty() {
        return Err(not_a_sweep(
            "no finished case yet in summaries.jsonl (is the sweep still starting?)",
        ));
    }
    register_font();
    let t = Table::of(&records)?;
    let d = data(&t, &log_path)?;
    let out = dir.join("plots");
    std::fs::create_dir_all(&out).map_err(|cause| Error::Io {
        path: out.clone(),
        what: "cannot create",
        cause,
    })?;
    let mut written = Vec::new();
    for (param, values) in &d.params {
        let c = curves(&d, param);
        let note = if binned(values) {
            format!(" ({BINS} quantile bins){shard_note}")
        } else {
            shard_note.clone()
        };
        for (what, label, y_max) in [
            ("success", "success rate", Some(1.0)),
            ("lateral", "mean peak lateral force (N)", None),
        ] {
            let stem = out.join(format!("{what}_vs_{}", file_stem(param)));
            written.extend(both(
                &stem,
                (900, 560),
                |root| line_plot(root, &c, param, label, what, y_max, &note),
                |root| line_plot(root, &c, param, label, what, y_max, &note),
            )?);
        }
    }
    written.extend(heat_maps(&d, &out, &shard_note)?);
    written.push(log_rrd(&out.join("sweep.rrd"), &t, &d)?);
    let mut notes = Vec::new();
    if d.params.is_empty() {
        notes.push(format!(
            "no numeric parameter takes two values in these {} case(s): no curve to draw, only \
             the recording",
            records.len()
        ));
    }
    if !shard_note.is_empty() {
        notes.push(format!(
            "the figures show{shard_note}'s cases: merge the shards (`cdsim sweep merge`) for the whole sweep"
        ));
    }
    let note = (!notes.is_empty()).then(|| notes.join("; "));
    Ok(Plots {
        files: written,
        note,
    })
}

/// The success heat maps over the first two numeric parameters, one per group.
fn heat_maps(d: &data::Data, out: &Path, shard_note: &str) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    if let [(p1, v1), (p2, v2), ..] = &d.params[..] {
        let (x1, x2) = (positions(v1), positions(v2));
        for g in &d.groups {
            let mut cells: BTreeMap<(u64, u64), (f64, f64, usize, usize)> = BTreeMap::new();
            for (i, (rg, ok, _)) in d.rows.iter().enumerate() {
                if rg == g {
                    let e = cells
                        .entry((x1[i].to_bits(), x2[i].to_bits()))
                        .or_insert((x1[i], x2[i], 0, 0));
                    e.2 += 1;
                    e.3 += *ok as usize;
                }
            }
            let cells: Vec<(f64, f64, usize, usize)> = cells.into_values().collect();
            let stem = out.join(format!(
                "heatmap_{}_{}_{}",
                file_stem(g),
                file_stem(p1),
                file_stem(p2)
            ));
            let title = format!("{g}{shard_note}");
            written.extend(both(
                &stem,
                (850, 640),
                |root| heat_map(root, &cells, p1, p2, &title),
                |root| heat_map(root, &cells, p1, p2, &title),
            )?);
        }
    }
    Ok(written)
}

/// What `plot` wrote, and why it wrote less than usual.
#[derive(Clone, Debug)]
pub struct Plots {
    pub files: Vec<PathBuf>,
    pub note: Option<String>,
}
