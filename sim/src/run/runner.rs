//! The one way to run a scenario: [`RunJob`] builds the plant, the controller (the paper's unless
//! another is given), the recorder, the progress bar and the signal watch, applies the cost
//! limit once, runs the loop and writes the summary. `cdsim run`, the baseline commands,
//! `compare`, sweep cases, `converge` and `probe-stiffness` all go through it.
//!
//! ```no_run
//! use cdsim::run::{PlantKind, RunJob};
//! let scenario = cdsim::Scenario::load("assets/scenarios/hole_z.toml")?;
//! let summary = RunJob::new(PlantKind::Physics)
//!     .recording("out/hole_z.rrd")
//!     .execute(&scenario)?;
//! assert!(summary.stop.completed());
//! # Ok::<(), cdsim::Error>(())
//! ```

use std::path::{Path, PathBuf};

use cdsim_controller::controller::Mode;
use cdsim_controller::interface::Controller;

use crate::error::{Error, Result};
use crate::interface::observer::{Observer, Tick, TickOutput};
use crate::interface::plant::Plant;
pub use crate::interface::plant::PlantKind;
use crate::interface::plant::Sample;
use crate::interface::stop::{Signal, Stop};
use crate::metrics::summary::Summary;
use crate::physics::PhysicsPlant;
use crate::record::{Recorder, RecorderOptions};
use crate::run::closed_loop::{LoopState, Run};
use crate::run::controllers::Registry;
use crate::run::cost::{DEFAULT_MAX_MINUTES, RunCost};
use crate::run::interrupt::Interrupt;
use crate::run::kinematic::KinematicPlant;
use crate::run::paper::PaperController;
use crate::run::progress::Progress;
use crate::scenario::loaded::Scenario;

/// A run to make: the plant, the controller, what to write and watch. Build it with the
/// methods below (or a struct literal with `..Default::default()`), then [`RunJob::execute`].
pub struct RunJob<'a> {
    pub plant: PlantKind,
    /// The plant itself, built by the caller ([`Self::with_plant`]); `None`: one of `plant`'s
    /// kind at the scenario's start.
    pub plant_object: Option<Box<dyn Plant + 'a>>,
    /// The paper's controller's mode (default: the scenario's); every controller starts from the
    /// start stiffness of this mode.
    pub mode: Option<Mode>,
    /// A controller object to run instead of the scenario's `controller.kind`.
    pub controller: Option<Box<dyn Controller + Send + 'a>>,
    /// The controller kinds the scenario's `controller.kind` is looked up in (default: the
    /// built-in ones).
    pub registry: Option<&'a Registry>,
    /// Run this many control ticks instead of `task.duration`'s.
    pub steps: Option<u64>,
    /// Where the summary JSON goes.
    pub summary: Option<PathBuf>,
    /// Where the recording goes (`None`: no recording).
    pub recording: Option<PathBuf>,
    pub recorder: RecorderOptions,
    /// Show a progress bar.
    pub progress: bool,
    /// Stop at the next tick on SIGINT/SIGTERM: the handlers are installed for the process, or
    /// this watch (a sweep's, shared by its cases) is used.
    pub interrupt: Option<Interrupt>,
    /// Install the signal handlers (when `interrupt` is not given).
    pub interruptible: bool,
    /// Refuse a run estimated above this many minutes of compute ([`crate::run::cost`]).
    pub max_minutes: f64,
    /// More observers, after the metrics, in order.
    pub observers: Vec<&'a mut (dyn Observer + Send)>,
}

impl Default for RunJob<'_> {
    fn default() -> Self {
        Self {
            plant: PlantKind::Physics,
            plant_object: None,
            mode: None,
            controller: None,
            registry: None,
            steps: None,
            summary: None,
            recording: None,
            recorder: RecorderOptions::default(),
            progress: false,
            interrupt: None,
            interruptible: false,
            max_minutes: DEFAULT_MAX_MINUTES,
            observers: Vec::new(),
        }
    }
}

