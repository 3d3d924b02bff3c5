//! `cdsim sweep`: a scenario expanded over its fields ([`spec`]), every case run in the physics
//! on a thread pool (one case per thread; a case's numbers do not depend on the thread count),
//! the finished cases logged as they end so an interrupted sweep resumes, and the results as
//! tables ([`table`]). A sweep can be split into shards (`--shard I/N`, or the index of a Slurm
//! array task or a Kubernetes Indexed Job) and the shards merged back ([`merge`]).

pub mod spec;
pub mod table;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::run::interrupt::Interrupt;
use crate::run::runner::{PlantKind, RunJob};
use crate::scenario::loaded::Scenario;
pub use spec::{Case, ParamValue, Shard, Sweep};
use table::{CaseRecord, Table};

/// Which cases keep a `.rrd` (in `DIR/rrd/case-NNNNN.rrd`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Recordings {
    #[default]
    None,
    /// Failed insertions and runs that ended early, re-run with the recorder (same numbers).
    Failures,
    All,
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    pub out: PathBuf,
    pub shard: Shard,
    /// Worker threads (0: one per core).
    pub threads: usize,
    pub recordings: Recordings,
    pub progress: bool,
    /// The controller kinds a case's `controller.kind` is looked up in.
    pub registry: crate::run::controllers::Registry,
    /// Refuse a case estimated above this many minutes (as `cdsim run --max-minutes`).
    pub max_minutes: f64,
}

/// What `DIR/sweep.json` records: enough to refuse resuming or merging a different sweep.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// `cdsim`'s version (and rapier's): results of another binary are not mixed.
    pub version: String,
    /// Where the sweep file and its base scenario were (absolute), and their text then: resume
    /// and `plot --front` use the text, from any folder.
    pub sweep_file: PathBuf,
    pub sweep_text: String,
    #[serde(default)]
    pub base_file: PathBuf,
    pub base_text: String,
    pub cases_total: usize,
    /// `None` for a merged table.
    pub shard: Option<Shard>,
}

impl Manifest {
    /// The manifest of `sweep` run as `shard` (`None`: merged).
    pub fn of(sweep: &Sweep, shard: Option<Shard>) -> Self {
        let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_owned());
        Self {
            version: binary_version(),
            sweep_file: absolute(&sweep.path),
            sweep_text: sweep.text.clone(),
            base_file: absolute(&sweep.base_path),
            base_text: sweep.base_text.clone(),
            cases_total: sweep.len(),
            shard,
        }
    }

    /// The sweep as it was when this folder was started, from the stored text.
    pub fn sweep(&self) -> Result<Sweep> {
        Sweep::from_texts(
            &self.sweep_text,
            &self.sweep_file,
            &self.base_text,
            &self.base_file,
        )
    }

    /// The expansion of the stored sweep text (the base scenario is not needed for it), checked
    /// against the stored case count.
    pub fn expansion(&self, path: &Path) -> Result<spec::Expansion> {
        let e = spec::parse(&self.sweep_text, &self.sweep_file)
            .and_then(|s| {
                spec::Expansion::new(&s).map_err(|m| Error::Parse {
                    path: self.sweep_file.clone(),
                    message: m,
                })
            })
            .map_err(|e| Error::Parse {
                path: path.to_owned(),
                message: format!("the stored sweep text: {e}"),
            })?;
        if e.len() != self.cases_total {
            return Err(Error::Parse {
                path: path.to_owned(),
                message: format!(
                    "cases_total is {} but the stored sweep text expands to {} cases",
                    self.cases_total,
                    e.len()
                ),
            });
        }
        Ok(e)
    }

    /// The stored files that now read differently (a missing file is not a change: the folder
    /// may have moved to another machine).
    pub fn changed_files(&self) -> Vec<PathBuf> {
        [
            (&self.sweep_file, &self.sweep_text),
            (&self.base_file, &self.base_text),
        ]
        .into_iter()
        .filter(|(p, text)| std::fs::read_to_string(p).is_ok_and(|now| now != **text))
        .map(|(p, _)| p.clone())
        .collect()
    }
}

