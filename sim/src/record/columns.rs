//! One buffer for every per-tick series of a recording, sent as columns (one `send_columns` per
//! entity and flush instead of one `log` per row: row-by-row logging cost more than the physics).

use std::collections::BTreeMap;
use std::path::Path;

use rerun::{RecordingStream, SerializedComponentColumn, TimeColumn};

use crate::error::{Error, Result};

/// A point on both timelines: the `step` sequence and `sim_time` (s).
pub type Now = (i64, f64);

/// Rows of one entity: a batch of `lengths[i]` items per row.
struct Rows<T> {
    steps: Vec<i64>,
    times: Vec<f64>,
    lengths: Vec<usize>,
    items: Vec<T>,
}

impl<T> Default for Rows<T> {
    fn default() -> Self {
        Self {
            steps: Vec::new(),
            times: Vec::new(),
            lengths: Vec::new(),
            items: Vec::new(),
        }
    }
}

/// Buffered rows of items of type `T`, by entity path.
pub struct Columns<T> {
    by_path: BTreeMap<String, Rows<T>>,
    rows: usize,
}

impl<T> Default for Columns<T> {
    fn default() -> Self {
        Self {
            by_path: BTreeMap::new(),
            rows: 0,
        }
    }
}

impl<T> Columns<T> {
    /// Appends one row (a batch of items) to `path` at `now`.
    pub fn push(&mut self, path: &str, now: Now, items: impl IntoIterator<Item = T>) {
        let rows = match self.by_path.get_mut(path) {
            Some(r) => r,
            None => self.by_path.entry(path.to_owned()).or_default(),
        };
        let before = rows.items.len();
        rows.items.extend(items);
        rows.steps.push(now.0);
        rows.times.push(now.1);
        rows.lengths.push(rows.items.len() - before);
        self.rows += 1;
    }

    /// Rows buffered since the last flush.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Sends every entity's rows; `encode` turns the items and the row lengths into the
    /// archetype's component columns.
    pub fn flush<C, E>(
        &mut self,
        rec: &RecordingStream,
        file: &Path,
        encode: impl Fn(Vec<T>, Vec<usize>) -> std::result::Result<C, E>,
    ) -> Result<()>
    where
        C: IntoIterator<Item = SerializedComponentColumn>,
        E: std::fmt::Display,
    {
        for (path, r) in std::mem::take(&mut self.by_path) {
            if r.steps.is_empty() {
                continue;
            }
            let index = [
                TimeColumn::new_sequence("step", r.steps),
                TimeColumn::new_duration_secs("sim_time", r.times),
            ];
            let columns = encode(r.items, r.lengths).map_err(|e| Error::record(file, e))?;
            rec.send_columns(path.as_str(), index, columns)
                .map_err(|e| Error::record(file, e))?;
        }
        self.rows = 0;
        Ok(())
    }
}
