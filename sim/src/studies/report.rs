//! `cdsim report SCENARIO --out DIR`: one run as figures and a page that a CI artifact browser
//! shows with no install. The run is made again in the physics (a run is deterministic: the same
//! numbers as `cdsim run`, whose summary it also writes), with an observer keeping every tick's
//! F/T wrench, filtered contact forces (the series the summary's peaks are taken from) and the
//! tip's depth. Figures, each as PNG and SVG:
//!
//! - `stiffness`: the paper's Fig. 6 — e_K, k_cms1, k_cms2 against time, the paper's final e_K
//!   as a level where it reports one;
//! - `ellipses`: the paper's Fig. 5/8/9 — desired and realised projected stiffness ellipses on
//!   the xy, xz and yz planes of Σ_obj at the start and the end;
//! - `forces`: F/T force and torque (sensor frame), the filtered lateral and axial contact
//!   forces with the summary's peaks marked where they are taken;
//! - `depth`: the tip's depth with the run's events (first contact, jam, insertion complete).
//!
//! `index.html` has the summary table, the paper's values beside ours, and the figures.

use std::path::{Path, PathBuf};

use cdsim_controller::Matrix6;
use cdsim_controller::stiffness::ellipse;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::interface::observer::{Observer, Tick, TickOutput};
use crate::interface::plant::Sample;
use crate::metrics::insertion::{ForceFilter, InsertionSummary};
use crate::metrics::summary::Summary;
use crate::run::runner::{PlantKind, RunJob};
use crate::scenario::loaded::Scenario;
use crate::studies::figure::{Drawn, GREY, PALETTE, Style, both, register_font};
use crate::studies::inspect::{InspectReport, Overrides};

/// Every tick's forces and depth.
struct Series {
    filter: ForceFilter,
    t: Vec<f64>,
    ft_force: Vec<[f64; 3]>,
    ft_torque: Vec<[f64; 3]>,
    lateral: Vec<f64>,
    axial: Vec<f64>,
    depth: Vec<f64>,
}

impl Observer for Series {
    fn observe(&mut self, tick: &Tick<'_>, _: &TickOutput, sample: &Sample) -> Result<()> {
        self.t.push(tick.t);
        self.depth.push(tick.tip.depth);
        match &sample.contact {
            Some(c) => {
                let f = self.filter.push(c, &sample.t_world_obj);
                let (w, m) = (c.wrench.force, c.wrench.torque);
                self.ft_force.push([w.x, w.y, w.z]);
                self.ft_torque.push([m.x, m.y, m.z]);
                self.lateral.push(f.lateral_n);
                self.axial.push(f.axial_n);
            }
            None => {
                self.ft_force.push([0.0; 3]);
                self.ft_torque.push([0.0; 3]);
                self.lateral.push(0.0);
                self.axial.push(0.0);
            }
        }
        Ok(())
    }
}

/// What `cdsim report` wrote.
#[derive(Clone, Debug)]
pub struct Report {
    pub index: PathBuf,
    pub summary: PathBuf,
    pub figures: Vec<PathBuf>,
}

/// Runs `scenario` in the physics and writes its report into `out`.
pub fn report(scenario: &Scenario, out: &Path) -> Result<Report> {
    std::fs::create_dir_all(out).map_err(Error::io(out, "cannot create the report folder"))?;
    let start = InspectReport::of(scenario, &Overrides::default())?;
    let dt = scenario.spec().controller.cds.dt();
    let mut series = Series {
        filter: ForceFilter::new(scenario.hole(), dt),
        t: Vec::new(),
        ft_force: Vec::new(),
        ft_torque: Vec::new(),
        lateral: Vec::new(),
        axial: Vec::new(),
        depth: Vec::new(),
    };
    let summary_path = out.join("summary.json");
    let summary = RunJob::new(PlantKind::Physics)
        .summary(&summary_path)
        .observer(&mut series)
        .execute(scenario)?;
    register_font();
    let mut figures = Vec::new();
    let paper = crate::scenario::paper::paper_e_k(&scenario.spec().name);
    figures.extend(both(
        &out.join("stiffness"),
        (900, 700),
        |r| stiffness(r, &summary, paper),
        |r| stiffness(r, &summary, paper),
    )?);
    let k_start = matrix(&start.k_c);
    let k_end = matrix(&summary.k_c_final);
    let k_des = matrix(&summary.k_des);
    figures.extend(both(
        &out.join("ellipses"),
        (1100, 700),
        |r| ellipses(r, &k_des, &k_start, &k_end),
        |r| ellipses(r, &k_des, &k_start, &k_end),
    )?);
    figures.extend(both(
        &out.join("forces"),
        (900, 900),
        |r| forces(r, &series, &summary),
        |r| forces(r, &series, &summary),
    )?);
    figures.extend(both(
        &out.join("depth"),
        (900, 450),
        |r| depth(r, &series, &summary),
        |r| depth(r, &series, &summary),
    )?);
    let index = out.join("index.html");
    std::fs::write(&index, html(scenario, &summary, paper, &start))
        .map_err(Error::io(&index, "cannot write"))?;
    Ok(Report {
        index,
        summary: summary_path,
        figures,
    })
}