/// The version string a manifest carries.
pub fn binary_version() -> String {
    format!(
        "cdsim {} (rapier3d {})",
        env!("CARGO_PKG_VERSION"),
        rapier3d::VERSION
    )
}

/// Pretty JSON of `value` for `path`, with a newline.
fn json_pretty(path: &Path, what: &'static str, value: &impl Serialize) -> Result<String> {
    serde_json::to_string_pretty(value)
        .map(|t| t + "\n")
        .map_err(|e| Error::serialise(path, what, e))
}

/// One JSON line of a record.
fn json_line(path: &Path, record: &CaseRecord) -> Result<String> {
    serde_json::to_string(record)
        .map(|t| t + "\n")
        .map_err(|e| Error::serialise(path, "a case record", e))
}

/// What a sweep did.
#[derive(Clone, Debug, Serialize)]
pub struct SweepReport {
    pub cases_total: usize,
    pub cases_in_shard: usize,
    /// Already in `summaries.jsonl` when this run started.
    pub resumed: usize,
    /// Run by this process.
    pub ran: usize,
    pub failed: usize,
    /// The signal that stopped the sweep, if one did.
    pub interrupted: Option<crate::error::Signal>,
    pub wall_time_s: f64,
}

fn io<'a>(path: &'a Path, what: &'static str) -> impl Fn(std::io::Error) -> Error + 'a {
    Error::io(path, what)
}

/// One writer per output folder: an advisory lock on `DIR/.lock`, held while the returned file
/// lives, with the holder's pid in it; a second process is refused naming the first's pid.
fn lock(dir: &Path) -> Result<std::fs::File> {
    let path = dir.join(".lock");
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(io(&path, "cannot open the lock"))?;
    match f.try_lock() {
        Ok(()) => {
            f.set_len(0).map_err(io(&path, "cannot write the lock"))?;
            write!(f, "{}", std::process::id()).map_err(io(&path, "cannot write the lock"))?;
            Ok(f)
        }
        Err(std::fs::TryLockError::WouldBlock) => {
            // The holder writes its pid just after it locks: give it a moment.
            let mut holder = String::new();
            for _ in 0..50 {
                holder = std::fs::read_to_string(&path).unwrap_or_default();
                if !holder.trim().is_empty() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            if holder.trim().is_empty() {
                holder = "unknown".into();
            }
            Err(Error::Request {
                path: dir.to_owned(),
                message: format!(
                    "another sweep (pid {}) is writing this folder; wait for it or choose another --out",
                    holder.trim()
                ),
            })
        }
        Err(std::fs::TryLockError::Error(cause)) => Err(Error::Io {
            path,
            what: "cannot lock",
            cause,
        }),
    }
}

/// Runs (or resumes) a sweep into `opts.out`.
pub fn run(sweep: &Sweep, opts: &SweepOptions) -> Result<SweepReport> {
    let t0 = std::time::Instant::now();
    check_cases(sweep, opts)?;
    let dir = &opts.out;
    let _lock = claim_folder(sweep, opts)?;
    let log_path = dir.join("summaries.jsonl");
    let mut records = resume_log(sweep, opts, &log_path)?;
    let done: std::collections::HashSet<usize> = records.iter().map(|r| r.case).collect();
    let pending: Vec<usize> = sweep
        .expansion
        .indices(opts.shard)
        .filter(|i| !done.contains(i))
        .collect();
    let in_shard = sweep.expansion.indices(opts.shard).count();
    let interrupt = Interrupt::install()?;
    let failed_before = records.iter().filter(|r| r.failed()).count();
    let new_records = run_pending(sweep, opts, &pending, &interrupt, &log_path, failed_before)?;
    let ran = new_records.len();
    records.extend(new_records);
    write_tables(dir, &records)?;
    Ok(SweepReport {
        cases_total: sweep.len(),
        cases_in_shard: in_shard,
        resumed: done.len(),
        ran,
        failed: records.iter().filter(|r| r.failed()).count(),
        interrupted: interrupt.received().map(crate::run::interrupt::signal_of),
        wall_time_s: t0.elapsed().as_secs_f64(),
    })
}

/// Refuses, before any case runs, a thread count beyond the cores and any case of the shard
/// that a run would refuse or whose cost is past the limit.
fn check_cases(sweep: &Sweep, opts: &SweepOptions) -> Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if opts.threads > cores {
        return Err(Error::Request {
            path: sweep.path.clone(),
            message: format!(
                "--threads {}: this machine has {cores} cores, and a case is one thread's work",
                opts.threads
            ),
        });
    }
    // Every case of the shard is checked before any runs (its fields, what a run refuses
    // before its first tick, its cost) and let go: a case is rebuilt from its index when it runs.
    for i in sweep.expansion.indices(opts.shard) {
        let case = sweep.case(i);
        let s = sweep.scenario(&case)?;
        opts.registry
            .admit(&s)
            .and_then(|()| {
                crate::run::cost::RunCost::of(&s, PlantKind::Physics).check(&s, opts.max_minutes)
            })
            .map_err(|e| Error::Parse {
                path: sweep.path.clone(),
                message: format!(
                    "case {} ({}): {e}",
                    case.index,
                    spec::describe(&case.params)
                ),
            })?;
    }
    Ok(())
}

