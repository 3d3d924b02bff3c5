//! How a baseline's entry runs: the paper's controller in a mode, or the scenario's own kind, in
//! the physics with no recording; a run that stopped early is an error (its numbers would mean
//! nothing). Bless, check and compare all run entries this way.

use cdsim_controller::controller::Mode;

use crate::error::{Error, Result};
use crate::metrics::summary::Summary;
use crate::run::controllers::Registry;
use crate::run::paper::PaperController;
use crate::run::runner::{RunJob, completed};
use crate::scenario::loaded::Scenario;
use crate::studies::baseline::file::Entry;

/// Runs `scenario` in the physics with `mode` (no recording) and returns its summary; a run that
/// stopped early is an error.
pub fn run_physics(scenario: &Scenario, mode: Mode) -> Result<Summary> {
    run_entry(scenario, &Entry::Paper(mode), &Registry::builtin())
}

/// Runs `entry` of `scenario` in the physics (the paper's controller in its mode, or the
/// scenario's own controller kind from `registry`); a run that stopped early is an error.
pub fn run_entry(scenario: &Scenario, entry: &Entry, registry: &Registry) -> Result<Summary> {
    let job = RunJob::default().registry(registry);
    match entry {
        Entry::Paper(mode) => {
            let paper = scenario.edited(|s| s.controller.kind = PaperController::NAME.into())?;
            completed(job.mode(*mode), &paper, mode.name())
        }
        Entry::Kind(kind) if *kind == scenario.spec().controller.kind => {
            completed(job, scenario, kind)
        }
        Entry::Kind(kind) => Err(Error::Request {
            path: scenario.path.clone(),
            message: format!(
                "the baseline has `{kind}`, the scenario runs controller.kind = `{}`",
                scenario.spec().controller.kind
            ),
        }),
    }
}

pub(crate) fn stdout_error(cause: std::io::Error) -> Error {
    Error::Io {
        path: "<stdout>".into(),
        what: "cannot print",
        cause,
    }
}
