//! A controller of one's own under cdsim: hold the start posture with a fixed joint stiffness.
//! Registered as `kind = "hold"`, it gets every command: `own-controller run hold.toml`, `sweep`,
//! `bless`/`check`, `compare`, `plot`, `inspect`.

use cdsim::Scenario;
use cdsim::run::Registration;
use cdsim_controller::CellVector;
use cdsim_controller::interface::{Controller, JointCommand, Measurement};
use serde::Deserialize;

/// `[controller.hold]`: its parameters, checked like every scenario field.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    /// Joint stiffness of every joint, N·m/rad.
    stiffness: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self { stiffness: 300.0 }
    }
}

struct Hold {
    k: CellVector,
    q0: Option<CellVector>,
}

impl Controller for Hold {
    fn name(&self) -> &str {
        "hold"
    }

    fn tick(&mut self, m: &Measurement) -> cdsim_controller::Result<JointCommand> {
        let q0 = *self.q0.get_or_insert(m.q);
        Ok(JointCommand::hold(q0, self.k))
    }
}

fn hold(s: &Scenario, params: &toml::Table) -> cdsim::Result<Box<dyn Controller + Send>> {
    let bad = |message: String| cdsim::Error::Parse {
        path: s.path.clone(),
        message,
    };
    let p = Params::deserialize(toml::Value::Table(params.clone()))
        .map_err(|e| bad(format!("controller.hold: {e}")))?;
    if !(p.stiffness.is_finite() && p.stiffness > 0.0) {
        return Err(bad(format!(
            "controller.hold.stiffness: {} must be > 0",
            p.stiffness
        )));
    }
    Ok(Box::new(Hold {
        k: CellVector::repeat(p.stiffness),
        q0: None,
    }))
}

fn main() -> std::process::ExitCode {
    cdsim::cli::main_with(&[Registration {
        kind: "hold",
        about: "hold the start posture with a fixed joint stiffness",
        build: hold,
    }])
}
