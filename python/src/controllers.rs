//! The controllers a Python run uses: the command a `Sim`'s caller gives each tick
//! ([`SlotController`]), and a Python callable as the controller of `cdsim.run` ([`Callback`]);
//! with the diagnostics the paper's controller hands back through Python ([`Diagnostics`]).

use std::sync::{Arc, Mutex};

use cdsim::run::runner::Running;
use cdsim_controller::CellVector;
use cdsim_controller::interface::{
    Controller, Diagnostics as CdsDiagnostics, JointCommand, Measurement,
};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::layout::{CMD_LEN, floats, packed, unpack_command};

/// The paper controller's diagnostics of one tick, passed back with its command so that the run
/// reports them (as the paper's controller run by the CLI does).
#[pyclass(frozen, from_py_object, module = "cdsim._native")]
#[derive(Clone)]
pub struct Diagnostics {
    pub inner: CdsDiagnostics,
    pub k_cms: Option<[f64; 2]>,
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

    /// The two common mode stiffnesses (Eq. 8), `None` for a controller without them.
    #[getter]
    fn k_cms(&self) -> Option<[f64; 2]> {
        self.k_cms
    }
}

/// `&mut Running` across [`Python::detach`], which asks for `Send`: the closure runs on this
/// same thread, synchronously, so nothing is sent anywhere (the run holds no Python object but
/// the controller callback's `Py<PyAny>`, which is `Send`).
pub struct Here<'r, 'a>(pub &'r mut Running<'a>);

// SAFETY: see the type's comment: `detach` runs the closure on the calling thread.
unsafe impl Send for Here<'_, '_> {}

impl Here<'_, '_> {
    pub fn tick(self) -> bool {
        self.0.tick()
    }
}

/// The next command Python gave (and the diagnostics it came with), shared between a [`Sim`]
/// and its run's controller.
#[derive(Clone, Default)]
pub struct Slot(pub Arc<Mutex<Option<Given>>>);

/// A command and the diagnostics it came with.
pub type Given = (JointCommand, Option<Diagnostics>);

/// The controller of a [`Sim`]: each tick takes the command from the [`Slot`].
pub struct SlotController {
    pub slot: Slot,
    pub diagnostics: Option<Diagnostics>,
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
        self.diagnostics.as_ref().and_then(|d| d.k_cms)
    }
}

/// A Python callable as the controller of [`run`]: `obs bytes → (command bytes, diagnostics)`.
pub struct Callback {
    pub f: Py<PyAny>,
    /// The observation of the next tick (the driver writes it before each tick).
    pub obs: Arc<Mutex<Vec<f64>>>,
    pub effort_limits: CellVector,
    pub error: Arc<Mutex<Option<PyErr>>>,
    pub diagnostics: Option<Diagnostics>,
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
        self.diagnostics.as_ref().and_then(|d| d.k_cms)
    }
}

/// A command from its packed form, checked against the URDF's effort limits.
pub fn command(bytes: &[u8], effort_limits: &CellVector) -> PyResult<JointCommand> {
    let v = floats(bytes, "command", CMD_LEN).map_err(crate::errors::command)?;
    let c = unpack_command(&v);
    c.check(effort_limits).map_err(crate::errors::command)?;
    Ok(c)
}
