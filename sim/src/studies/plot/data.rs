//! A sweep's results table as the figures read it: groups, success, forces, the swept
//! parameters (drawn ones binned), curves with their intervals, and the axis labels and units
//! of the scenario fields.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};
use crate::studies::sweep::table::{Cell, Table};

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
        "hole.clearance" | "clearance_m" => mm("hole clearance (diametral)"),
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
/// Bins of a drawn parameter.
pub const BINS: usize = 8;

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

pub struct Data {
    /// The groups in the order they first appear.
    pub groups: Vec<String>,
    /// Per row: group, success, peak lateral force.
    pub rows: Vec<(String, bool, Option<f64>)>,
    /// Numeric swept parameters and their per-row values.
    pub params: Vec<(String, Vec<f64>)>,
}

/// The table's rows as the figures read them: a group (the `variant` column, else the swept
/// `controller.mode`, else the summary's `controller`), success and the peak lateral force; and
/// the numeric swept parameters that take more than one value. A column the figures need and
/// the table lacks is an error naming it.
pub fn data(t: &Table, path: &Path) -> Result<Data> {
    let col = |name: &str| t.columns.iter().position(|c| c == name);
    let missing = |name: &str| Error::Plot {
        path: path.to_owned(),
        message: format!(
            "the results have no column `{name}` (no case produced a summary?): nothing to plot"
        ),
    };
    let group_col = col("variant")
        .or(col("controller.mode"))
        .or(col("controller"))
        .ok_or_else(|| missing("controller"))?;
    let success = col("success").ok_or_else(|| missing("success"))?;
    let lateral = col("peak_lateral_force_n").ok_or_else(|| missing("peak_lateral_force_n"))?;
    let rows: Vec<(String, bool, Option<f64>)> = t
        .rows
        .iter()
        .map(|r| {
            let g = match &r[group_col] {
                Cell::Text(s) => s.clone(),
                _ => "—".into(),
            };
            let ok = r[success] == Cell::Bool(true);
            let lat = match r[lateral] {
                Cell::Number(x) => Some(x),
                _ => None,
            };
            (g, ok, lat)
        })
        .collect();
    let mut groups: Vec<String> = Vec::new();
    for (g, _, _) in &rows {
        if !groups.contains(g) {
            groups.push(g.clone());
        }
    }
    // A sweep over named parts (`part.nist`, text) is read against each part's clearance.
    let by_part = t.params.iter().any(|p| p == "part.nist")
        && !t.params.iter().any(|p| p == "hole.clearance");
    let params = t
        .params
        .iter()
        .map(String::as_str)
        .chain(by_part.then_some("clearance_m"))
        .filter_map(col)
        .filter(|&j| j != group_col)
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
    Ok(Data {
        groups,
        rows,
        params,
    })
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
pub fn positions(values: &[f64]) -> Vec<f64> {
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
pub fn curves(d: &Data, param: &str) -> Curves {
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

#[cfg(test)]
mod tests {
    use crate::studies::plot::data::*;

    fn table(columns: &[&str]) -> Table {
        Table {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            params: vec!["variant".into()],
            rows: vec![
                columns
                    .iter()
                    .map(|c| match *c {
                        "variant" => Cell::Text("a".into()),
                        "success" => Cell::Bool(true),
                        _ => Cell::Number(1.0),
                    })
                    .collect(),
            ],
        }
    }

    #[test]
    fn a_column_the_figures_need_is_an_error_naming_it() {
        let path = Path::new("results");
        let all = ["case", "variant", "success", "peak_lateral_force_n"];
        let d = data(&table(&all), path).unwrap();
        assert_eq!(d.groups, ["a"]);
        for missing in ["success", "peak_lateral_force_n"] {
            let cols: Vec<&str> = all.iter().copied().filter(|c| *c != missing).collect();
            let e = data(&table(&cols), path).err().unwrap().to_string();
            assert!(e.contains(&format!("`{missing}`")), "{e}");
        }
        // No group column at all (no variant, no mode, no summary's controller): an error, not
        // one silent "all" group.
        let e = data(&table(&["case", "success", "peak_lateral_force_n"]), path)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("`controller`"), "{e}");
    }

    #[test]
    fn a_sweep_over_named_parts_is_read_against_their_clearance() {
        let row = |part: &str, c: f64| {
            vec![
                Cell::Text("a".into()),
                Cell::Text(part.into()),
                Cell::Bool(true),
                Cell::Number(1.0),
                Cell::Number(c),
            ]
        };
        let t = |params: &[&str]| Table {
            columns: [
                "variant",
                "part.nist",
                "success",
                "peak_lateral_force_n",
                "clearance_m",
            ]
            .map(String::from)
            .to_vec(),
            params: params.iter().map(|p| p.to_string()).collect(),
            rows: vec![row("round_4", 0.000112), row("round_16", 0.000517)],
        };
        let d = data(&t(&["variant", "part.nist"]), Path::new("results")).unwrap();
        let names: Vec<&str> = d.params.iter().map(|(p, _)| p.as_str()).collect();
        assert_eq!(names, ["clearance_m"]);
        // Without a part on the grid the summary's clearance is no axis.
        let plain = data(&t(&["variant"]), Path::new("results")).unwrap();
        assert!(plain.params.is_empty());
    }
}
