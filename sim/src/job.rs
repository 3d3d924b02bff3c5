//! `cdsim run` as a library call: a scenario through the loop on a plant, with the recorder and
//! the progress bar as observers, to a summary (and its file) and a recording.

use std::path::{Path, PathBuf};

use cdsim_controller::controller::Mode;

use crate::cost::RunCost;
use crate::error::{Error, Result};
use crate::interrupt::Interrupt;
use crate::observer::Observer;
use crate::plants::{self, PlantKind};
use crate::progress::Progress;
use crate::record::{Recorder, RecorderOptions};
use crate::run::Run;
use crate::scenario::Scenario;
use crate::summary::Summary;

/// What `cdsim run` was asked for.
#[derive(Clone, Debug)]
pub struct RunJob {
    pub plant: PlantKind,
    /// Overrides `controller.mode`.
    pub mode: Option<Mode>,
    /// Where the summary JSON goes.
    pub summary: Option<PathBuf>,
    /// Where the recording goes (`None`: no recording).
    pub recording: Option<PathBuf>,
    pub recorder: RecorderOptions,
    /// Show a progress bar.
    pub progress: bool,
    /// Stop at the next tick on SIGINT/SIGTERM (the handlers are installed for the process).
    pub interruptible: bool,
    /// Refuse a run estimated above this many minutes of compute ([`crate::cost`]).
    pub max_minutes: f64,
}

impl RunJob {
    /// The default recording path: next to the summary, else `out/<name>.rrd`.
    pub fn default_recording(summary: Option<&PathBuf>, scenario: &Scenario) -> PathBuf {
        match summary {
            Some(s) => s.with_extension("rrd"),
            None => PathBuf::from("out").join(format!("{}.rrd", scenario.spec.name)),
        }
    }

    /// Refuses, before anything runs, output paths that collide with each other or with an
    /// input (the scenario, its URDF), and a summary path that cannot be written.
    pub fn check_outputs(&self, scenario: &Scenario) -> Result<()> {
        let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => std::path::absolute(a).ok() == std::path::absolute(b).ok(),
        };
        let inputs = [scenario.path.clone(), scenario.urdf_path()];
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

    /// Runs `scenario`. The recording is created (and so its path checked) before the run; the
    /// summary is written and the recording closed whether or not the run stopped early. An error
    /// here is one that prevented a summary; a run that stopped early reports it in
    /// `Summary::error`.
    pub fn execute(&self, scenario: &Scenario) -> Result<Summary> {
        self.check_outputs(scenario)?;
        RunCost::of(scenario, self.plant).check(scenario, self.max_minutes)?;
        let mut run = Run::new(scenario, self.mode)?;
        let mut recorder = match &self.recording {
            None => None,
            Some(p) => Some(Recorder::create(
                p,
                scenario,
                run.controller.config().rate_hz,
                run.k_desired,
                self.recorder,
            )?),
        };
        let mut plant = plants::build(self.plant, &run)?;
        let mut progress = self.progress.then(|| Progress::new(run.steps));
        let mut interrupt = if self.interruptible {
            Some(Interrupt::install()?)
        } else {
            None
        };
        let mut observers: Vec<&mut dyn Observer> = Vec::new();
        if let Some(i) = interrupt.as_mut() {
            observers.push(i);
        }
        if let Some(p) = progress.as_mut() {
            observers.push(p);
        }
        if let Some(r) = recorder.as_mut() {
            observers.push(r);
        }
        let summary = run.execute(plant.as_mut(), &mut observers);
        if let Some(p) = &progress {
            p.finish();
        }
        let closed = recorder.map(|r| r.finish(&summary, &run.final_state()));
        if let Some(p) = &self.summary {
            summary.write(p)?;
        }
        closed.transpose()?;
        Ok(summary)
    }
}