impl<'a> RunJob<'a> {
    /// A run on `plant` of the paper's controller in the scenario's mode, nothing written.
    pub fn new(plant: PlantKind) -> Self {
        Self {
            plant,
            ..Default::default()
        }
    }

    /// The paper's controller in `mode`.
    pub fn mode(mut self, mode: Mode) -> Self {
        self.mode = Some(mode);
        self
    }

    /// `controller` instead of the paper's.
    pub fn controller(mut self, controller: impl Controller + Send + 'a) -> Self {
        self.controller = Some(Box::new(controller));
        self
    }

    /// `plant`, already at its start (its [`Plant::sample`]), instead of one the job builds.
    pub fn with_plant(mut self, plant: Box<dyn Plant + 'a>) -> Self {
        self.plant = plant.kind();
        self.plant_object = Some(plant);
        self
    }

    /// Looks the scenario's `controller.kind` up in `registry`.
    pub fn registry(mut self, registry: &'a Registry) -> Self {
        self.registry = Some(registry);
        self
    }

    /// Runs `steps` control ticks.
    pub fn steps(mut self, steps: u64) -> Self {
        self.steps = Some(steps);
        self
    }

    /// Writes the summary to `path`.
    pub fn summary(mut self, path: impl Into<PathBuf>) -> Self {
        self.summary = Some(path.into());
        self
    }

    /// Records to `path`.
    pub fn recording(mut self, path: impl Into<PathBuf>) -> Self {
        self.recording = Some(path.into());
        self
    }

    /// The recorder's options.
    pub fn recorder(mut self, opts: RecorderOptions) -> Self {
        self.recorder = opts;
        self
    }

    /// Shows a progress bar.
    pub fn progress(mut self, on: bool) -> Self {
        self.progress = on;
        self
    }

    /// Stops at the next tick on SIGINT/SIGTERM (installs the handlers).
    pub fn interruptible(mut self, on: bool) -> Self {
        self.interruptible = on;
        self
    }

    /// Stops at the next tick once `watch` saw a signal.
    pub fn interrupt(mut self, watch: Interrupt) -> Self {
        self.interrupt = Some(watch);
        self
    }

    /// The cost limit (minutes; `f64::INFINITY`: none).
    pub fn max_minutes(mut self, minutes: f64) -> Self {
        self.max_minutes = minutes;
        self
    }

    /// One more observer.
    pub fn observer(mut self, o: &'a mut (dyn Observer + Send)) -> Self {
        self.observers.push(o);
        self
    }

    /// The default recording path: next to the summary, else `out/<name>.rrd`.
    pub fn default_recording(summary: Option<&PathBuf>, scenario: &Scenario) -> PathBuf {
        match summary {
            Some(s) => s.with_extension("rrd"),
            None => PathBuf::from("out").join(format!("{}.rrd", scenario.spec().name)),
        }
    }