/// Takes the output folder for this sweep: refuses a folder of other results or of another
/// sweep, writes the manifest of a new one, and holds its lock while the returned file lives.
fn claim_folder(sweep: &Sweep, opts: &SweepOptions) -> Result<std::fs::File> {
    let dir = &opts.out;
    let manifest = Manifest::of(sweep, Some(opts.shard));
    let manifest_path = dir.join("sweep.json");
    let results = ["summaries.jsonl", "results.csv", "results.parquet"];
    let not_a_sweep = || {
        (!manifest_path.exists() && results.iter().any(|f| dir.join(f).exists())).then(|| {
            Error::Request {
                path: dir.clone(),
                message:
                    "holds results but no sweep.json: not a sweep's folder; choose another --out"
                        .into(),
            }
        })
    };
    // Once before the lock (a user's folder is left as it was), once holding it.
    if let Some(e) = not_a_sweep() {
        return Err(e);
    }
    std::fs::create_dir_all(dir).map_err(io(dir, "cannot create the output folder"))?;
    let lock = lock(dir)?;
    if let Some(e) = not_a_sweep() {
        return Err(e);
    }
    if manifest_path.exists() {
        let old = read_manifest(&manifest_path)?;
        let same = old.version == manifest.version
            && old.sweep_text == manifest.sweep_text
            && old.base_text == manifest.base_text
            && old.shard == manifest.shard;
        if !same {
            let why = if old.version != manifest.version {
                format!("another binary ({})", old.version)
            } else if old.shard != manifest.shard {
                format!("another shard ({:?})", old.shard)
            } else if old.sweep_file == manifest.sweep_file && old.base_file == manifest.base_file {
                "this sweep before its sweep file or base scenario changed; resume with the \
                 stored text with --use-stored"
                    .to_owned()
            } else {
                format!(
                    "another sweep ({}, not {})",
                    old.sweep_file.display(),
                    manifest.sweep_file.display()
                )
            };
            return Err(Error::Request {
                path: dir.clone(),
                message: format!("holds results of {why}; or choose another --out"),
            });
        }
    } else {
        table::write_atomically(
            &manifest_path,
            json_pretty(&manifest_path, "the manifest", &manifest)?.as_bytes(),
        )?;
    }
    Ok(lock)
}

