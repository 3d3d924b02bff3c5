//! `cdsim plot DIR`: a sweep's results as pictures, PNG and SVG of each.
//!
//! For every numeric swept parameter: the success rate and the mean peak lateral force against
//! it, one curve per variant (or per `controller.mode` when the sweep has no variants), the
//! other parameters pooled, the run count of each point on it; a parameter drawn at random is
//! binned into 8 equal intervals. And for the first two numeric parameters, a heat map of the
//! success rate per variant.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::studies::sweep::ParamValue;
use crate::studies::sweep::table::{self, CaseRecord, Cell, Table};

pub(crate) const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// Okabe–Ito: distinguishable with every common colour-vision deficiency.
pub(crate) const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// A swept field's axis label and the factor from SI to the unit it names (`hole.clearance` →
/// "hole clearance (mm)", 1000); a field it does not know is labelled by its path, in SI.
pub fn axis_label(field: &str) -> (String, f64) {
    let (base, index) = match field.split_once('[') {
        Some((b, i)) => (b, i.trim_end_matches(']').parse::<usize>().ok()),
        None => (field, None),
    };
    let axis = |i: Option<usize>| i.map_or(String::new(), |i| format!(" [{i}]"));
    let mm = |name: &str| (format!("{name}{} (mm)", axis(index)), 1e3);
    let deg = |name: &str| {
        (
            format!("{name}{} (°)", axis(index)),
            180.0 / std::f64::consts::PI,
        )
    };
    let plain = |name: &str| (format!("{name}{}", axis(index)), 1.0);
    match base {
        "hole.clearance" => mm("hole clearance (diametral)"),
        "hole.depth" => mm("hole depth"),
        "hole.chamfer" => mm("hole chamfer"),
        "peg.diameter" => mm("peg diameter"),
        "task.depth" => mm("insertion depth"),
        "task.hole_position_error" => mm("hole position error"),
        "task.misalignment_offset" => mm("start offset"),
        "task.hole_orientation_error" => deg("hole tilt error"),
        "task.misalignment_tilt" => deg("start tilt"),
        "physics.friction" => plain("friction coefficient μ"),
        "controller.posture_weight" => plain("posture weight w"),
        "controller.k_ps" => plain("null-space gain k_ps"),
        "task.duration" => (format!("task duration{} (s)", axis(index)), 1.0),
        _ => (field.to_owned(), 1.0),
    }
}

/// The 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n, z) = (k as f64, n as f64, 1.959_963_984_540_054);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * ((p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt()) / d;
    ((c - h).max(0.0), (c + h).min(1.0))
}
const BINS: usize = 8;

fn fail(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Plot {
        path: path.to_owned(),
        message: format!("cannot draw: {e}"),
    }
}

/// One point of a curve.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    pub x: f64,
    pub n: usize,
    pub success_rate: f64,
    /// Mean of `peak_lateral_force_n` over the runs that have it.
    pub lateral_n: f64,
    /// Half-width of its 95 % interval, 1.96 standard errors (NaN with fewer than two runs).
    pub lateral_ci_n: f64,
}

/// The curves of one parameter: per group, points in increasing x.
pub type Curves = BTreeMap<String, Vec<Point>>;

struct Data {
    groups: Vec<String>,
    /// Per row: group, success, peak lateral force.
    rows: Vec<(String, bool, Option<f64>)>,
    /// Numeric swept parameters and their per-row values.
    params: Vec<(String, Vec<f64>)>,
}

fn data(t: &Table) -> Data {
    let col = |name: &str| t.columns.iter().position(|c| c == name);
    let group_col = col("variant").or(col("controller.mode"));
    let success = col("success");
    let lateral = col("peak_lateral_force_n");
    let rows: Vec<(String, bool, Option<f64>)> = t
        .rows
        .iter()
        .map(|r| {
            let g = group_col
                .and_then(|j| match &r[j] {
                    Cell::Text(s) => Some(s.clone()),
                    _ => None,
                })
                .unwrap_or_else(|| "all".into());
            let ok = success.is_some_and(|j| r[j] == Cell::Bool(true));
            let lat = lateral.and_then(|j| match r[j] {
                Cell::Number(x) => Some(x),
                _ => None,
            });
            (g, ok, lat)
        })
        .collect();
    let mut groups: Vec<String> = Vec::new();
    for (g, _, _) in &rows {
        if !groups.contains(g) {
            groups.push(g.clone());
        }
    }
    let params = t
        .params
        .iter()
        .filter_map(|p| col(p))
        .filter(|&j| Some(j) != group_col)
        .filter_map(|j| {
            let v: Option<Vec<f64>> = t
                .rows
                .iter()
                .map(|r| match r[j] {
                    Cell::Number(x) => Some(x),
                    _ => None,
                })
                .collect();
            v.map(|v| (t.columns[j].clone(), v))
        })
        .filter(|(_, v)| {
            let mut d = v.clone();
            d.sort_by(f64::total_cmp);
            d.dedup();
            d.len() > 1
        })
        .collect();
    Data {
        groups,
        rows,
        params,
    }
}

