//! `cdsim._native`: the Rust side of the Python package. The same `RunJob`, plant, paper's
//! controller, metrics and recorder as the CLI; nothing here computes physics or a metric.
//!
//! Arrays cross the boundary as packed native-endian `f64` buffers (`bytes`): an observation of
//! [`OBS_LEN`] values laid out as [`OBS_LAYOUT`] says, a command of [`CMD_LEN`] values
//! ([`CMD_LAYOUT`]). The Python layer (`python/cdsim/__init__.py`) turns them into NumPy arrays
//! and back; it checks shapes, this side checks values ([`JointCommand::check`]).
//!
//! A run is stepped on the calling thread ([`RunJob::start`], one [`Running::tick`] at a time),
//! the GIL released for each tick; Python's signals are looked at between ticks, so Ctrl-C raises
//! `KeyboardInterrupt` and ends the run at that tick as SIGINT ends `cdsim run`: the recording is
//! closed and the summary kept.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use cdsim::Scenario;
use cdsim::error::Signal;
use cdsim::run::closed_loop::LoopState;
use cdsim::run::events::EventKind;
use cdsim::run::runner::Running;
use cdsim::run::{PlantKind, RunJob, Summary};
use cdsim::scenario::scene::{Hole, TipState};
use cdsim_controller::controller::{Diagnostics as CdsDiagnostics, Mode};
use cdsim_controller::interface::{Controller, JointCommand, Measurement};
use cdsim_controller::{CellVector, Matrix6, Vector6};
use nalgebra::{Isometry3, Vector3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// Ticks run between two looks at Python's signals in [`run`] (about 20 ms of physics).
const TICKS_PER_CHECK: u32 = 64;

/// The observation's fields: name, offset, length.
const OBS_LAYOUT: [(&str, usize, usize); 14] = [
    ("t", 0, 1),
    ("q", 1, 14),
    ("qdot", 15, 14),
    ("T_world_obj", 29, 16),
    ("T_world_tool", 45, 16),
    ("wrench", 61, 6),
    ("depth", 67, 1),
    ("lateral", 68, 1),
    ("tilt", 69, 1),
    ("force_axial", 70, 1),
    ("force_lateral", 71, 1),
    ("in_contact", 72, 1),
    ("inserted", 73, 1),
    ("jammed", 74, 1),
];
/// Values in an observation.
const OBS_LEN: usize = 75;

/// The command's fields: name, offset, length (`has_damping` 1 when `damping` is given).
const CMD_LAYOUT: [(&str, usize, usize); 6] = [
    ("q_cmd", 0, 14),
    ("qdot_cmd", 14, 14),
    ("k_joint", 28, 14),
    ("tau_ff", 42, 14),
    ("has_damping", 56, 1),
    ("damping", 57, 14),
];
/// Values in a command.
const CMD_LEN: usize = 71;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn runtime_error(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// The scenario at `path` with `overrides` (a JSON object of dotted path → value, as sweep files
/// write them), every field checked: the CLI's messages.
fn load(path: &str, overrides: Option<&str>) -> PyResult<Scenario> {
    let s = Scenario::load(path).map_err(value_error)?;
    let Some(json) = overrides else {
        return Ok(s);
    };
    let map: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(json).map_err(|e| value_error(format!("overrides: {e}")))?;
    let mut edits = Vec::new();
    for (k, v) in map {
        let v: toml::Value = serde_json::from_value(v.clone())
            .map_err(|e| value_error(format!("overrides[{k:?}] = {v}: {e}")))?;
        edits.push((k, v));
    }
    s.with(&edits).map_err(value_error)
}

fn plant_kind(plant: &str) -> PyResult<PlantKind> {
    match plant {
        "physics" => Ok(PlantKind::Physics),
        "kinematic" => Ok(PlantKind::Kinematic),
        other => Err(value_error(format!(
            "plant {other:?}: \"physics\" or \"kinematic\""
        ))),
    }
}

fn floats(bytes: &[u8], what: &str, len: usize) -> PyResult<Vec<f64>> {
    if bytes.len() != 8 * len {
        return Err(value_error(format!(
            "{what}: {} bytes, expected {len} float64",
            bytes.len()
        )));
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_ne_bytes(c.try_into().unwrap_or([0; 8])))
        .collect())
}

fn packed(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_ne_bytes()).collect()
}