/// The finished cases of an earlier run of this sweep (checked against it and the shard; a
/// line cut off mid-write dropped, its case runs again).
fn resume_log(sweep: &Sweep, opts: &SweepOptions, log_path: &Path) -> Result<Vec<CaseRecord>> {
    let log = table::read_log(log_path)?;
    table::check_records(log_path, &log.records, sweep.len(), Some(&sweep.expansion))?;
    if let Some((line, r)) = log
        .records
        .iter()
        .find(|(_, r)| !opts.shard.contains(r.case))
    {
        return Err(Error::Parse {
            path: log_path.to_owned(),
            message: format!(
                "line {line}: case {} is not in shard {:?}",
                r.case, opts.shard
            ),
        });
    }
    if log.cut {
        // The case cut off mid-line runs again; the line goes.
        let kept: String = log
            .records
            .iter()
            .map(|(_, r)| json_line(log_path, r))
            .collect::<Result<_>>()?;
        table::write_atomically(log_path, kept.as_bytes())?;
    }
    Ok(log.records.into_iter().map(|(_, r)| r).collect())
}

/// Whether the sweep's log has gone (its folder deleted or moved while the sweep ran); then
/// the sweep's error is set in `slot`.
fn folder_gone(log_path: &Path, dir: &Path, slot: &Mutex<Option<Error>>) -> bool {
    if log_path.exists() {
        return false;
    }
    if let Ok(mut e) = slot.lock() {
        e.get_or_insert(Error::Request {
            path: dir.to_owned(),
            message: "the output folder was deleted or moved while the sweep ran \
                      (summaries.jsonl is gone): stopped; the cases finished since \
                      are lost, run again to start over"
                .into(),
        });
    }
    true
}

/// The progress bar of `n` cases (hidden unless asked for).
fn progress_bar(n: usize, shown: bool) -> ProgressBar {
    if !shown {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(n as u64);
    b.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} cases  {msg}  elapsed {elapsed}  left ~{eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b
}

/// Runs the `pending` cases on the thread pool, each record appended to the log as it ends;
/// the records this process finished.
fn run_pending(
    sweep: &Sweep,
    opts: &SweepOptions,
    pending: &[usize],
    interrupt: &Interrupt,
    log_path: &Path,
    failed_before: usize,
) -> Result<Vec<CaseRecord>> {
    let dir = &opts.out;
    let log = Mutex::new(
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log_path)
            .map_err(io(log_path, "cannot open"))?,
    );
    let bar = progress_bar(pending.len(), opts.progress);
    let failed = std::sync::atomic::AtomicUsize::new(failed_before);
    bar.set_message(format!("{failed_before} failed"));
    let new_records = Mutex::new(Vec::new());
    let write_error: Mutex<Option<Error>> = Mutex::new(None);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| Error::Request {
            path: sweep.path.clone(),
            message: format!("cannot start {} threads: {e}", opts.threads),
        })?;
    pool.install(|| {
        use rayon::prelude::*;
        pending.par_iter().for_each(|&i| {
            if interrupt.received().is_some() || write_error.lock().is_ok_and(|e| e.is_some()) {
                return;
            }
            let gone = |slot: &Mutex<Option<Error>>| folder_gone(log_path, dir, slot);
            if gone(&write_error) {
                return;
            }
            let case = sweep.case(i);
            let record = match sweep.scenario(&case) {
                Ok(scenario) => run_case(&case, &scenario, interrupt, opts),
                Err(e) => CaseRecord {
                    case: i,
                    params: case.params.clone(),
                    summary: None,
                    error: Some(e.to_string()),
                },
            };
            if record
                .summary
                .as_ref()
                .is_some_and(|s| s.stop.signal().is_some())
            {
                return; // not finished: the resumed sweep runs it again
            }
            if record.failed() {
                let n = failed.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                bar.set_message(format!("{n} failed"));
            }
            let written = json_line(log_path, &record).and_then(|line| {
                let mut f = log.lock().map_err(|_| Error::Request {
                    path: log_path.to_owned(),
                    message: "a thread writing it failed".into(),
                })?;
                f.write_all(line.as_bytes())
                    .and_then(|()| f.flush())
                    .map_err(io(log_path, "cannot append to"))
            });
            if let Err(e) = written
                && let Ok(mut slot) = write_error.lock()
            {
                *slot = Some(e);
            }
            if gone(&write_error) {
                return;
            }
            if let Ok(mut v) = new_records.lock() {
                v.push(record);
            }
            bar.inc(1);
        });
    });
    bar.finish_and_clear();
    if let Some(e) = write_error.into_inner().ok().flatten() {
        return Err(e);
    }
    new_records.into_inner().map_err(|_| Error::Request {
        path: log_path.to_owned(),
        message: "a case's thread failed; the finished cases are in the log".into(),
    })
}