/// Whether a parameter's values are a random draw to be binned (more than 12 distinct values).
pub fn binned(values: &[f64]) -> bool {
    let mut d = values.to_vec();
    d.sort_by(f64::total_cmp);
    d.dedup();
    d.len() > 12
}

/// The x of each row for a parameter: its value, or, for a drawn one ([`binned`]), the mean of
/// its quantile bin ([`BINS`] bins of equal counts, so that every point has about as many runs).
fn positions(values: &[f64]) -> Vec<f64> {
    if !binned(values) {
        return values.to_vec();
    }
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let n = values.len();
    let mut bin = vec![0; n];
    for (rank, &i) in order.iter().enumerate() {
        bin[i] = (rank * BINS / n).min(BINS - 1);
    }
    let mut sums = [(0.0, 0usize); BINS];
    for (i, &b) in bin.iter().enumerate() {
        sums[b].0 += values[i];
        sums[b].1 += 1;
    }
    bin.iter()
        .map(|&b| sums[b].0 / sums[b].1.max(1) as f64)
        .collect()
}

/// Success rate and mean peak lateral force per group and x, for one parameter.
pub fn curves(t: &Table, param: &str) -> Curves {
    let d = data(t);
    let mut out = Curves::new();
    let Some((_, values)) = d.params.iter().find(|(p, _)| p == param) else {
        return out;
    };
    let xs = positions(values);
    for g in &d.groups {
        let mut at: BTreeMap<u64, (f64, usize, usize, Vec<f64>)> = BTreeMap::new();
        for ((rg, ok, lat), &x) in d.rows.iter().zip(&xs) {
            if rg != g {
                continue;
            }
            let e = at.entry(x.to_bits()).or_insert((x, 0, 0, Vec::new()));
            e.1 += 1;
            e.2 += *ok as usize;
            if let Some(l) = lat {
                e.3.push(*l);
            }
        }
        let mut points: Vec<Point> = at
            .values()
            .map(|(x, n, ok, lat)| {
                let m = lat.len() as f64;
                let mean = if lat.is_empty() {
                    f64::NAN
                } else {
                    lat.iter().sum::<f64>() / m
                };
                let ci = if lat.len() > 1 {
                    let var = lat.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0);
                    1.96 * (var / m).sqrt()
                } else {
                    f64::NAN
                };
                Point {
                    x: *x,
                    n: *n,
                    success_rate: *ok as f64 / *n as f64,
                    lateral_n: mean,
                    lateral_ci_n: ci,
                }
            })
            .collect();
        points.sort_by(|a, b| a.x.total_cmp(&b.x));
        out.insert(g.clone(), points);
    }
    out
}

use crate::studies::sweep::spec::stem as file_stem;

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
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    let t = Table::of(&records)?;
    let d = data(&t);
    let out = dir.join("plots");
    std::fs::create_dir_all(&out).map_err(|cause| Error::Io {
        path: out.clone(),
        what: "cannot create",
        cause,
    })?;
    let mut written = Vec::new();
    for (param, values) in &d.params {
        let c = curves(&t, param);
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

/// What `plot` wrote, and why it wrote less than usual.
#[derive(Clone, Debug)]
pub struct Plots {
    pub files: Vec<PathBuf>,
    pub note: Option<String>,
}

/// The metrics that go into the sweep's recording, one time series per variant each.
const RRD_METRICS: [&str; 5] = [
    "success",
    "peak_lateral_force_n",
    "peak_contact_force_n",
    "max_insertion_depth_m",
    "e_K_final",
];

/// The sweep as one recording beside the runs': on the `case` timeline, each metric of each
/// case under `sweep/<variant>/<metric>`, one time-series view per metric with a series per
/// variant.
fn log_rrd(path: &Path, t: &Table, d: &Data) -> Result<PathBuf> {
    use rerun::blueprint::{Blueprint, Grid, TimePanel, TimeSeriesView};
    let views: Vec<_> = RRD_METRICS
        .iter()
        .map(|m| {
            TimeSeriesView::new(*m)
                .with_contents(
                    d.groups
                        .iter()
                        .map(|g| format!("sweep/{}/{m}", file_stem(g))),
                )
                .into()
        })
        .collect();
    let blueprint =
        Blueprint::new(Grid::new(views)).with_time_panel(TimePanel::new().with_timeline("case"));
    let rec = rerun::RecordingStreamBuilder::new("cdsim-sweep")
        .with_blueprint(blueprint)
        .save(path)
        .map_err(|e| Error::record(path, e))?;
    let col = |n: &str| t.columns.iter().position(|c| c == n);
    let case = col("case");
    for (row, (g, _, _)) in t.rows.iter().zip(&d.rows) {
        if let Some(Cell::Number(c)) = case.map(|j| &row[j]) {
            rec.set_time_sequence("case", *c as i64);
        }
        for m in RRD_METRICS {
            let v = match col(m).map(|j| &row[j]) {
                Some(Cell::Number(x)) => *x,
                Some(Cell::Bool(b)) => f64::from(u8::from(*b)),
                _ => continue,
            };
            rec.log(
                format!("sweep/{}/{m}", file_stem(g)),
                &rerun::Scalars::single(v),
            )
            .map_err(|e| Error::record(path, e))?;
        }
    }
    rec.flush_blocking().map_err(|e| Error::record(path, e))?;
    Ok(path.to_owned())
}

type DrawResult = std::result::Result<(), String>;

/// A labelled line through `pts` with a dot on each.
fn curve<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    pts: &[(f64, f64)],
    color: RGBColor,
    label: String,
) -> DrawResult {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    chart
        .draw_series(LineSeries::new(pts.to_vec(), color.stroke_width(2)))
        .map_err(e)?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    chart
        .draw_series(
            pts.iter()
                .map(|&(x, y)| Circle::new((x, y), 4, color.filled())),
        )
        .map_err(e)?;
    Ok(())
}