fn matrix(rows: &[Vec<f64>]) -> Matrix6 {
    Matrix6::from_fn(|i, j| {
        rows.get(i)
            .and_then(|r| r.get(j))
            .copied()
            .unwrap_or(f64::NAN)
    })
}

/// A labelled line of a panel: label, points, colour.
type Line = (String, Vec<(f64, f64)>, RGBColor);

/// One panel: `lines` as (label, points, colour), markers (x, y, label), vertical lines (x, label),
/// horizontal levels (y, label).
#[allow(clippy::too_many_arguments)]
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
    markers: &[(f64, f64, String)],
    verticals: &[(f64, String)],
    levels: &[(f64, String)],
    square: bool,
) -> Drawn {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (x0, x1, y0, y1) = bounds(lines, markers, levels, square);
    let mut chart = ChartBuilder::on(area)
        .caption(title, Style::font(Style::PANEL.title))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_labels(6)
        .y_labels(6)
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(Style::font(Style::PANEL.label))
        .draw()
        .map_err(e)?;
    for (label, pts, color) in lines {
        let c = *color;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
            .map_err(e)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    for (y, label) in levels {
        let c = GREY;
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, *y), (x1, *y)],
                6,
                4,
                c.stroke_width(1),
            ))
            .map_err(e)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
    }
    marks(&mut chart, verticals, markers, (y0, y1))?;
    if !lines.is_empty() {
        Style::PANEL.legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}

/// The panel's axis ranges: the lines' x, their y with the markers and levels (padded); the
/// same scale on both axes, centred, for an ellipse (`square`).
fn bounds(
    lines: &[Line],
    markers: &[(f64, f64, String)],
    levels: &[(f64, String)],
    square: bool,
) -> (f64, f64, f64, f64) {
    let xs = lines.iter().flat_map(|l| l.1.iter().map(|p| p.0));
    let ys = lines
        .iter()
        .flat_map(|l| l.1.iter().map(|p| p.1))
        .chain(markers.iter().map(|m| m.1))
        .chain(levels.iter().map(|l| l.0))
        .filter(|v| v.is_finite());
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let pad = ((y1 - y0).abs() * 0.08).max(1e-9);
    let (y0, y1) = if y0.is_finite() && y1.is_finite() {
        (y0 - pad, y1 + pad)
    } else {
        (0.0, 1.0)
    };
    // Ellipses: the same scale on both axes, centred.
    if square {
        let m = [x0, x1, y0, y1].iter().fold(0.0f64, |a, v| a.max(v.abs())) * 1.05;
        (-m, m, -m, m)
    } else {
        (x0, x1, y0, y1)
    }
}

/// The panel's vertical event lines and labelled markers.
fn marks<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    verticals: &[(f64, String)],
    markers: &[(f64, f64, String)],
    (y0, y1): (f64, f64),
) -> Drawn {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    for (x, label) in verticals {
        chart
            .draw_series(DashedLineSeries::new(
                [(*x, y0), (*x, y1)],
                4,
                3,
                BLACK.stroke_width(1),
            ))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x, y1 - (y1 - y0) * 0.06),
                Style::font(Style::PANEL.legend),
            )))
            .map_err(e)?;
    }
    for (x, y, label) in markers {
        chart
            .draw_series(std::iter::once(Circle::new(
                (*x, *y),
                5,
                BLACK.stroke_width(2),
            )))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x, *y),
                Style::font(Style::PANEL.legend),
            )))
            .map_err(e)?;
    }
    Ok(())
}

fn stiffness<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    s: &Summary,
    paper: Option<f64>,
) -> Drawn {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let parts = root.split_evenly((2, 1));
    let ts = &s.time_series;
    let zip = |v: &[f64], scale: f64| -> Vec<(f64, f64)> {
        ts.t.iter().zip(v).map(|(t, y)| (*t, scale * y)).collect()
    };
    let levels: Vec<(f64, String)> = paper
        .map(|p| {
            vec![(
                100.0 * p,
                format!("the paper's final e_K ({:.0} %)", 100.0 * p),
            )]
        })
        .unwrap_or_default();
    panel(
        &parts[0],
        "e_K = ‖K_c − K_des‖_F / ‖K_des‖_F (Fig. 6)",
        "time (s)",
        "e_K (%)",
        &[("e_K".into(), zip(&ts.e_k, 100.0), PALETTE[0])],
        &[],
        &[],
        &levels,
        false,
    )?;
    panel(
        &parts[1],
        "common mode stiffnesses (Eq. 8)",
        "time (s)",
        "k_cms (N·m/rad)",
        &[
            ("k_cms1".into(), zip(&ts.k_cms1, 1.0), PALETTE[1]),
            ("k_cms2".into(), zip(&ts.k_cms2, 1.0), PALETTE[2]),
        ],
        &[],
        &[],
        &[],
        false,
    )
}

