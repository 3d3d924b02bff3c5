//! A sweep's results: one row per finished case, as JSON lines (the log a resumed sweep reads),
//! CSV and Parquet (the tables).
//!
//! Columns: `case`, one per swept parameter (its dotted path; `variant` for the variant's label),
//! then every scalar of the summary under its summary name (nested objects flattened with a dot,
//! `timing.wall_time_s`; two-element arrays as `name[0]`, `name[1]`; time series, matrices and
//! postures stay in `summaries.jsonl`), and `error` for a case that ended early or never ran.

use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::spec::ParamValue;
use crate::error::{Error, Result};
use crate::metrics::summary::Summary;

/// One finished case, as one line of `summaries.jsonl`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CaseRecord {
    pub case: usize,
    /// `[path, value]` in column order.
    pub params: Vec<(String, ParamValue)>,
    /// The run's summary (`None` when the case could not start: the error says why).
    pub summary: Option<Summary>,
    pub error: Option<String>,
}

impl CaseRecord {
    /// Whether the insertion failed or the run ended early.
    pub fn failed(&self) -> bool {
        self.error.is_some()
            || self
                .summary
                .as_ref()
                .is_none_or(|s| !s.physics.as_ref().is_some_and(|p| p.success))
    }
}

/// A table cell.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    Number(f64),
    Bool(bool),
    Text(String),
    Null,
}

/// The scalars of a summary, flattened, in the summary's order.
pub fn scalars(summary: &Summary) -> Result<Vec<(String, Cell)>> {
    let value = serde_json::to_value(summary)
        .map_err(|e| Error::serialise(&summary.scenario, "a summary", e))?;
    let mut out = Vec::new();
    flatten("", &value, &mut out);
    Ok(out)
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, Cell)>) {
    let Value::Object(map) = v else { return };
    for (k, v) in map {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Object(_) => flatten(&name, v, out),
            Value::Array(a) if a.len() <= 2 && a.iter().all(Value::is_number) => {
                for (i, x) in a.iter().enumerate() {
                    out.push((format!("{name}[{i}]"), cell(x)));
                }
            }
            Value::Array(_) => {}
            other => out.push((name, cell(other))),
        }
    }
}

fn cell(v: &Value) -> Cell {
    match v {
        Value::Number(n) => n.as_f64().map_or(Cell::Null, Cell::Number),
        Value::Bool(b) => Cell::Bool(*b),
        Value::String(s) => Cell::Text(s.clone()),
        Value::Null => Cell::Null,
        other => Cell::Text(other.to_string()),
    }
}

/// The rows as columns: names, then one cell per row per column.
pub struct Table {
    pub columns: Vec<String>,
    /// The swept parameters' columns (after `case`, before the summary's).
    pub params: Vec<String>,
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// Rows sorted by case; the column set is the union over rows, in first-seen order.
    pub fn of(records: &[CaseRecord]) -> Result<Self> {
        let mut records: Vec<&CaseRecord> = records.iter().collect();
        records.sort_by_key(|r| r.case);
        let named: Vec<Vec<(String, Cell)>> = records
            .iter()
            .map(|r| -> Result<Vec<(String, Cell)>> {
                let mut cells = vec![("case".to_owned(), Cell::Number(r.case as f64))];
                for (k, v) in &r.params {
                    cells.push((
                        k.clone(),
                        match v {
                            ParamValue::Number(x) => Cell::Number(*x),
                            ParamValue::Text(s) => Cell::Text(s.clone()),
                        },
                    ));
                }
                if let Some(s) = &r.summary {
                    cells.extend(scalars(s)?.into_iter().filter(|(k, _)| k != "error"));
                }
                let error = r
                    .error
                    .clone()
                    .or_else(|| r.summary.as_ref().and_then(|s| s.stop.error()));
                cells.push(("error".into(), error.map_or(Cell::Null, Cell::Text)));
                Ok(cells)
            })
            .collect::<Result<_>>()?;
        let mut columns: Vec<String> = Vec::new();
        let mut params: Vec<String> = Vec::new();
        for r in &records {
            for (k, _) in &r.params {
                if !params.contains(k) {
                    params.push(k.clone());
                }
            }
        }
        for row in &named {
            for (k, _) in row {
                if !columns.contains(k) {
                    columns.push(k.clone());
                }
            }
        }
        // `error` last, whatever came first.
        columns.retain(|c| c != "error");
        columns.push("error".into());
        let rows = named
            .into_iter()
            .map(|row| {
                columns
                    .iter()
                    .map(|c| {
                        row.iter()
                            .find(|(k, _)| k == c)
                            .map_or(Cell::Null, |(_, v)| v.clone())
                    })
                    .collect()
            })
            .collect();
        Ok(Self {
            columns,
            params,
            rows,
        })
    }

    fn column_type(&self, j: usize) -> DataType {
        if self.columns[j] == "case" {
            return DataType::UInt64;
        }
        let mut ty = None;
        for row in &self.rows {
            let t = match &row[j] {
                Cell::Number(_) => DataType::Float64,
                Cell::Bool(_) => DataType::Boolean,
                Cell::Text(_) => DataType::Utf8,
                Cell::Null => continue,
            };
            match &ty {
                None => ty = Some(t),
                Some(prev) if *prev != t => return DataType::Utf8,
                _ => {}
            }
        }
        ty.unwrap_or(DataType::Utf8)
    }