/// The same picture as PNG and SVG.
pub(crate) fn both(
    stem: &Path,
    size: (u32, u32),
    png: impl Fn(DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult,
    svg: impl Fn(DrawingArea<SVGBackend<'_>, Shift>) -> DrawResult,
) -> Result<Vec<PathBuf>> {
    let p = stem.with_extension("png");
    let root = BitMapBackend::new(&p, size).into_drawing_area();
    png(root).map_err(|e| fail(&p, e))?;
    let s = stem.with_extension("svg");
    let root = SVGBackend::new(&s, size).into_drawing_area();
    svg(root).map_err(|e| fail(&s, e))?;
    Ok(vec![p, s])
}

#[allow(clippy::too_many_arguments)]
fn line_plot<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    curves: &Curves,
    param: &str,
    y_label: &str,
    what: &str,
    y_max: Option<f64>,
    note: &str,
) -> DrawResult {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let y = |p: &Point| {
        if what == "success" {
            p.success_rate
        } else {
            p.lateral_n
        }
    };
    let all: Vec<&Point> = curves.values().flatten().collect();
    let (x_label, scale) = axis_label(param);
    let (x0, x1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(scale * p.x), b.max(scale * p.x))
        });
    let pad = ((x1 - x0) * 0.05).max(1e-12);
    let top = y_max.unwrap_or_else(|| {
        all.iter()
            .map(|p| y(p))
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
            * 1.15
            + 1e-9
    });
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{y_label} vs {}{note}",
                x_label.split(" (").next().unwrap_or(&x_label)
            ),
            ("sans-serif", 22),
        )
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), 0.0..top * 1.05)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(&x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    let groups = curves.len().max(1) as f64;
    for (k, (group, points)) in curves.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        // Curves that coincide stay visible: each group a little to the side of the others.
        let shift = (x1 - x0).max(1e-12) * 0.006 * (k as f64 - (groups - 1.0) / 2.0);
        let pts: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| y(p).is_finite())
            .map(|p| (scale * p.x + shift, y(p)))
            .collect();
        chart
            .draw_series(points.iter().filter_map(|p| {
                let (lo, hi) = if what == "success" {
                    let ok = (p.success_rate * p.n as f64).round() as usize;
                    wilson(ok, p.n)
                } else if p.lateral_ci_n.is_finite() {
                    (
                        (p.lateral_n - p.lateral_ci_n).max(0.0),
                        p.lateral_n + p.lateral_ci_n,
                    )
                } else {
                    return None;
                };
                let x = scale * p.x + shift;
                Some(PathElement::new(
                    vec![(x, lo), (x, hi)],
                    color.stroke_width(1),
                ))
            }))
            .map_err(e)?;
        let n: Vec<usize> = points.iter().map(|p| p.n).collect();
        let interval = if what == "success" {
            ", 95 % Wilson intervals"
        } else {
            ", means ± 1.96 SE"
        };
        let label = if n.iter().all(|&v| v == n[0]) {
            format!("{group} ({} runs per point{interval})", n[0])
        } else {
            format!(
                "{group} ({}–{} runs per point{interval})",
                n.iter().min().unwrap_or(&0),
                n.iter().max().unwrap_or(&0)
            )
        };
        curve(&mut chart, &pts, color, label)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// A colour-blind-safe sequential scale (light yellow at 0 to dark blue at 1, viridis-like).
