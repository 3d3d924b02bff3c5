//! Many runs of one scenario stepped together: the core of `cdsim.SimBatch` (a command per run
//! per tick, for a user's own loop) and of `cdsim.VecEnv` ([`crate::env`]).
//!
//! Each run ([`Cell`]) is stepped by one thread of the batch's pool ([`Lockstep`]) at a time,
//! with the GIL released for the whole batch's step. Runs share nothing, so run i's numbers are
//! a single run's, bit for bit, whatever the batch's size and thread count.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use cdsim::Scenario;
use cdsim::run::lockstep::Lockstep;
use cdsim::run::{PaperController, PlantKind, RunJob, Running, Summary};
use cdsim_controller::interface::{
    Controller, Diagnostics as CdsDiagnostics, JointCommand, Measurement,
};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::errors::{self, Kind};
use crate::layout::{CMD_LEN, OBS_LEN, Observation, floats, unpack_command};
use crate::{effort_limits, load, plant_kind, summary_json};
use cdsim_controller::CellVector;

/// What drives a run's joints each tick. One per run and never in an array, so the held
/// command's size costs nothing: it stays inline, written each step without an allocation.
#[allow(clippy::large_enum_variant)]
pub enum Drive {
    /// The caller's command, held until the next (`None`: none given yet).
    Hold(Option<JointCommand>),
    /// The paper's controller, steered between steps (target offset, K_des).
    Paper(Box<PaperController>),
}

/// The controller a [`Cell`]'s run ticks: its [`Drive`], shared with the cell so that the
/// batch sets it between steps.
struct Driven {
    drive: Arc<Mutex<Drive>>,
    name: &'static str,
    diagnostics: Option<CdsDiagnostics>,
    k_cms: Option<[f64; 2]>,
}

impl Controller for Driven {
    fn name(&self) -> &str {
        self.name
    }

    fn tick(&mut self, m: &Measurement) -> cdsim_controller::Result<JointCommand> {
        let invalid = |message: String| cdsim_controller::Error::Invalid {
            field: "controller".into(),
            message,
        };
        let mut drive = self
            .drive
            .lock()
            .map_err(|_| invalid("the batch's drive was poisoned".into()))?;
        match &mut *drive {
            Drive::Hold(Some(c)) => Ok(*c),
            Drive::Hold(None) => Err(invalid(format!(
                "no command was given for t = {:.4} s",
                m.t
            ))),
            Drive::Paper(p) => {
                let c = p.tick(m)?;
                self.diagnostics = p.diagnostics().copied();
                self.k_cms = p.k_cms();
                Ok(c)
            }
        }
    }

    fn diagnostics(&self) -> Option<&CdsDiagnostics> {
        self.diagnostics.as_ref()
    }

    fn k_cms(&self) -> Option<[f64; 2]> {
        self.k_cms
    }
}

/// How a cell's step ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// The run goes on.
    Going,
    /// The run reached its duration.
    Done,
    /// The run stopped early (diverged, refused a command, …): its summary says why.
    Stopped,
    /// The run had ended before this step: nothing ran.
    Ended,
}

impl Status {
    fn code(self) -> u8 {
        match self {
            Status::Going => 0,
            Status::Done => 1,
            Status::Stopped => 2,
            Status::Ended => 3,
        }
    }
}

/// One run of the batch: the episode's scenario, its run, what drives it, its observation.
pub struct Cell {
    pub scenario: Scenario,
    running: Option<Running<'static>>,
    pub drive: Arc<Mutex<Drive>>,
    observer: Observation,
    summary: Option<Summary>,
    error: Option<String>,
}

impl Cell {
    /// The run of `scenario` started, driven by the paper's controller or by held commands,
    /// recorded to `record`.
    pub fn start(
        scenario: Scenario,
        plant: PlantKind,
        paper: bool,
        record: Option<PathBuf>,
    ) -> cdsim::Result<Self> {
        let drive = if paper {
            Drive::Paper(Box::new(PaperController::new(&scenario, None)?))
        } else {
            Drive::Hold(None)
        };
        let drive = Arc::new(Mutex::new(drive));
        let mut job = RunJob::new(plant);
        if let Some(p) = record {
            job = job.recording(p);
        }
        job.controller = Some(Box::new(Driven {
            drive: Arc::clone(&drive),
            name: if paper {
                PaperController::NAME
            } else {
                "python"
            },
            diagnostics: None,
            k_cms: None,
        }));
        let running = job.start(&scenario)?;
        Ok(Self {
            observer: Observation::new(&scenario),
            scenario,
            running: Some(running),
            drive,
            summary: None,
            error: None,
        })
    }