/// The points of a projected ellipse (major axis α_max along φ, minor α_min).
fn outline(k: &Matrix6, plane: usize) -> Vec<(f64, f64)> {
    let e = ellipse::plane_ellipses(k)[plane];
    (0..=120)
        .map(|i| {
            let th = std::f64::consts::TAU * f64::from(i) / 120.0;
            let (a, b) = (e.alpha_max * th.cos(), e.alpha_min * th.sin());
            let (c, s) = (e.phi.cos(), e.phi.sin());
            (a * c - b * s, a * s + b * c)
        })
        .collect()
}

fn ellipses<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    k_des: &Matrix6,
    k_start: &Matrix6,
    k_end: &Matrix6,
) -> Drawn {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let parts = root.split_evenly((2, 3));
    let names = ellipse::plane_ellipses(k_des).map(|e| e.plane.name());
    for (row, (when, k)) in [("start", k_start), ("end", k_end)].iter().enumerate() {
        for (p, name) in names.iter().enumerate() {
            let (a, b) = name.split_at(1);
            panel(
                &parts[row * 3 + p],
                &format!("{name} of Σ_obj, {when}"),
                &format!("{a} (N/m)"),
                &format!("{b} (N/m)"),
                &[
                    ("desired".into(), outline(k_des, p), PALETTE[0]),
                    ("realised".into(), outline(k, p), PALETTE[1]),
                ],
                &[],
                &[],
                &[],
                true,
            )?;
        }
    }
    Ok(())
}

fn forces<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, series: &Series, s: &Summary) -> Drawn {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let parts = root.split_evenly((3, 1));
    let axis = |v: &[[f64; 3]], k: usize| -> Vec<(f64, f64)> {
        series.t.iter().zip(v).map(|(t, x)| (*t, x[k])).collect()
    };
    let xyz = ["x", "y", "z"];
    let lines = |v: &[[f64; 3]], unit: &str| -> Vec<Line> {
        (0..3)
            .map(|k| (format!("{} ({unit})", xyz[k]), axis(v, k), PALETTE[k]))
            .collect()
    };
    panel(
        &parts[0],
        "F/T force (sensor frame)",
        "time (s)",
        "N",
        &lines(&series.ft_force, "N"),
        &[],
        &[],
        &[],
        false,
    )?;
    panel(
        &parts[1],
        "F/T torque (sensor frame)",
        "time (s)",
        "N·m",
        &lines(&series.ft_torque, "N·m"),
        &[],
        &[],
        &[],
        false,
    )?;
    let pts = |v: &[f64]| -> Vec<(f64, f64)> {
        series.t.iter().copied().zip(v.iter().copied()).collect()
    };
    let peak = |v: &[f64], what: &str, value: Option<f64>| -> Vec<(f64, f64, String)> {
        let Some(value) = value else {
            return Vec::new();
        };
        v.iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, y)| vec![(series.t[i], *y, format!(" peak {what} {value:.2} N"))])
            .unwrap_or_default()
    };
    let p = s.physics.as_ref();
    let mut marks = peak(
        &series.lateral,
        "lateral",
        p.map(|p| p.peak_lateral_force_n),
    );
    marks.extend(peak(
        &series.axial,
        "axial",
        p.map(|p| p.peak_axial_force_n),
    ));
    panel(
        &parts[2],
        "contact force on the peg, 10 ms moving average (the summary's peaks)",
        "time (s)",
        "N",
        &[
            (
                "lateral (across the hole)".into(),
                pts(&series.lateral),
                PALETTE[3],
            ),
            ("axial (along it)".into(), pts(&series.axial), PALETTE[4]),
        ],
        &marks,
        &[],
        &[],
        false,
    )
}