/// A command from its packed form, checked against the URDF's effort limits.
fn command(bytes: &[u8], effort_limits: &CellVector) -> PyResult<JointCommand> {
    let v = floats(bytes, "command", CMD_LEN)?;
    let at = |o: usize| CellVector::from_column_slice(&v[o..o + 14]);
    let c = JointCommand {
        q_cmd: at(0),
        qdot_cmd: at(14),
        k_joint: at(28),
        tau_ff: at(42),
        damping_ratio: (v[56] != 0.0).then(|| at(57)),
    };
    c.check(effort_limits).map_err(value_error)?;
    Ok(c)
}

fn pack_command(c: &JointCommand) -> Vec<f64> {
    let mut v = Vec::with_capacity(CMD_LEN);
    v.extend(c.q_cmd.iter());
    v.extend(c.qdot_cmd.iter());
    v.extend(c.k_joint.iter());
    v.extend(c.tau_ff.iter());
    v.push(f64::from(u8::from(c.damping_ratio.is_some())));
    v.extend(c.damping_ratio.unwrap_or_else(CellVector::zeros).iter());
    v
}

/// A measurement from an observation (what a controller reads of it).
fn measurement(bytes: &[u8]) -> PyResult<Measurement> {
    let v = floats(bytes, "obs", OBS_LEN)?;
    let wrench = Vector6::from_column_slice(&v[61..67]);
    Ok(Measurement {
        t: v[0],
        q: CellVector::from_column_slice(&v[1..15]),
        qdot: CellVector::from_column_slice(&v[15..29]),
        wrench: wrench.iter().all(|x| x.is_finite()).then_some(wrench),
    })
}

fn row_major(t: &Isometry3<f64>) -> impl Iterator<Item = f64> {
    let m = t.to_homogeneous();
    (0..16).map(move |k| m[(k / 4, k % 4)])
}

/// Builds observations from the loop's last sample: the measurement a controller reads (t, q, q̇,
/// wrench), the measured poses, where the tip is against the hole, the contact force split
/// along and across the hole, and the run's events so far.
struct Observer {
    hole: Hole,
    dt: f64,
    inserted: bool,
    jammed: bool,
}

impl Observer {
    fn new(scenario: &Scenario) -> Self {
        Self {
            hole: scenario.hole(),
            dt: scenario.spec().controller.cds.dt(),
            inserted: false,
            jammed: false,
        }
    }

    /// Takes in the events of the tick just run.
    fn saw(&mut self, state: &LoopState) {
        for e in state.events() {
            match e.kind {
                EventKind::InsertionComplete { .. } => self.inserted = true,
                EventKind::Jam { .. } => self.jammed = true,
                EventKind::FirstContact => {}
            }
        }
    }

    /// The observation after the ticks done (before the first, the start), at the time the next
    /// tick's controller reads it.
    fn at(&self, state: &LoopState) -> Vec<f64> {
        let sample = state.measured();
        let t = state.step() as f64 * self.dt;
        let m = sample.measurement(t);
        let tip = state.tip().unwrap_or_else(|| {
            TipState::of(
                &(sample.t_world_obj * self.hole.t_obj_hole),
                &sample.t_world_tool,
                self.hole.axis_index,
            )
        });
        let split = sample
            .contact
            .as_ref()
            .map(|c| self.hole.split(&c.wrench.force_world, &sample.t_world_obj));
        let in_contact = sample.contact.as_ref().is_some_and(|c| c.in_contact());
        let mut v = Vec::with_capacity(OBS_LEN);
        v.push(t);
        v.extend(m.q.iter());
        v.extend(m.qdot.iter());
        v.extend(row_major(&sample.t_world_obj));
        v.extend(row_major(&sample.t_world_tool));
        v.extend(m.wrench.unwrap_or(Vector6::repeat(f64::NAN)).iter());
        v.extend([
            tip.depth,
            tip.lateral,
            tip.tilt,
            split.map_or(0.0, |s| s.axial),
            split.map_or(0.0, |s| s.lateral),
        ]);
        v.extend([in_contact, self.inserted, self.jammed].map(|b| f64::from(u8::from(b))));
        debug_assert_eq!(v.len(), OBS_LEN);
        v
    }
}