    /// The observation now (after the ticks done) into `out`.
    pub fn observe(&self, out: &mut [f64]) {
        if let Some(r) = &self.running {
            self.observer.write(r.state(), out);
        }
    }

    /// The measurement the next tick's controller reads.
    pub fn measurement(&self) -> Option<Measurement> {
        let r = self.running.as_ref()?;
        Some(*r.state().reading())
    }

    /// Up to `ticks` ticks, fewer if the run ends or (with `until_event`) the peg is inserted
    /// or jams; the observation after them into `out`.
    pub fn step(&mut self, ticks: u32, until_event: bool, out: &mut [f64]) -> Status {
        let Some(r) = self.running.as_mut() else {
            return Status::Ended;
        };
        let mut going = true;
        for _ in 0..ticks {
            going = r.tick();
            self.observer.saw(r.state());
            if !going || (until_event && self.observer.event()) {
                break;
            }
        }
        self.observer.write(r.state(), out);
        if going {
            return Status::Going;
        }
        self.finish();
        match &self.summary {
            Some(s) if s.stop.completed() => Status::Done,
            _ => Status::Stopped,
        }
    }

    /// Whether the peg is in (or jammed), as the observation says.
    pub fn event(&self) -> (bool, bool) {
        self.observer.flags()
    }

    fn finish(&mut self) {
        if let Some(r) = self.running.take() {
            self.keep(r.finish());
        }
    }

    /// Ends the run (if one is going) at this tick as closed by the caller, keeping its summary.
    pub fn close(&mut self) {
        if let Some(r) = self.running.take() {
            self.keep(r.close());
        }
    }

