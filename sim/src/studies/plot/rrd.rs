//! The sweep as one Rerun recording beside the runs'.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::studies::plot::data::Data;
use crate::studies::sweep::spec::stem as file_stem;
use crate::studies::sweep::table::{Cell, Table};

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
pub fn log_rrd(path: &Path, t: &Table, d: &Data) -> Result<PathBuf> {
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
