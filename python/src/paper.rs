//! `cdsim.PaperController`: the paper's CDS/CMS controller on a scenario's task, ticked from
//! Python on an observation.

use cdsim_controller::Matrix6;
use cdsim_controller::controller::Mode;
use cdsim_controller::interface::Controller;
use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::controllers::Diagnostics;
use crate::errors;
use crate::layout::{OBS_LEN, floats, pack_command, packed, unpack_measurement};
use crate::load;

/// The paper's CDS/CMS controller on a scenario's task, ticked from Python.
#[pyclass(module = "cdsim._native")]
pub struct PaperController {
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
                    .map_err(|e| errors::scenario(format!("mode {m:?}: {e}")))
            })
            .transpose()?;
        let inner = cdsim::run::PaperController::new(&scenario, mode).map_err(errors::of)?;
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
        let v = floats(obs, "obs", OBS_LEN).map_err(errors::command)?;
        let m = unpack_measurement(&v);
        let c = self.inner.tick(&m).map_err(errors::command)?;
        let d = self
            .inner
            .diagnostics()
            .copied()
            .ok_or_else(|| errors::state("the controller gave no diagnostics"))?;
        let diagnostics = Diagnostics {
            inner: d,
            k_cms: self.inner.k_cms(),
        };
        Ok((PyBytes::new(py, &packed(&pack_command(&c))), diagnostics))
    }

    /// K_des in Σ_obj (36 values, row-major), symmetric positive definite.
    fn set_k_desired(&mut self, k: Vec<f64>) -> PyResult<()> {
        if k.len() != 36 {
            return Err(errors::command(format!(
                "K_des: {} values, expected 36 (6×6)",
                k.len()
            )));
        }
        self.inner
            .set_k_desired(Matrix6::from_row_slice(&k))
            .map_err(errors::command)
    }

    /// The current K_des (36 values, row-major).
    fn k_desired(&self) -> Vec<f64> {
        let k = self.inner.k_desired();
        (0..36).map(|i| k[(i / 6, i % 6)]).collect()
    }

    /// Shifts the tool's target from the trajectory's (Σ_obj, m).
    fn set_target_offset(&mut self, offset: [f64; 3]) -> PyResult<()> {
        if let Some(i) = offset.iter().position(|v| !v.is_finite()) {
            return Err(errors::command(format!(
                "target_offset[{i}] = {}: not finite",
                offset[i]
            )));
        }
        self.inner.set_target_offset(Vector3::from(offset));
        Ok(())
    }
}
