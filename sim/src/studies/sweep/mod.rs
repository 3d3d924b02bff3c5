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
pub use spec::{Case, ParamValue, Sweep};
use table::{CaseRecord, Table};

/// Which cases a process runs: every `count`-th case of the expansion, from `index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// `I/N`, 0 ≤ I < N.
    pub fn parse(s: &str) -> std::result::Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s:?}: write I/N, e.g. 0/4"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s:?}: I is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s:?}: N is not a number"))?;
        Self::new(index, count).map_err(|m| format!("--shard {s:?}: {m}"))
    }

    fn new(index: usize, count: usize) -> std::result::Result<Self, String> {
        if count == 0 || index >= count {
            return Err(format!("needs 0 ≤ I < N, got {index}/{count}"));
        }
        Ok(Self { index, count })
    }

    /// The shard a cluster scheduler assigned, from its environment: Slurm job arrays
    /// (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT`) or a
    /// Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`, of `count`, the Job's `completions`,
    /// which Kubernetes does not export). `None` when neither is set.
    pub fn from_env(
        get: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> std::result::Result<Option<Self>, String> {
        let num = |name: &str| -> std::result::Result<Option<usize>, String> {
            get(name)
                .map(|v| {
                    v.trim()
                        .parse()
                        .map_err(|_| format!("{name}={v:?} is not a number"))
                })
                .transpose()
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let n = count
                .or(num("SLURM_ARRAY_TASK_COUNT")?)
                .ok_or("SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT (or --shards)")?;
            let i = id
                .checked_sub(min)
                .ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?;
            return Self::new(i, n)
                .map(Some)
                .map_err(|m| format!("Slurm array: {m}"));
        }
        if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let n = count
                .ok_or("JOB_COMPLETION_INDEX is set: give the Job's completions as --shards N")?;
            return Self::new(i, n)
                .map(Some)
                .map_err(|m| format!("Indexed Job: {m}"));
        }
        Ok(None)
    }

    pub fn contains(&self, case: usize) -> bool {
        case % self.count == self.index
    }
}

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
    pub sweep_file: PathBuf,
    pub sweep_text: String,
    pub base_text: String,
    pub cases_total: usize,
    /// `None` for a merged table.
    pub shard: Option<Shard>,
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
    move |cause| Error::Io {
        path: path.to_owned(),
        what,
        cause,
    }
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
            let holder = std::fs::read_to_string(&path).unwrap_or_default();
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
    // Every case is checked before any runs: its fields, its controller kind, its cost.
    let scenarios = sweep.validate()?;
    for (case, s) in sweep.cases.iter().zip(&scenarios) {
        opts.registry
            .check(s)
            .and_then(|()| {
                crate::run::cost::RunCost::of(s, PlantKind::Physics).check(s, opts.max_minutes)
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
    let dir = &opts.out;
    std::fs::create_dir_all(dir).map_err(io(dir, "cannot create the output folder"))?;
    let _lock = lock(dir)?;
    let manifest = Manifest {
        version: binary_version(),
        sweep_file: sweep.path.clone(),
        sweep_text: sweep.text.clone(),
        base_text: sweep.base_text.clone(),
        cases_total: sweep.cases.len(),
        shard: Some(opts.shard),
    };
    let manifest_path = dir.join("sweep.json");
    let results = ["summaries.jsonl", "results.csv", "results.parquet"];
    if !manifest_path.exists() && results.iter().any(|f| dir.join(f).exists()) {
        return Err(Error::Request {
            path: dir.clone(),
            message: "holds results but no sweep.json: not a sweep's folder; choose another --out"
                .into(),
        });
    }
    if manifest_path.exists() {
        let old = read_manifest(&manifest_path)?;
        let same = old.version == manifest.version
            && old.sweep_text == manifest.sweep_text
            && old.base_text == manifest.base_text
            && old.shard == manifest.shard;
        if !same {
            return Err(Error::Request {
                path: dir.clone(),
                message: format!(
                    "holds results of another sweep, shard or binary ({} of {}, shard {:?}); \
                     choose another --out",
                    old.version,
                    old.sweep_file.display(),
                    old.shard
                ),
            });
        }
    } else {
        table::write_atomically(
            &manifest_path,
            json_pretty(&manifest_path, "the manifest", &manifest)?.as_bytes(),
        )?;
    }
    let log_path = dir.join("summaries.jsonl");
    let log = table::read_log(&log_path)?;
    table::check_records(
        &log_path,
        &log.records,
        sweep.cases.len(),
        Some(&sweep.cases),
    )?;
    if let Some((line, r)) = log
        .records
        .iter()
        .find(|(_, r)| !opts.shard.contains(r.case))
    {
        return Err(Error::Parse {
            path: log_path.clone(),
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
            .map(|(_, r)| json_line(&log_path, r))
            .collect::<Result<_>>()?;
        table::write_atomically(&log_path, kept.as_bytes())?;
    }
    let mut records: Vec<CaseRecord> = log.records.into_iter().map(|(_, r)| r).collect();
    let done: std::collections::HashSet<usize> = records.iter().map(|r| r.case).collect();
    let pending: Vec<usize> = (0..sweep.cases.len())
        .filter(|&i| opts.shard.contains(i) && !done.contains(&i))
        .collect();
    let in_shard = (0..sweep.cases.len())
        .filter(|&i| opts.shard.contains(i))
        .count();

    let interrupt = Interrupt::install()?;
    let log = Mutex::new(
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .map_err(io(&log_path, "cannot open"))?,
    );
    let bar = if opts.progress {
        let b = ProgressBar::new(pending.len() as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} cases  {msg}  elapsed {elapsed}  left ~{eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let failed_before = records.iter().filter(|r| r.failed()).count();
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
            let case = &sweep.cases[i];
            let record = run_case(case, &scenarios[i], &interrupt, opts);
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
            let written = json_line(&log_path, &record).and_then(|line| {
                let mut f = log.lock().map_err(|_| Error::Request {
                    path: log_path.clone(),
                    message: "a thread writing it failed".into(),
                })?;
                f.write_all(line.as_bytes())
                    .and_then(|()| f.flush())
                    .map_err(io(&log_path, "cannot append to"))
            });
            if let Err(e) = written
                && let Ok(mut slot) = write_error.lock()
            {
                *slot = Some(e);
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
    let new_records = new_records.into_inner().map_err(|_| Error::Request {
        path: log_path.clone(),
        message: "a case's thread failed; the finished cases are in the log".into(),
    })?;
    let ran = new_records.len();
    records.extend(new_records);
    write_tables(dir, &records)?;
    Ok(SweepReport {
        cases_total: sweep.cases.len(),
        cases_in_shard: in_shard,
        resumed: done.len(),
        ran,
        failed: records.iter().filter(|r| r.failed()).count(),
        interrupted: interrupt.received().map(crate::run::interrupt::signal_of),
        wall_time_s: t0.elapsed().as_secs_f64(),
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
    let record_with = |path: PathBuf| -> Result<crate::run::summary::Summary> {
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

/// Joins the outputs of the shards of one sweep into `out`: refuses folders of another sweep
/// file, base scenario or binary, and a case found in two shards; returns the merged records
/// and the number of cases of the sweep that none of them holds.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(Vec<CaseRecord>, usize)> {
    let mut first: Option<(PathBuf, Manifest)> = None;
    let mut records: Vec<CaseRecord> = Vec::new();
    let mut seen = std::collections::HashMap::new();
    for d in dirs {
        let m = read_manifest(&d.join("sweep.json"))?;
        if let Some((d0, m0)) = &first {
            let why = if m.version != m0.version {
                Some(format!("binary {} vs {}", m.version, m0.version))
            } else if m.sweep_text != m0.sweep_text || m.base_text != m0.base_text {
                Some(format!(
                    "a different sweep file ({}) or base scenario",
                    m.sweep_file.display()
                ))
            } else {
                None
            };
            if let Some(why) = why {
                return Err(Error::Request {
                    path: d.clone(),
                    message: format!("cannot merge with {}: {why}", d0.display()),
                });
            }
        }
        let log_path = d.join("summaries.jsonl");
        let log = table::read_log(&log_path)?;
        table::check_records(&log_path, &log.records, m.cases_total, None)?;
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
    // What a merge writes is written over only if it is an earlier merge of this same sweep
    // (other entries, such as the shard folders themselves, are left alone).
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