fn run_case(
    case: &Case,
    scenario: &Scenario,
    interrupt: &Interrupt,
    opts: &SweepOptions,
) -> CaseRecord {
    let rrd = |i: usize| opts.out.join("rrd").join(format!("case-{i:05}.rrd"));
    let job = || {
        RunJob::new(PlantKind::Physics)
            .registry(&opts.registry)
            .interrupt(interrupt.clone())
            .max_minutes(opts.max_minutes)
    };
    let record_with = |path: PathBuf| -> Result<crate::metrics::summary::Summary> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d).map_err(io(d, "cannot create"))?;
        }
        job().recording(path).execute(scenario)
    };
    let result = if opts.recordings == Recordings::All {
        record_with(rrd(case.index))
    } else {
        job().execute(scenario)
    };
    let mut record = match result {
        Ok(summary) => CaseRecord {
            case: case.index,
            params: case.params.clone(),
            summary: Some(summary),
            error: None,
        },
        Err(e) => CaseRecord {
            case: case.index,
            params: case.params.clone(),
            summary: None,
            error: Some(e.to_string()),
        },
    };
    if opts.recordings == Recordings::Failures && record.failed() && interrupt.received().is_none()
    {
        // The same case again, recorded: a run is deterministic, so it is the same run.
        if let Err(e) = record_with(rrd(case.index)) {
            record
                .error
                .get_or_insert(format!("recording the failure: {e}"));
        }
    }
    record
}