fn depth<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, series: &Series, s: &Summary) -> Drawn {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let p = s.physics.as_ref();
    let events: Vec<(f64, String)> = [
        (p.and_then(|p| p.first_contact_s), "first contact"),
        (p.and_then(|p| p.jam_time_s), "jam"),
        (p.and_then(|p| p.time_to_insert_s), "inserted"),
    ]
    .into_iter()
    .filter_map(|(t, what)| t.map(|t| (t, format!(" {what}"))))
    .collect();
    panel(
        &root,
        "tip depth below the hole's mouth, with the run's events",
        "time (s)",
        "depth (mm)",
        &[(
            "depth".into(),
            series
                .t
                .iter()
                .zip(&series.depth)
                .map(|(t, d)| (*t, 1e3 * d))
                .collect(),
            PALETTE[0],
        )],
        &[],
        &events,
        &[],
        false,
    )
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The report table's rows of the insertion: (metric, this run, the paper's).
fn insertion_rows(p: &InsertionSummary) -> Vec<(String, String, String)> {
    let opt = |v: Option<f64>, unit: &str| v.map_or("—".to_owned(), |v| format!("{v:.3} {unit}"));
    vec![
        ("success".into(), p.success.to_string(), "".into()),
        (
            "time to insert".into(),
            opt(p.time_to_insert_s, "s"),
            "".into(),
        ),
        (
            "first contact".into(),
            opt(p.first_contact_s, "s"),
            "".into(),
        ),
        (
            "jammed".into(),
            format!("{} (wedged: {})", p.jammed, p.wedged),
            "".into(),
        ),
        (
            "peak lateral / axial force (10 ms)".into(),
            format!(
                "{:.2} / {:.2} N",
                p.peak_lateral_force_n, p.peak_axial_force_n
            ),
            "".into(),
        ),
        (
            "peak contact force (10 ms)".into(),
            format!("{:.2} N", p.peak_contact_force_n),
            "".into(),
        ),
        (
            "contact impulse".into(),
            format!("{:.3} N·s", p.contact_impulse_ns),
            "".into(),
        ),
        (
            "final depth".into(),
            format!("{:.2} mm", 1e3 * p.insertion_depth_m),
            "".into(),
        ),
    ]
}

fn html(scenario: &Scenario, s: &Summary, paper: Option<f64>, start: &InspectReport) -> String {
    let pct = |v: f64| format!("{:.1} %", 100.0 * v);
    let mut rows: Vec<(String, String, String)> = vec![
        (
            "e_K final (‖K_c − K_des‖_F / ‖K_des‖_F)".into(),
            pct(s.e_k_final),
            paper.map_or("— (not reported)".into(), pct),
        ),
        (
            "e_K initial / min".into(),
            format!("{} / {}", pct(s.e_k_initial), pct(s.e_k_min)),
            "".into(),
        ),
        (
            "e_K at the start (inspect)".into(),
            pct(start.e_k),
            "".into(),
        ),
        (
            "k_cms final".into(),
            s.k_cms_final
                .map_or("—".into(), |[a, b]| format!("{a:.1}, {b:.1} N·m/rad")),
            "".into(),
        ),
    ];
    if let Some(p) = &s.physics {
        rows.extend(insertion_rows(p));
    }
    rows.push(("stop".into(), s.stop.to_string(), "".into()));
    let table: String = rows
        .iter()
        .map(|(k, v, p)| {
            format!(
                "<tr><th>{}</th><td>{}</td><td>{}</td></tr>\n",
                esc(k),
                esc(v),
                esc(p)
            )
        })
        .collect();
    let figs: String = ["stiffness", "ellipses", "forces", "depth"]
        .iter()
        .map(|f| {
            format!(
                "<figure><img src=\"{f}.png\" alt=\"{f}\"><figcaption><a href=\"{f}.svg\">{f}.svg</a></figcaption></figure>\n"
            )
        })
        .collect();
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>cdsim report: {name}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;}} table{{border-collapse:collapse}}
th,td{{border:1px solid #bbb;padding:4px 8px;text-align:left}} img{{max-width:100%}}</style></head>
<body>
<h1>cdsim report: {name}</h1>
<p>{desc}. One physics run of <code>{path}</code> ({rate} Hz control, {dur} s; the paper's
controller, mode <code>{mode}</code>); <a href="summary.json">summary.json</a> is its summary,
the same numbers as <code>cdsim run</code>.</p>
<table><tr><th>metric</th><th>this run</th><th>the paper</th></tr>
{table}</table>
{figs}
<script>
window.addEventListener("load", function () {{
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) {{ return i.complete && i.naturalWidth > 0; }}).length;
  document.body.setAttribute("data-images", imgs.length);
  document.body.setAttribute("data-images-loaded", ok);
}});
</script>
</body></html>
"#,
        name = esc(&scenario.spec().name),
        desc = esc(&scenario.spec().description),
        path = esc(&scenario.path.display().to_string()),
        rate = scenario.spec().controller.cds.rate_hz,
        dur = scenario.spec().task.duration,
        mode = s.mode.map_or("—", |m| m.name()),
    )
}