/// The paper controller's diagnostics of one tick, passed back with its command so that the run
/// reports them (as the paper's controller run by the CLI does).
#[pyclass(frozen, from_py_object, module = "cdsim._native")]
#[derive(Clone)]
struct Diagnostics {
    inner: CdsDiagnostics,
    k_cms: [f64; 2],
}

#[pymethods]
impl Diagnostics {
    /// e_K = ‖K_c − K_des‖_F / ‖K_des‖_F.
    #[getter(e_K)]
    fn e_k(&self) -> f64 {
        self.inner.e_k
    }

    /// K_c (Eq. 3), Σ_obj: 36 packed float64, row-major.
    #[getter(K_c)]
    fn k_c<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let v: Vec<f64> = (0..36).map(|k| self.inner.k_c[(k / 6, k % 6)]).collect();
        PyBytes::new(py, &packed(&v))
    }

    /// The two common mode stiffnesses (Eq. 8).
    #[getter]
    fn k_cms(&self) -> [f64; 2] {
        self.k_cms
    }
}

/// `&mut Running` across [`Python::detach`], which asks for `Send`: the closure runs on this
/// same thread, synchronously, so nothing is sent anywhere (the run holds no Python object but
/// the controller callback's `Py<PyAny>`, which is `Send`).
struct Here<'r, 'a>(&'r mut Running<'a>);

// SAFETY: see the type's comment: `detach` runs the closure on the calling thread.
unsafe impl Send for Here<'_, '_> {}

impl Here<'_, '_> {
    fn tick(self) -> bool {
        self.0.tick()
    }
}

/// The next command Python gave (and the diagnostics it came with), shared between a [`Sim`]
/// and its run's controller.
#[derive(Clone, Default)]
struct Slot(Arc<Mutex<Option<Given>>>);

/// A command and the diagnostics it came with.
type Given = (JointCommand, Option<Diagnostics>);

/// The controller of a [`Sim`]: each tick takes the command from the [`Slot`].
struct SlotController {
    slot: Slot,
    diagnostics: Option<Diagnostics>,
}

impl Controller for SlotController {
    fn name(&self) -> &str {
        "python"
    }

    fn tick(&mut self, m: &Measurement) -> cdsim_controller::Result<JointCommand> {
        let next = self.slot.0.lock().ok().and_then(|mut g| g.take());
        let (c, d) = next.ok_or_else(|| cdsim_controller::Error::Invalid {
            field: "controller".into(),
            message: format!("no command was given for t = {:.4} s", m.t),
        })?;
        self.diagnostics = d;
        Ok(c)
    }

    fn diagnostics(&self) -> Option<&CdsDiagnostics> {
        self.diagnostics.as_ref().map(|d| &d.inner)
    }

    fn k_cms(&self) -> Option<[f64; 2]> {
        self.diagnostics.as_ref().map(|d| d.k_cms)
    }
}

/// A Python callable as the controller of [`run`]: `obs bytes → (command bytes, diagnostics)`.
struct Callback {
    f: Py<PyAny>,
    /// The observation of the next tick (the driver writes it before each tick).
    obs: Arc<Mutex<Vec<f64>>>,
    effort_limits: CellVector,
    error: Arc<Mutex<Option<PyErr>>>,
    diagnostics: Option<Diagnostics>,
}

impl Controller for Callback {
    fn name(&self) -> &str {
        "python"
    }