fn sequential(r: f64) -> RGBColor {
    let stops = [
        (253.0, 231.0, 37.0),
        (94.0, 201.0, 98.0),
        (33.0, 145.0, 140.0),
        (59.0, 82.0, 139.0),
        (68.0, 1.0, 84.0),
    ];
    let x = r.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |u: f64, v: f64| (u + (v - u) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn heat_map<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cells: &[(f64, f64, usize, usize)],
    p1: &str,
    p2: &str,
    group: &str,
) -> DrawResult {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    // The colour bar on the right: success rate 0 → 100 %.
    let (root, bar) = root.split_horizontally(root.dim_in_pixel().0.saturating_sub(120));
    {
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(50)
            .margin_bottom(58)
            .margin_right(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..1.0, 0.0..100.0)
            .map_err(e)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc("success %")
            .y_labels(6)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(e)?;
        cb.draw_series((0..100).map(|k| {
            let r = f64::from(k) / 100.0;
            Rectangle::new(
                [(0.0, 100.0 * r), (1.0, 100.0 * r + 1.0)],
                sequential(r).filled(),
            )
        }))
        .map_err(e)?;
    }
    let (l1, s1) = axis_label(p1);
    let (l2, s2) = axis_label(p2);
    let mut xs: Vec<f64> = cells.iter().map(|c| c.0).collect();
    let mut ys: Vec<f64> = cells.iter().map(|c| c.1).collect();
    for v in [&mut xs, &mut ys] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let (nx, ny) = (xs.len(), ys.len());
    let xs_shown: Vec<f64> = xs.iter().map(|x| x * s1).collect();
    let ys_shown: Vec<f64> = ys.iter().map(|y| y * s2).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("success rate, {group}"), ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (0..nx.saturating_sub(1)).into_segmented(),
            (0..ny.saturating_sub(1)).into_segmented(),
        )
        .map_err(e)?;
    let label = |v: &[f64], s: &SegmentValue<usize>| match s {
        SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => v
            .get(*i)
            .map_or(String::new(), |x| format!("{}", (x * 1e6).round() / 1e6)),
        SegmentValue::Last => String::new(),
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&l1)
        .y_desc(&l2)
        .x_labels(nx)
        .y_labels(ny)
        .x_label_formatter(&|s| label(&xs_shown, s))
        .y_label_formatter(&|s| label(&ys_shown, s))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let index = |v: &[f64], x: f64| v.iter().position(|&u| u == x).unwrap_or(0);
    chart
        .draw_series(cells.iter().map(|&(x, y, n, ok)| {
            let r = ok as f64 / n as f64;
            let (i, j) = (index(&xs, x), index(&ys, y));
            let c = sequential(r);
            Rectangle::new(
                [
                    (SegmentValue::Exact(i), SegmentValue::Exact(j)),
                    (SegmentValue::Exact(i + 1), SegmentValue::Exact(j + 1)),
                ],
                c.filled(),
            )
        }))
        .map_err(e)?;
    chart
        .draw_series(cells.iter().map(|&(x, y, n, ok)| {
            let (i, j) = (index(&xs, x), index(&ys, y));
            let r = ok as f64 / n as f64;
            Text::new(
                format!("{:.0} % of {n}", 100.0 * r),
                (SegmentValue::CenterOf(i), SegmentValue::CenterOf(j)),
                ("sans-serif", 15)
                    .into_font()
                    .color(if r < 0.5 { &BLACK } else { &WHITE }),
            )
        }))
        .map_err(e)?;
    root.present().map_err(e)
}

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
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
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
        let mut points = Vec::new();
        for budget in OFFLINE_BUDGETS_DEG {
            let o = crate::studies::optimise::optimise(&scenario, budget, 12, 1)?;
            let change = o
                .metrics
                .posture_change_max_rad
                .iter()
                .fold(0.0f64, |a, b| a.max(*b));
            points.push((change.to_degrees(), o.e_k));
        }
        offline.push(points);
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
) -> DrawResult {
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
            ("sans-serif", 20),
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
        .label_style(("sans-serif", 14))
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
                .legend(move |(x, y)| {
                    Rectangle::new([(x + 5, y - 4), (x + 13, y + 4)], color.filled())
                });
            chart
                .draw_series(pts.iter().map(|&(x, y)| {
                    Rectangle::new([(x - 0.8, y - 0.4), (x + 0.8, y + 0.4)], color.filled())
                }))
                .map_err(e)?;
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
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}