    fn keep(&mut self, finished: cdsim::Result<Summary>) {
        match finished {
            Ok(s) => self.summary = Some(s),
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// The summary of the run that ended, or why there is none.
    pub fn summary(&self) -> Result<&Summary, String> {
        match (&self.summary, &self.error) {
            (Some(s), _) => Ok(s),
            (None, Some(e)) => Err(format!("the run has no summary: {e}")),
            (None, None) if self.running.is_some() => Err("the run is still going".into()),
            (None, None) => Err("no summary".into()),
        }
    }
}

/// A run, its observation and its status of one step, locked by the one thread that steps it.
type StepSlot<'c> = Mutex<(&'c mut Option<Cell>, &'c mut [f64], Status)>;

/// A scenario's runs, stepped together on a pool of threads.
pub struct Cells {
    pub base: Scenario,
    plant: PlantKind,
    paper: bool,
    record: Option<PathBuf>,
    pool: Lockstep,
    pub cells: Vec<Option<Cell>>,
    /// The last observation of every run, `OBS_LEN` values each, run after run.
    pub obs: Vec<f64>,
}

/// Where run `i` of `n` records: `record` itself for one run, `stem.i.rrd` beside it for more.
fn record_path(record: &Path, i: usize, n: usize) -> PathBuf {
    if n == 1 {
        return record.to_owned();
    }
    let stem = record.file_stem().unwrap_or_default().to_string_lossy();
    record.with_file_name(format!("{stem}.{i}.rrd"))
}

impl Cells {
    /// `n` runs of `base` on `threads` threads (default: one per run, at most one per core).
    pub fn new(
        base: Scenario,
        n: usize,
        plant: PlantKind,
        paper: bool,
        threads: Option<usize>,
        record: Option<PathBuf>,
    ) -> PyResult<Self> {
        if n == 0 {
            return Err(errors::scenario("n = 0: a batch has at least one run"));
        }
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let threads = match threads {
            Some(0) => return Err(errors::scenario("threads = 0: at least one")),
            Some(t) => t,
            None => n.min(cores),
        };
        let pool = Lockstep::new(threads, "cdsim-batch")
            .map_err(|e| errors::raise(Kind::Output, format!("the batch's threads: {e}")))?;
        Ok(Self {
            base,
            plant,
            paper,
            record,
            pool,
            cells: (0..n).map(|_| None).collect(),
            obs: vec![0.0; n * OBS_LEN],
        })
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn threads(&self) -> usize {
        self.pool.threads()
    }

    /// Checks a list of run indices.
    pub fn check_index(&self, index: &[usize]) -> PyResult<()> {
        if let Some(i) = index.iter().find(|&&i| i >= self.len()) {
            return Err(errors::command(format!(
                "index {i}: the batch has {} runs",
                self.len()
            )));
        }
        Ok(())
    }

    /// Starts the runs `index` again, run `index[k]` from the base scenario with `edits[k]`
    /// (in parallel), after closing the runs they replace.
    pub fn reset(
        &mut self,
        py: Python<'_>,
        index: &[usize],
        edits: Vec<Vec<(String, toml::Value)>>,
    ) -> PyResult<()> {
        self.check_index(index)?;
        // The runs replaced end first: a recording path is free again before its next run.
        for &i in index {
            if let Some(old) = self.cells[i].as_mut() {
                old.close();
            }
        }
        let n = self.len();
        let (base, plant, paper) = (&self.base, self.plant, self.paper);
        let record = self.record.as_deref();
        let started: Vec<Mutex<Option<cdsim::Result<Cell>>>> =
            index.iter().map(|_| Mutex::new(None)).collect();
        let pool = &mut self.pool;
        py.detach(|| {
            pool.run(index.len(), |k| {
                let (i, e) = (index[k], &edits[k]);
                let cell = base.with(e).and_then(|s| {
                    Cell::start(s, plant, paper, record.map(|r| record_path(r, i, n)))
                });
                *started[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(cell);
            })
        });
        let started = started.into_iter().map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("the pool started every run")
        });
        for (&i, cell) in index.iter().zip(started) {
            let cell = cell.map_err(errors::of)?;
            cell.observe(&mut self.obs[i * OBS_LEN..(i + 1) * OBS_LEN]);
            self.cells[i] = Some(cell);
        }
        Ok(())
    }

    /// One step of every run with `active[i]` (all when `None`): `ticks` ticks each, in
    /// parallel, with the GIL released; the statuses, one per run.
    pub fn step(
        &mut self,
        py: Python<'_>,
        active: Option<&[bool]>,
        ticks: u32,
        until_event: bool,
    ) -> PyResult<Vec<Status>> {
        if let Some(a) = active
            && a.len() != self.len()
        {
            return Err(errors::command(format!(
                "active: {} flags, expected {}",
                a.len(),
                self.len()
            )));
        }
        if let Some(i) = self.cells.iter().position(Option::is_none) {
            return Err(errors::state(format!(
                "run {i} was never started: reset() first"
            )));
        }
        let slots: Vec<StepSlot<'_>> = self
            .cells
            .iter_mut()
            .zip(self.obs.chunks_mut(OBS_LEN))
            .map(|(cell, out)| Mutex::new((cell, out, Status::Ended)))
            .collect();
        let pool = &mut self.pool;
        py.detach(|| {
            pool.run(slots.len(), |i| {
                let mut slot = slots[i].lock().unwrap_or_else(|e| e.into_inner());
                let (cell, out, status) = &mut *slot;
                if let Some(c) = cell.as_mut()
                    && active.is_none_or(|a| a[i])
                {
                    *status = c.step(ticks, until_event, out);
                }
            })
        });
        Ok(slots
            .into_iter()
            .map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()).2)
            .collect())
    }

    /// Run `i`.
    pub fn cell(&self, i: usize) -> PyResult<&Cell> {
        self.check_index(&[i])?;
        self.cells[i]
            .as_ref()
            .ok_or_else(|| errors::state(format!("run {i} was never started: reset() first")))
    }

    pub fn cell_mut(&mut self, i: usize) -> PyResult<&mut Cell> {
        self.check_index(&[i])?;
        self.cells[i]
            .as_mut()
            .ok_or_else(|| errors::state(format!("run {i} was never started: reset() first")))
    }

    /// The summary of run `i` as JSON.
    pub fn summary_json(&self, i: usize) -> PyResult<String> {
        let s = self.cell(i)?.summary().map_err(errors::state)?;
        summary_json(s)
    }

    /// Closes every run that is going, keeping its summary.
    pub fn close(&mut self) {
        for c in self.cells.iter_mut().flatten() {
            c.close();
        }
    }
}

/// The edits of one run: `overrides` (JSON object of dotted path → value, or `None`).
pub fn edits(overrides: Option<&str>) -> PyResult<Vec<(String, toml::Value)>> {
    let Some(json) = overrides else {
        return Ok(Vec::new());
    };
    let map: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(json).map_err(|e| errors::scenario(format!("overrides: {e}")))?;
    map.into_iter()
        .map(|(k, v)| {
            let t: toml::Value = serde_json::from_value(v.clone())
                .map_err(|e| errors::scenario(format!("overrides[{k:?}] = {v}: {e}")))?;
            Ok((k, t))
        })
        .collect()
}

