//! The sweep's figures drawn: success and force curves against a parameter, and the success
//! heat map over two.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::studies::figure::{Drawn, PALETTE, Style, sequential};
use crate::studies::plot::data::{Curves, Point, axis_label, wilson};

/// A labelled line through `pts` with a dot on each.
pub fn curve<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    pts: &[(f64, f64)],
    color: RGBColor,
    label: String,
) -> Drawn {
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

#[allow(clippy::too_many_arguments)]
pub fn line_plot<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    curves: &Curves,
    param: &str,
    y_label: &str,
    what: &str,
    y_max: Option<f64>,
    note: &str,
) -> Drawn {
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
            Style::font(Style::FIGURE.title),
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
        .label_style(Style::font(Style::FIGURE.label))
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
            .draw_series(intervals(points, what, scale, shift, color))
            .map_err(e)?;
        let label = series_label(group, points, what);
        curve(&mut chart, &pts, color, label)?;
    }
    Style::FIGURE.legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    root.present().map_err(e)
}

/// The 95 % interval of each point as a vertical bar: Wilson's for a success rate, ±1.96
/// standard errors for a mean force (none where a point has fewer than two runs).
fn intervals(
    points: &[Point],
    what: &str,
    scale: f64,
    shift: f64,
    color: RGBColor,
) -> Vec<PathElement<(f64, f64)>> {
    points
        .iter()
        .filter_map(|p| {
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
        })
        .collect()
}

/// A curve's legend: its group, the runs per point and what its intervals are.
fn series_label(group: &str, points: &[Point], what: &str) -> String {
    let n: Vec<usize> = points.iter().map(|p| p.n).collect();
    let interval = if what == "success" {
        ", 95 % Wilson intervals"
    } else {
        ", means ± 1.96 SE"
    };
    if n.iter().all(|&v| v == n[0]) {
        format!("{group} ({} runs per point{interval})", n[0])
    } else {
        format!(
            "{group} ({}–{} runs per point{interval})",
            n.iter().min().unwrap_or(&0),
            n.iter().max().unwrap_or(&0)
        )
    }
}

pub fn heat_map<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cells: &[(f64, f64, usize, usize)],
    p1: &str,
    p2: &str,
    group: &str,
) -> Drawn {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    // The colour bar on the right: success rate 0 → 100 %.
    let (root, bar) = root.split_horizontally(root.dim_in_pixel().0.saturating_sub(120));
    colour_bar(&bar)?;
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
        .caption(
            format!("success rate, {group}"),
            Style::font(Style::FIGURE.title),
        )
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
        .label_style(Style::font(Style::PANEL.label))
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
                Style::font(15)
                    .into_font()
                    .color(if r < 0.5 { &BLACK } else { &WHITE }),
            )
        }))
        .map_err(e)?;
    root.present().map_err(e)
}

/// The heat map's colour bar: success rate 0 → 100 %.
fn colour_bar<DB: DrawingBackend>(bar: &DrawingArea<DB, Shift>) -> Drawn {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut cb = ChartBuilder::on(bar)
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
        .label_style(Style::font(Style::PANEL.legend))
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
    Ok(())
}
