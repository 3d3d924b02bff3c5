//! `cdsim._native`: the Rust side of the Python package. The same `RunJob`, plant, paper's
//! controller, metrics and recorder as the CLI; nothing here computes physics or a metric.
//!
//! Arrays cross the boundary as packed native-endian `f64` buffers (`bytes`) laid out by the one
//! table of [`layout`], which Python reads as `OBS_LAYOUT` and `CMD_LAYOUT`. The Python layer
//! (`python/cdsim/__init__.py`) turns them into NumPy arrays and back; it checks shapes, this
//! side checks values ([`cdsim_controller::interface::JointCommand::check`]). Errors become the
//! package's exceptions ([`errors`]). The modules: [`layout`], [`errors`], [`controllers`],
//! [`sim`] (`run`, `Sim`), [`plant`] (a plant written in Python), [`batch`] (`SimBatch`), [`env`] (the
//! Gymnasium environments), [`paper`] (`PaperController`), [`assets`] (the shipped files).
//!
//! A run is stepped on the calling thread ([`RunJob::start`], one [`Running::tick`] at a time),
//! the GIL released for each tick; Python's signals are looked at between ticks, so Ctrl-C raises
//! `KeyboardInterrupt` and ends the run at that tick as SIGINT ends `cdsim run`: the recording is
//! closed and the summary kept.

mod assets;
mod batch;
mod controllers;
mod env;
mod errors;
mod layout;
mod paper;
mod plant;
mod sim;

use cdsim::Scenario;
use cdsim::run::{PlantKind, Summary};
use cdsim_controller::CellVector;
use pyo3::prelude::*;

/// The scenario at `path` with `overrides` (a JSON object of dotted path → value, as sweep files
/// write them), every field checked: the CLI's messages.
fn load(path: &str, overrides: Option<&str>) -> PyResult<Scenario> {
    let s = Scenario::load(path).map_err(errors::of)?;
    if overrides.is_none() {
        return Ok(s);
    }
    s.with(&batch::edits(overrides)?).map_err(errors::of)
}

fn plant_kind(plant: &str) -> PyResult<PlantKind> {
    match plant {
        "physics" => Ok(PlantKind::Physics),
        "kinematic" => Ok(PlantKind::Kinematic),
        other => Err(errors::scenario(format!(
            "plant {other:?}: \"physics\" or \"kinematic\""
        ))),
    }
}

fn summary_json(s: &Summary) -> PyResult<String> {
    serde_json::to_string(s).map_err(|e| errors::raise(errors::Kind::Output, e))
}

fn effort_limits(scenario: &Scenario) -> CellVector {
    scenario.cell().effort_limits()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sim::run, m)?)?;
    m.add_class::<sim::Sim>()?;
    m.add_class::<batch::Batch>()?;
    m.add_class::<env::EnvBatch>()?;
    m.add_class::<paper::PaperController>()?;
    m.add_class::<controllers::Diagnostics>()?;
    m.add_class::<plant::Kinematics>()?;
    m.add_function(wrap_pyfunction!(plant::cell_description, m)?)?;
    m.add_function(wrap_pyfunction!(plant::probe_stiffness, m)?)?;
    m.add_function(wrap_pyfunction!(plant::wilson_interval, m)?)?;
    m.add("OBS_LAYOUT", layout::OBS.table())?;
    m.add("OBS_LEN", layout::OBS_LEN)?;
    m.add("CMD_LAYOUT", layout::CMD.table())?;
    m.add("CMD_LEN", layout::CMD_LEN)?;
    m.add("SAMPLE_LAYOUT", layout::SAMPLE.table())?;
    m.add("SAMPLE_LEN", layout::SAMPLE_LEN)?;
    m.add("POINT_LAYOUT", layout::POINT.table())?;
    m.add("POINT_LEN", layout::POINT_LEN)?;
    m.add("ASSETS", assets::ASSETS.to_vec())?;
    m.add("VERSION", cdsim::studies::sweep::binary_version())?;
    Ok(())
}