/// `cdsim.SimBatch`'s native side: `n` runs of a scenario, each tick a command per run.
#[pyclass(unsendable, module = "cdsim._native")]
pub struct Batch {
    cells: Cells,
    effort_limits: CellVector,
}

#[pymethods]
impl Batch {
    #[new]
    #[pyo3(signature = (path, n, plant="physics", overrides=None, threads=None, record=None))]
    fn new(
        path: &str,
        n: usize,
        plant: &str,
        overrides: Option<&str>,
        threads: Option<usize>,
        record: Option<PathBuf>,
    ) -> PyResult<Self> {
        let base = load(path, overrides)?;
        Ok(Self {
            effort_limits: effort_limits(&base),
            cells: Cells::new(base, n, plant_kind(plant)?, false, threads, record)?,
        })
    }

    #[getter]
    fn n(&self) -> usize {
        self.cells.len()
    }

    #[getter]
    fn threads(&self) -> usize {
        self.cells.threads()
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.cells.base.spec().controller.cds.dt()
    }

    #[getter]
    fn duration(&self) -> f64 {
        self.cells.base.spec().task.duration
    }

    /// Starts runs `index` (all when `None`) again, each with its `overrides` (JSON or `None`);
    /// every run's observation, packed run after run.
    #[pyo3(signature = (index=None, overrides=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        index: Option<Vec<usize>>,
        overrides: Option<Vec<Option<String>>>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let index = index.unwrap_or_else(|| (0..self.cells.len()).collect());
        let overrides = overrides.unwrap_or_else(|| vec![None; index.len()]);
        if overrides.len() != index.len() {
            return Err(errors::command(format!(
                "overrides: {} entries for {} runs",
                overrides.len(),
                index.len()
            )));
        }
        let edits = overrides
            .iter()
            .map(|o| edits(o.as_deref()))
            .collect::<PyResult<Vec<_>>>()?;
        self.cells.reset(py, &index, edits)?;
        Ok(packed_obs(py, &self.cells.obs))
    }

    /// One tick of every run in `active` (all when `None`) with its command (`n` packed
    /// commands, run after run); every run's observation and each run's status (0 going, 1 at
    /// its duration, 2 stopped early, 3 not stepped: it had ended or is not active).
    #[pyo3(signature = (commands, active=None, ticks=1))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        commands: &[u8],
        active: Option<Vec<bool>>,
        ticks: u32,
    ) -> PyResult<(Bound<'py, PyBytes>, Vec<u8>)> {
        let n = self.cells.len();
        let v = floats(commands, "commands", n * CMD_LEN).map_err(errors::command)?;
        for (i, chunk) in v.chunks_exact(CMD_LEN).enumerate() {
            if active
                .as_ref()
                .is_some_and(|a| !a.get(i).copied().unwrap_or(true))
            {
                continue;
            }
            let Some(cell) = self.cells.cells[i].as_mut() else {
                continue;
            };
            let c = unpack_command(chunk);
            c.check(&self.effort_limits)
                .map_err(|e| errors::command(format!("run {i}: {e}")))?;
            if let Ok(mut d) = cell.drive.lock() {
                *d = Drive::Hold(Some(c));
            }
        }
        let status = self.cells.step(py, active.as_deref(), ticks, false)?;
        Ok((
            packed_obs(py, &self.cells.obs),
            status.into_iter().map(Status::code).collect(),
        ))
    }

    /// Run `i`'s summary, as JSON, once it has ended.
    fn summary(&self, i: usize) -> PyResult<String> {
        self.cells.summary_json(i)
    }

    /// Ends every run that is going at this tick, keeping its summary.
    fn close(&mut self) {
        self.cells.close();
    }
}

/// Values packed into one `bytes` (one copy, no per-run object).
pub fn packed_obs<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyBytes> {
    PyBytes::new_with(py, values.len() * 8, |buf| {
        for (dst, v) in buf.chunks_exact_mut(8).zip(values) {
            dst.copy_from_slice(&v.to_ne_bytes());
        }
        Ok(())
    })
    .unwrap_or_else(|_| PyBytes::new(py, &[]))
}