    /// Refuses, before anything runs, output paths that collide with each other or with an
    /// input (the scenario, its URDF), and a summary path that cannot be written.
    pub fn check_outputs(&self, scenario: &Scenario) -> Result<()> {
        let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => std::path::absolute(a).ok() == std::path::absolute(b).ok(),
        };
        let mut inputs = vec![scenario.path.clone()];
        inputs.extend(scenario.urdf_paths());
        let outputs: Vec<(&str, &PathBuf)> =
            [("--summary", &self.summary), ("--out", &self.recording)]
                .into_iter()
                .filter_map(|(flag, p)| p.as_ref().map(|p| (flag, p)))
                .collect();
        let refuse = |message: String| Error::Request {
            path: scenario.path.clone(),
            message,
        };
        for (flag, out) in &outputs {
            if let Some(input) = inputs.iter().find(|i| same(out, i)) {
                return Err(refuse(format!(
                    "{flag} {} would overwrite the input {}",
                    out.display(),
                    input.display()
                )));
            }
        }
        if let [(f1, a), (f2, b)] = outputs[..]
            && same(a, b)
        {
            return Err(refuse(format!(
                "{f1} and {f2} are the same file ({})",
                a.display()
            )));
        }
        if let Some(p) = &self.summary {
            let io = |cause| Error::Io {
                path: p.clone(),
                what: "cannot write the summary",
                cause,
            };
            if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(io)?;
            }
            let existed = p.exists();
            std::fs::OpenOptions::new()
                .append(true)
                .create(true)
                .open(p)
                .map_err(io)?;
            if !existed {
                std::fs::remove_file(p).map_err(io)?;
            }
        }
        Ok(())
    }

    /// Runs `scenario`. The outputs and the cost are checked and the recording is created before
    /// the run; the summary is written and the recording closed whether or not the run stopped
    /// early. An error here is one that prevented a summary; a run that stopped early says so in
    /// [`Summary::stop`].
    pub fn execute(self, scenario: &Scenario) -> Result<Summary> {
        let mut running = self.start(scenario)?;
        while running.tick() {}
        running.finish()
    }

    /// The run before its first tick, for a caller that steps it ([`Running::tick`], then
    /// [`Running::finish`]; [`RunJob::execute`] is the three in a row).
    pub fn start(self, scenario: &Scenario) -> Result<Running<'a>> {
        self.check_outputs(scenario)?;
        let mut run = Run::new(scenario, self.mode)?;
        if let Some(steps) = self.steps {
            run.steps = steps;
        }
        RunCost::of(scenario, self.plant)
            .for_steps(run.steps)
            .check(scenario, self.max_minutes)?;
        let builtin;
        let registry = match self.registry {
            Some(r) => r,
            None => {
                builtin = Registry::builtin();
                &builtin
            }
        };
        let controller: Box<dyn Controller + Send + 'a> = match self.controller {
            Some(c) => {
                run.mode = None;
                run.controller_parameters = serde_json::Value::Null;
                c
            }
            None => {
                let spec = &scenario.spec().controller;
                if spec.kind != PaperController::NAME {
                    run.mode = None;
                    let table = spec.params.get(&spec.kind).cloned().unwrap_or_default();
                    run.controller_parameters = serde_json::to_value(table).map_err(|e| {
                        Error::serialise(&scenario.path, "the controller's parameters", e)
                    })?;
                }
                registry.build(scenario, self.mode)?
            }
        };
        let recorder = match &self.recording {
            None => None,
            Some(p) => Some(Recorder::create(
                p,
                scenario,
                scenario.spec().controller.cds.rate_hz,
                run.k_desired,
                self.recorder,
            )?),
        };
        let plant = match self.plant_object {
            Some(p) => p,
            None => build_plant(self.plant, &run)?,
        };
        let progress = self.progress.then(|| Progress::new(run.steps));
        let interrupt = match self.interrupt {
            Some(i) => Some(i),
            None if self.interruptible => Some(Interrupt::install()?),
            None => None,
        };
        let state = run.start(plant.as_ref(), controller.as_ref());
        Ok(Running {
            run,
            plant,
            controller,
            watchers: Watchers {
                interrupt,
                progress,
                recorder,
                extra: self.observers,
            },
            summary: self.summary,
            state,
        })
    }
}

/// A run that has started ([`RunJob::start`]): its plant, controller, recorder and loop. It is
/// `Send`: a batch of runs is stepped on a thread pool, each run on one thread at a time.
pub struct Running<'a> {
    run: Run,
    plant: Box<dyn Plant + 'a>,
    controller: Box<dyn Controller + Send + 'a>,
    watchers: Watchers<'a>,
    summary: Option<PathBuf>,
    state: LoopState,
}

/// The job's observers in their order — the signal watch, the progress bar, the recorder, the
/// caller's — as one observer, so a tick hands the loop a one-element slice (no allocation).
struct Watchers<'a> {
    interrupt: Option<Interrupt>,
    progress: Option<Progress>,
    recorder: Option<Recorder>,
    extra: Vec<&'a mut (dyn Observer + Send)>,
}