    fn tick(&mut self, _: &Measurement) -> cdsim_controller::Result<JointCommand> {
        let obs = self.obs.lock().map(|o| packed(&o)).unwrap_or_default();
        let result = Python::attach(|py| -> PyResult<(JointCommand, Option<Diagnostics>)> {
            let out = self.f.call1(py, (PyBytes::new(py, &obs),))?;
            let (bytes, d): (Vec<u8>, Option<Diagnostics>) = out.extract(py)?;
            Ok((command(&bytes, &self.effort_limits)?, d))
        });
        match result {
            Ok((c, d)) => {
                self.diagnostics = d;
                Ok(c)
            }
            Err(e) => {
                let message = e.to_string();
                if let Ok(mut slot) = self.error.lock() {
                    *slot = Some(e);
                }
                Err(cdsim_controller::Error::Invalid {
                    field: "controller".into(),
                    message: format!("the Python controller raised {message}"),
                })
            }
        }
    }

    fn diagnostics(&self) -> Option<&CdsDiagnostics> {
        self.diagnostics.as_ref().map(|d| &d.inner)
    }

    fn k_cms(&self) -> Option<[f64; 2]> {
        self.diagnostics.as_ref().map(|d| d.k_cms)
    }
}

fn summary_json(s: &Summary) -> PyResult<String> {
    serde_json::to_string(s).map_err(runtime_error)
}

fn effort_limits(scenario: &Scenario) -> CellVector {
    scenario.cell().effort_limits()
}

fn job(plant: PlantKind, record: Option<PathBuf>, summary: Option<PathBuf>) -> RunJob<'static> {
    let mut job = RunJob::new(plant);
    if let Some(p) = record {
        job = job.recording(p);
    }
    if let Some(p) = summary {
        job = job.summary(p);
    }
    job
}

/// `cdsim run`: the scenario at `path` with `overrides` (JSON), the scenario's own controller or
/// `controller` (a callable `obs bytes → (command bytes, diagnostics or None)`), a recording at
/// `record`; returns the summary as JSON. A controller that raises ends the run; its exception
/// is raised with the summary JSON as its `summary` attribute. Ctrl-C ends the run at that tick
/// and raises `KeyboardInterrupt`, likewise with the summary.
#[pyfunction]
#[pyo3(signature = (path, overrides=None, controller=None, record=None, plant="physics", summary=None))]
fn run(
    py: Python<'_>,
    path: &str,
    overrides: Option<&str>,
    controller: Option<Py<PyAny>>,
    record: Option<PathBuf>,
    plant: &str,
    summary: Option<PathBuf>,
) -> PyResult<String> {
    let scenario = load(path, overrides)?;
    let mut job = job(plant_kind(plant)?, record, summary);
    let error: Arc<Mutex<Option<PyErr>>> = Arc::new(Mutex::new(None));
    let next_obs = Arc::new(Mutex::new(Vec::new()));
    let callback = controller.is_some();
    if let Some(f) = controller {
        job.controller = Some(Box::new(Callback {
            f,
            obs: Arc::clone(&next_obs),
            effort_limits: effort_limits(&scenario),
            error: Arc::clone(&error),
            diagnostics: None,
        }));
    }
    let mut running = job.start(&scenario).map_err(value_error)?;
    let mut observer = Observer::new(&scenario);
    let mut interrupted = None;
    'run: loop {
        for _ in 0..TICKS_PER_CHECK {
            if callback && let Ok(mut o) = next_obs.lock() {
                *o = observer.at(running.state());
            }
            let here = Here(&mut running);
            if !py.detach(move || here.tick()) {
                break 'run;
            }
            if callback {
                observer.saw(running.state());
            }
        }
        if let Err(e) = py.check_signals() {
            running.stop(cdsim::Error::Interrupted {
                signal: Signal::Int,
            });
            interrupted = Some(e);
            break;
        }
    }
    let s = running.finish().map_err(value_error)?;
    let json = summary_json(&s)?;
    let raised = error.lock().ok().and_then(|mut e| e.take()).or(interrupted);
    if let Some(e) = raised {
        let _ = e.value(py).setattr("summary", json);
        return Err(e);
    }
    Ok(json)
}

