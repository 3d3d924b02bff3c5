//! `cdsim plot --front`: the naturalness front — e_K against posture change of the posture
//! sweeps, with the offline optimum within budgets ([`crate::studies::optimise::offline_front`])
//! and the paper's levels.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::studies::figure::{Drawn, PALETTE, Style, both, register_font};
use crate::studies::plot::draw::curve;
use crate::studies::sweep::ParamValue;
use crate::studies::sweep::table::{self, CaseRecord};

/// The paper's reported e_K, drawn as levels, not points (its posture change is not a number).
pub use crate::scenario::paper::PAPER_E_K;

/// One point of a naturalness front: (largest joint change of either arm, deg; final e_K).
pub fn front_points(records: &[CaseRecord], variant: &str) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = records
        .iter()
        .filter(|r| {
            r.params
                .iter()
                .any(|(k, v)| k == "variant" && *v == ParamValue::Text(variant.into()))
        })
        .filter_map(|r| {
            let s = r.summary.as_ref()?;
            let change = s.naturalness.posture_change_max_rad;
            let m = change.iter().copied().fold(0.0, f64::max);
            Some((m.to_degrees(), s.e_k_final))
        })
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

/// e_K against posture change for the sweeps in `dirs` (each one experiment, variants `cds_cms`
/// over w and `cms_only`), into `stem`.png and .svg; returns the files.
pub fn front(dirs: &[PathBuf], stem: &Path, use_stored: bool) -> Result<Vec<PathBuf>> {
    register_font();
    let mut curves = Vec::new();
    let mut offline = Vec::new();
    for d in dirs {
        let records = table::read_records(&d.join("summaries.jsonl"))?;
        let name = records
            .iter()
            .find_map(|r| r.summary.as_ref().map(|s| s.scenario.clone()))
            .unwrap_or_else(|| d.display().to_string());
        curves.push((
            name,
            front_points(&records, "cds_cms"),
            front_points(&records, "cms_only"),
        ));
        // The offline optimum at budgets of joint change, on the sweep's base scenario.
        // from the base scenario's text as the sweep ran it, wherever the folder is now.
        let manifest_path = d.join("sweep.json");
        let manifest = crate::studies::sweep::read_manifest(&manifest_path)?;
        let names = manifest.expansion(&manifest_path)?.param_names();
        if !names.iter().any(|n| n == "controller.posture_weight")
            || front_points(&records, "cds_cms").is_empty()
        {
            return Err(Error::Request {
                path: d.clone(),
                message: format!(
                    "not a naturalness-front sweep: --front needs a grid over \
                     controller.posture_weight and a cds_cms variant (as \
                     assets/sweeps/posture_front_*.toml); this one varies {}",
                    if names.is_empty() {
                        "nothing".to_owned()
                    } else {
                        names.join(", ")
                    }
                ),
            });
        }
        if let Some(f) = manifest.changed_files().first().filter(|_| !use_stored) {
            return Err(Error::Request {
                path: f.clone(),
                message: format!(
                    "changed since the sweep in {} ran: its results are of the text stored in {}; \
                     plot with that text with --use-stored, or run the sweep again",
                    d.display(),
                    manifest_path.display()
                ),
            });
        }
        let scenario = manifest.sweep()?.base;
        offline.push(crate::studies::optimise::offline_front(
            &scenario,
            &OFFLINE_BUDGETS_DEG,
        )?);
    }
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir).map_err(|cause| Error::Io {
            path: dir.to_owned(),
            what: "cannot create",
            cause,
        })?;
    }
    both(
        stem,
        (900, 600),
        |root| front_plot(root, &curves, &offline),
        |root| front_plot(root, &curves, &offline),
    )
}

/// Budgets (°) of the offline optimum drawn on the front.
pub const OFFLINE_BUDGETS_DEG: [f64; 5] = [10.0, 15.0, 30.0, 60.0, 90.0];

type FrontCurves = [(String, Vec<(f64, f64)>, Vec<(f64, f64)>)];

fn front_plot<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    curves: &FrontCurves,
    offline: &[Vec<(f64, f64)>],
) -> Drawn {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let x_max = curves
        .iter()
        .flat_map(|(_, a, b)| a.iter().chain(b))
        .map(|p| p.0)
        .fold(10.0, f64::max)
        * 1.05;
    let y_max = curves
        .iter()
        .flat_map(|(_, a, b)| a.iter().chain(b))
        .map(|p| 100.0 * p.1)
        .chain(PAPER_E_K.iter().map(|p| 100.0 * p.1))
        .fold(0.0, f64::max)
        * 1.6;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "stiffness error vs posture change (online, posture weight w)",
            Style::font(FRONT.title),
        )
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("largest joint change from the start, either arm (°)")
        .y_desc("final e_K (%)")
        .label_style(Style::font(FRONT.label))
        .draw()
        .map_err(e)?;
    for (k, (name, online, cms)) in curves.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = online.iter().map(|&(x, y)| (x, 100.0 * y)).collect();
        curve(
            &mut chart,
            &pts,
            color,
            format!("{name}: cds_cms, posture weight w = 0 … 30"),
        )?;
        if let Some(points) = offline.get(k) {
            offline_curve(&mut chart, points, color, name)?;
        }
        if let Some(&(x, y)) = cms.first() {
            chart
                .draw_series([TriangleMarker::new((x, 100.0 * y), 8, color.filled())])
                .map_err(e)?
                .label(format!("{name}: cms_only (no null-space motion)"))
                .legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, color.filled()));
        }
        if let Some((_, paper)) = PAPER_E_K.iter().find(|(n, _)| n == name) {
            let level = 100.0 * paper;
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, level), (x_max, level)],
                    6,
                    4,
                    color.stroke_width(1),
                ))
                .map_err(e)?
                .label(format!(
                    "{name}: paper, {level:.0} % (posture change not reported)"
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(1))
                });
        }
    }
    FRONT.legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(e)
}

/// The text sizes of the front: a figure of its own, with more in its legend.
const FRONT: Style = Style {
    title: 20,
    label: 14,
    legend: 13,
};

/// The offline optimum within each budget: a dashed line with a square at each budget.
fn offline_curve<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[(f64, f64)],
    color: RGBColor,
    name: &str,
) -> Drawn {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let pts: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x, 100.0 * y)).collect();
    chart
        .draw_series(DashedLineSeries::new(
            pts.clone(),
            4,
            3,
            color.stroke_width(2),
        ))
        .map_err(e)?
        .label(format!("{name}: offline optimum within a budget"))
        .legend(move |(x, y)| Rectangle::new([(x + 5, y - 4), (x + 13, y + 4)], color.filled()));
    chart
        .draw_series(pts.iter().map(|&(x, y)| {
            Rectangle::new([(x - 0.8, y - 0.4), (x + 0.8, y + 0.4)], color.filled())
        }))
        .map_err(e)?;
    Ok(())
}