/// Reads a sweep folder's `sweep.json`.
pub fn read_manifest(path: &Path) -> Result<Manifest> {
    let text = std::fs::read_to_string(path).map_err(io(path, "cannot read"))?;
    serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// Writes `results.csv` and `results.parquet` from the records.
pub fn write_tables(dir: &Path, records: &[CaseRecord]) -> Result<()> {
    let t = Table::of(records)?;
    t.write_csv(&dir.join("results.csv"))?;
    t.write_parquet(&dir.join("results.parquet"))
}

/// A merge writes over only an earlier merge of the same sweep (other entries, such as the
/// shard folders themselves, are left alone).
fn refuse_foreign_output(out: &Path, manifest: &Manifest) -> Result<()> {
    let earlier = out.join("sweep.json");
    let ours = [
        "sweep.json",
        "summaries.jsonl",
        "results.csv",
        "results.parquet",
    ];
    if ours.iter().any(|f| out.join(f).exists()) {
        let same = read_manifest(&earlier).is_ok_and(|e| {
            e.shard.is_none()
                && e.version == manifest.version
                && e.sweep_text == manifest.sweep_text
                && e.base_text == manifest.base_text
        });
        if !same {
            return Err(Error::Request {
                path: out.to_owned(),
                message: "holds results that are not an earlier merge of this sweep (sweep.json, summaries.jsonl or a results table); choose another --out".into(),
            });
        }
    }
    Ok(())
}

/// Refuses to merge shard `d` (manifest `m`) with `d0`'s when they are of another binary, sweep
/// file or base scenario.
fn same_sweep(d: &Path, m: &Manifest, d0: &Path, m0: &Manifest) -> Result<()> {
    let why = if m.version != m0.version {
        format!("binary {} vs {}", m.version, m0.version)
    } else if m.sweep_text != m0.sweep_text || m.base_text != m0.base_text {
        format!(
            "a different sweep file ({}) or base scenario",
            m.sweep_file.display()
        )
    } else {
        return Ok(());
    };
    Err(Error::Request {
        path: d.to_owned(),
        message: format!("cannot merge with {}: {why}", d0.display()),
    })
}

/// Joins the outputs of the shards of one sweep into `out`: refuses folders of another sweep
/// file, base scenario or binary, and a case found in two shards; returns the merged records
/// and the number of cases of the sweep that none of them holds.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(Vec<CaseRecord>, usize)> {
    let mut first: Option<(PathBuf, Manifest)> = None;
    let mut records: Vec<CaseRecord> = Vec::new();
    let mut seen = std::collections::HashMap::new();
    let same_folder =
        |a: &Path, b: &Path| match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(a), Ok(b)) => a == b,
            _ => a == b,
        };
    for (k, d) in dirs.iter().enumerate() {
        if let Some(earlier) = dirs[..k].iter().find(|e| same_folder(e, d)) {
            return Err(Error::Request {
                path: d.clone(),
                message: format!("is given twice (also as {})", earlier.display()),
            });
        }
        if same_folder(d, out) {
            return Err(Error::Request {
                path: out.to_owned(),
                message:
                    "is one of the shards: a merge never writes its inputs; choose another --out"
                        .into(),
            });
        }
        let manifest_path = d.join("sweep.json");
        if !manifest_path.exists() {
            return Err(Error::Request {
                path: d.clone(),
                message: "is not a sweep's folder (no sweep.json)".into(),
            });
        }
        let m = read_manifest(&manifest_path)?;
        let expansion = m.expansion(&manifest_path)?;
        if let Some((d0, m0)) = &first {
            same_sweep(d, &m, d0, m0)?;
        }
        let log_path = d.join("summaries.jsonl");
        let log = table::read_log(&log_path)?;
        table::check_records(&log_path, &log.records, m.cases_total, Some(&expansion))?;
        if let Some((line, r)) = log
            .records
            .iter()
            .find(|(_, r)| m.shard.is_some_and(|sh| !sh.contains(r.case)))
        {
            return Err(Error::Parse {
                path: log_path.clone(),
                message: format!("line {line}: case {} is not in shard {:?}", r.case, m.shard),
            });
        }
        for (_, r) in log.records {
            if let Some(other) = seen.insert(r.case, d.clone()) {
                return Err(Error::Request {
                    path: d.clone(),
                    message: format!(
                        "case {} is also in {}: overlapping shards",
                        r.case,
                        other.display()
                    ),
                });
            }
            records.push(r);
        }
        if first.is_none() {
            first = Some((d.clone(), m));
        }
    }
    let Some((_, mut manifest)) = first else {
        return Err(Error::Request {
            path: out.to_owned(),
            message: "nothing to merge".into(),
        });
    };
    records.sort_by_key(|r| r.case);
    let missing = manifest.cases_total.saturating_sub(records.len());
    refuse_foreign_output(out, &manifest)?;
    std::fs::create_dir_all(out).map_err(io(out, "cannot create"))?;
    manifest.shard = None;
    let manifest_path = out.join("sweep.json");
    table::write_atomically(
        &manifest_path,
        json_pretty(&manifest_path, "the manifest", &manifest)?.as_bytes(),
    )?;
    let log_path = out.join("summaries.jsonl");
    let lines: String = records
        .iter()
        .map(|r| json_line(&log_path, r))
        .collect::<Result<_>>()?;
    table::write_atomically(&out.join("summaries.jsonl"), lines.as_bytes())?;
    write_tables(out, &records)?;
    Ok((records, missing))
}