/// One run stepped from Python, a control tick at a time.
#[pyclass(unsendable, module = "cdsim._native")]
struct Sim {
    scenario: Scenario,
    plant: PlantKind,
    record: Option<PathBuf>,
    effort_limits: CellVector,
    running: Option<Running<'static>>,
    slot: Slot,
    observer: Observer,
    /// The run ended (done, stopped early, or closed): its summary.
    summary: Option<Summary>,
    /// Why the last run has no summary.
    error: Option<String>,
    ended: bool,
}

#[pymethods]
impl Sim {
    #[new]
    #[pyo3(signature = (path, plant="physics", overrides=None, record=None))]
    fn new(
        path: &str,
        plant: &str,
        overrides: Option<&str>,
        record: Option<PathBuf>,
    ) -> PyResult<Self> {
        let scenario = load(path, overrides)?;
        Ok(Self {
            effort_limits: effort_limits(&scenario),
            plant: plant_kind(plant)?,
            observer: Observer::new(&scenario),
            scenario,
            record,
            running: None,
            slot: Slot::default(),
            summary: None,
            error: None,
            ended: false,
        })
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.scenario.spec().controller.cds.dt()
    }

    /// Control ticks in the scenario's duration.
    #[getter]
    fn steps(&self) -> u64 {
        (self.scenario.spec().task.duration / self.dt()).round() as u64
    }

    /// The scenario's duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.scenario.spec().task.duration
    }

    /// The index in Σ_obj of the hole's axis (0, 1, 2 for x, y, z); the hole opens along +axis.
    #[getter]
    fn hole_axis(&self) -> usize {
        self.scenario.hole().axis_index
    }

    /// The hole's depth (m).
    #[getter]
    fn hole_depth(&self) -> f64 {
        self.scenario.hole().depth
    }

    /// Starts the run again from the scenario's start; the first observation.
    fn reset<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        self.close();
        self.summary = None;
        self.error = None;
        self.ended = false;
        self.slot = Slot::default();
        self.observer = Observer::new(&self.scenario);
        let mut job = job(self.plant, self.record.clone(), None);
        job.controller = Some(Box::new(SlotController {
            slot: self.slot.clone(),
            diagnostics: None,
        }));
        let running = job.start(&self.scenario).map_err(value_error)?;
        let obs = self.observer.at(running.state());
        self.running = Some(running);
        Ok(PyBytes::new(py, &packed(&obs)))
    }

    /// One control tick of `command` (packed); the next observation and whether the run is
    /// done.
    #[pyo3(signature = (command, diagnostics=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        command: &[u8],
        diagnostics: Option<Diagnostics>,
    ) -> PyResult<(Bound<'py, PyBytes>, bool)> {
        if self.ended {
            return Err(runtime_error(
                "the run has ended (obs[\"done\"] was true, or it stopped or was closed): \
                 reset() starts it again",
            ));
        }
        let c = self::command(command, &self.effort_limits)?;
        let Some(running) = self.running.as_mut() else {
            return Err(runtime_error("call reset() before step()"));
        };
        if let Ok(mut g) = self.slot.0.lock() {
            *g = Some((c, diagnostics));
        }
        let here = Here(running);
        let going = py.detach(move || here.tick());
        self.observer.saw(running.state());
        let obs = self.observer.at(running.state());
        if going {
            return Ok((PyBytes::new(py, &packed(&obs)), false));
        }
        self.finish();
        match &self.summary {
            Some(s) if s.stop.completed() => Ok((PyBytes::new(py, &packed(&obs)), true)),
            _ => Err(runtime_error(format!(
                "the run stopped early: {}; summary() has what it did",
                self.why()
            ))),
        }
    }

    /// The summary of the run that ended, as JSON.
    fn summary(&self) -> PyResult<String> {
        match &self.summary {
            Some(s) => summary_json(s),
            None if self.running.is_some() => Err(runtime_error(
                "the run is still going: step until obs[\"done\"], or close() it",
            )),
            None => Err(runtime_error(match &self.error {
                Some(e) => format!("the run has no summary: {e}"),
                None => "no run has ended yet: reset() starts one".into(),
            })),
        }
    }

    /// Ends the run (if one is going) at this tick, keeping its summary and recording.
    fn close(&mut self) {
        if let Some(r) = self.running.as_mut() {
            r.stop(cdsim::Error::Request {
                path: self.scenario.path.clone(),
                message: "the run was closed from Python".into(),
            });
            self.finish();
        }
    }
}