    /// The table as one Arrow record batch (numbers f64, `case` u64, nulls where a row lacks a
    /// column; a column of mixed types is text).
    pub fn record_batch(&self) -> Result<RecordBatch> {
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        for (j, name) in self.columns.iter().enumerate() {
            let ty = self.column_type(j);
            let col = self.rows.iter().map(|r| &r[j]);
            let array: ArrayRef = match ty {
                DataType::UInt64 => Arc::new(UInt64Array::from_iter(col.map(|c| match c {
                    Cell::Number(x) => Some(*x as u64),
                    _ => None,
                }))),
                DataType::Float64 => Arc::new(Float64Array::from_iter(col.map(|c| match c {
                    Cell::Number(x) => Some(*x),
                    _ => None,
                }))),
                DataType::Boolean => Arc::new(BooleanArray::from_iter(col.map(|c| match c {
                    Cell::Bool(b) => Some(*b),
                    _ => None,
                }))),
                _ => Arc::new(StringArray::from_iter(col.map(text))),
            };
            fields.push(Field::new(name, ty, name != "case"));
            arrays.push(array);
        }
        RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).map_err(|e| Error::Parse {
            path: "results".into(),
            message: format!("cannot build the table: {e}"),
        })
    }

    /// Writes `results.parquet`.
    pub fn write_parquet(&self, path: &Path) -> Result<()> {
        let batch = self.record_batch()?;
        let io = |e: &dyn std::fmt::Display| Error::Table {
            path: path.to_owned(),
            message: format!("cannot write Parquet: {e}"),
        };
        let file = std::fs::File::create(path).map_err(|cause| Error::Io {
            path: path.to_owned(),
            what: "cannot create",
            cause,
        })?;
        let mut w =
            parquet::arrow::ArrowWriter::try_new(file, batch.schema(), None).map_err(|e| io(&e))?;
        w.write(&batch).map_err(|e| io(&e))?;
        w.close().map_err(|e| io(&e))?;
        Ok(())
    }

    /// Writes `results.csv` (RFC 4180; empty for null; numbers in Rust's shortest round-trip
    /// form).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        let mut out = String::new();
        let line = |cells: Vec<String>| cells.join(",") + "\n";
        out.push_str(&line(self.columns.iter().map(|c| quote(c)).collect()));
        for row in &self.rows {
            out.push_str(&line(
                row.iter()
                    .map(|c| text(c).map(|t| quote(&t)).unwrap_or_default())
                    .collect(),
            ));
        }
        write_atomically(path, out.as_bytes())
    }
}

fn text(c: &Cell) -> Option<String> {
    match c {
        Cell::Number(x) => Some(format!("{x}")),
        Cell::Bool(b) => Some(b.to_string()),
        Cell::Text(s) => Some(s.clone()),
        Cell::Null => None,
    }
}

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// Writes through a temporary file and a rename, so a reader never sees half a table.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    let io = |cause| Error::Io {
        path: path.to_owned(),
        what: "cannot write",
        cause,
    };
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// A `summaries.jsonl` as read: each record with its line number, and whether a last line was
/// cut short (the process killed while writing it; it is left out).
pub struct Log {
    pub records: Vec<(usize, CaseRecord)>,
    pub cut: bool,
}

/// Reads `summaries.jsonl` without writing it. A last line cut short is left out (and said in
/// [`Log::cut`]); a bad line elsewhere is an error naming the file and line.
pub fn read_log(path: &Path) -> Result<Log> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(Log {
                records: Vec::new(),
                cut: false,
            });
        }
        Err(cause) => {
            return Err(Error::Io {
                path: path.to_owned(),
                what: "cannot read",
                cause,
            });
        }
    };
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| (i + 1, l))
        .collect();
    let mut log = Log {
        records: Vec::new(),
        cut: false,
    };
    for (k, (line, l)) in lines.iter().enumerate() {
        match serde_json::from_str::<CaseRecord>(l) {
            Ok(r) => log.records.push((*line, r)),
            Err(_) if k + 1 == lines.len() && !text.ends_with('\n') => log.cut = true,
            Err(e) => {
                return Err(Error::Parse {
                    path: path.to_owned(),
                    message: format!("line {line}: {e}"),
                });
            }
        }
    }
    Ok(log)
}

/// The records of `summaries.jsonl` ([`read_log`]), in file order; the file is not written.
pub fn read_records(path: &Path) -> Result<Vec<CaseRecord>> {
    Ok(read_log(path)?
        .records
        .into_iter()
        .map(|(_, r)| r)
        .collect())
}

/// Refuses records that cannot be this sweep's: a case outside `0..total`, a case twice, or
/// (with the expansion) parameters other than the expansion's for that case; names file and line.
pub fn check_records(
    path: &Path,
    records: &[(usize, CaseRecord)],
    total: usize,
    expansion: Option<&super::spec::Expansion>,
) -> Result<()> {
    let bad = |line: usize, message: String| Error::Parse {
        path: path.to_owned(),
        message: format!("line {line}: {message}"),
    };
    let mut seen = std::collections::HashMap::new();
    for (line, r) in records {
        if r.case >= total {
            return Err(bad(
                *line,
                format!("case {} is outside the sweep's {total} cases", r.case),
            ));
        }
        if let Some(first) = seen.insert(r.case, *line) {
            return Err(bad(
                *line,
                format!("case {} is also on line {first}", r.case),
            ));
        }
        if let Some(expected) = expansion.map(|e| e.case(r.case).params)
            && expected != r.params
        {
            return Err(bad(
                *line,
                format!(
                    "case {}'s parameters ({}) are not the sweep's ({})",
                    r.case,
                    super::spec::describe(&r.params),
                    super::spec::describe(&expected)
                ),
            ));
        }
    }
    Ok(())
}
