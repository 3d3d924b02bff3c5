//! Which plant a run drives: the one module that names each plant.

use crate::error::Result;
use crate::kinematic::KinematicPlant;
use crate::physics::PhysicsPlant;
use crate::plant::Plant;
use crate::run::Run;

/// The plants a run can drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantKind {
    /// Exact integration of the commands, no physics.
    Kinematic,
    /// The rapier cell: joint impedance, contacts, F/T sensor.
    Physics,
}

/// The plant of `kind` at the run's start configuration.
pub fn build(kind: PlantKind, run: &Run) -> Result<Box<dyn Plant>> {
    let (cell, q0) = (run.controller.cell(), *run.controller.q_ref());
    Ok(match kind {
        PlantKind::Kinematic => Box::new(KinematicPlant::new(cell.clone(), q0)),
        PlantKind::Physics => Box::new(PhysicsPlant::new(&run.scenario, cell, &q0)?),
    })
}