impl Sim {
    /// Closes the run: its summary (and recording) or why there is none.
    fn finish(&mut self) {
        self.ended = true;
        if let Some(r) = self.running.take() {
            match r.finish() {
                Ok(s) => self.summary = Some(s),
                Err(e) => self.error = Some(e.to_string()),
            }
        }
    }

    fn why(&self) -> String {
        match (&self.summary, &self.error) {
            (Some(s), _) => s.error.clone().unwrap_or_else(|| format!("{:?}", s.stop)),
            (None, Some(e)) => e.clone(),
            (None, None) => "no summary".into(),
        }
    }
}

/// The paper's CDS/CMS controller on a scenario's task, ticked from Python.
#[pyclass(module = "cdsim._native")]
struct PaperController {
    inner: cdsim::run::PaperController,
}

#[pymethods]
impl PaperController {
    #[new]
    #[pyo3(signature = (path, mode=None, overrides=None))]
    fn new(path: &str, mode: Option<&str>, overrides: Option<&str>) -> PyResult<Self> {
        let scenario = load(path, overrides)?;
        let mode = mode
            .map(|m| {
                m.parse::<Mode>()
                    .map_err(|e| value_error(format!("mode {m:?}: {e}")))
            })
            .transpose()?;
        let inner = cdsim::run::PaperController::new(&scenario, mode).map_err(value_error)?;
        Ok(Self { inner })
    }

    /// The mode it runs in.
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode().name()
    }

    /// One tick on the observation (packed): the command (packed) and the diagnostics.
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        obs: &[u8],
    ) -> PyResult<(Bound<'py, PyBytes>, Diagnostics)> {
        let m = measurement(obs)?;
        let c = self.inner.tick(&m).map_err(value_error)?;
        let d = self
            .inner
            .diagnostics()
            .copied()
            .ok_or_else(|| runtime_error("the controller gave no diagnostics"))?;
        let diagnostics = Diagnostics {
            inner: d,
            k_cms: self.inner.k_cms().unwrap_or([f64::NAN; 2]),
        };
        Ok((PyBytes::new(py, &packed(&pack_command(&c))), diagnostics))
    }

    /// K_des in Σ_obj (36 values, row-major), symmetric positive definite.
    fn set_k_desired(&mut self, k: Vec<f64>) -> PyResult<()> {
        if k.len() != 36 {
            return Err(value_error(format!(
                "K_des: {} values, expected 36 (6×6)",
                k.len()
            )));
        }
        self.inner
            .set_k_desired(Matrix6::from_row_slice(&k))
            .map_err(value_error)
    }

    /// The current K_des (36 values, row-major).
    fn k_desired(&self) -> Vec<f64> {
        let k = self.inner.k_desired();
        (0..36).map(|i| k[(i / 6, i % 6)]).collect()
    }

    /// Shifts the tool's target from the trajectory's (Σ_obj, m).
    fn set_target_offset(&mut self, offset: [f64; 3]) -> PyResult<()> {
        if let Some(i) = offset.iter().position(|v| !v.is_finite()) {
            return Err(value_error(format!(
                "target_offset[{i}] = {}: not finite",
                offset[i]
            )));
        }
        self.inner.set_target_offset(Vector3::from(offset));
        Ok(())
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_class::<Sim>()?;
    m.add_class::<PaperController>()?;
    m.add_class::<Diagnostics>()?;
    m.add("OBS_LAYOUT", OBS_LAYOUT.to_vec())?;
    m.add("OBS_LEN", OBS_LEN)?;
    m.add("CMD_LAYOUT", CMD_LAYOUT.to_vec())?;
    m.add("CMD_LEN", CMD_LEN)?;
    m.add("VERSION", cdsim::studies::sweep::binary_version())?;
    Ok(())
}