impl Observer for Watchers<'_> {
    fn observe(&mut self, tick: &Tick<'_>, out: &TickOutput, sample: &Sample) -> Result<()> {
        if let Some(i) = self.interrupt.as_mut() {
            i.observe(tick, out, sample)?;
        }
        if let Some(p) = self.progress.as_mut() {
            p.observe(tick, out, sample)?;
        }
        if let Some(r) = self.recorder.as_mut() {
            r.observe(tick, out, sample)?;
        }
        for o in self.extra.iter_mut() {
            o.observe(tick, out, sample)?;
        }
        Ok(())
    }
}

impl<'a> Running<'a> {
    /// One tick (the signal watch, the progress bar, the recorder and the job's observers see
    /// it, in that order); false once the run has ended.
    pub fn tick(&mut self) -> bool {
        self.run.tick(
            &mut self.state,
            self.plant.as_mut(),
            self.controller.as_mut(),
            &mut [&mut self.watchers],
        )
    }

    /// The run's fixed inputs.
    pub fn run(&self) -> &Run {
        &self.run
    }

    /// The loop: its last sample, tip, events, ticks done.
    pub fn state(&self) -> &LoopState {
        &self.state
    }

    /// The controller (e.g. to hand it the next command).
    pub fn controller_mut(&mut self) -> &mut (dyn Controller + Send + 'a) {
        self.controller.as_mut()
    }

    /// The simulated time the run has reached (s).
    pub fn t(&self) -> f64 {
        self.state.step() as f64 * self.run.dt()
    }

    /// Ends the run now as `signal` would (a run that has ended keeps how it ended).
    pub fn interrupt(&mut self, signal: Signal) {
        let t = self.t();
        self.state.end(Stop::Interrupted { t, signal });
    }

    /// Ends the run now at the caller's word ([`Stop::Closed`]) and gives its summary; a run
    /// that has ended keeps how it ended.
    pub fn close(mut self) -> Result<Summary> {
        let t = self.t();
        self.state.end(Stop::Closed { t });
        self.finish()
    }

    /// The summary (written where the job said), the recording closed.
    pub fn finish(self) -> Result<Summary> {
        let summary = self.run.finish(self.state, self.plant.as_ref());
        if let Some(p) = &self.watchers.progress {
            p.finish();
        }
        let closed = self.watchers.recorder.map(|r| r.finish(&summary));
        if let Some(p) = &self.summary {
            summary.write(p)?;
        }
        closed.transpose()?;
        Ok(summary)
    }
}

/// Whether the physics takes `q0` as the start of `scenario`: the error names the two bodies
/// that overlap (`cdsim place` tries its candidates with it).
pub fn check_start(scenario: &Scenario, q0: &cdsim_controller::CellVector) -> Result<()> {
    PhysicsPlant::new(scenario, &scenario.cell(), q0).map(drop)
}

/// The plant of `kind` at the run's start configuration.
pub fn build_plant(kind: PlantKind, run: &Run) -> Result<Box<dyn Plant>> {
    Ok(match kind {
        PlantKind::Kinematic => Box::new(KinematicPlant::new(run.cell.clone(), run.q0)),
        PlantKind::Physics => Box::new(PhysicsPlant::new(&run.scenario, &run.cell, &run.q0)?),
        PlantKind::External => {
            return Err(Error::Plant(
                "an external plant is the caller's to build (RunJob::with_plant)".into(),
            ));
        }
    })
}

/// Runs `job` on `scenario` and refuses a run that did not complete (for studies whose numbers
/// mean nothing for a partial run: baselines, converge, probes), naming what stopped it.
pub fn completed(job: RunJob<'_>, scenario: &Scenario, what: &str) -> Result<Summary> {
    let s = job.execute(scenario)?;
    if s.stop.completed() {
        Ok(s)
    } else {
        Err(Error::Request {
            path: scenario.path.clone(),
            message: format!("the {what} run stopped early: {}", s.stop),
        })
    }
}

#[cfg(test)]
mod tests {
    /// A batch of environments moves started runs between a pool's threads.
    #[test]
    fn a_started_run_is_send() {
        fn send<T: Send>() {}
        send::<crate::run::runner::Running<'static>>();
    }
}
