//! The plant without physics: the arms are exactly where they are told to be. Of a
//! [`JointCommand`] it realises the rest angles and their rate only: stiffness, damping and
//! feed-forward torque act on nothing, and there is no contact and no F/T sensor.

use cdsim_controller::interface::JointCommand;
use cdsim_controller::{CellVector, DualArmCell};

use crate::error::Error;
use crate::interface::plant::{Plant, PlantKind, Sample};

/// Exact integration of the commands: the measured angles are the commanded ones.
#[derive(Clone, Debug)]
pub struct KinematicPlant {
    cell: DualArmCell,
    sample: Sample,
}

impl KinematicPlant {
    /// Starts at `q0`.
    pub fn new(cell: DualArmCell, q0: CellVector) -> Self {
        let mut plant = Self {
            cell,
            sample: Sample::default(),
        };
        plant.measure(q0, CellVector::zeros());
        plant
    }

    fn measure(&mut self, q: CellVector, qdot: CellVector) {
        (self.sample.t_world_obj, self.sample.t_world_tool) = self.cell.frames(&q);
        self.sample.q = q;
        self.sample.qdot = qdot;
    }
}

impl Plant for KinematicPlant {
    fn kind(&self) -> PlantKind {
        PlantKind::Kinematic
    }

    fn sample(&self) -> &Sample {
        &self.sample
    }

    fn ignores(&self) -> Option<&'static str> {
        Some(
            "stiffness, damping and feed-forward torque (the kinematic plant puts the joints at q_cmd)",
        )
    }

    fn advance(&mut self, cmd: &JointCommand, _dt: f64) -> Result<&Sample, Error> {
        self.measure(cmd.q_cmd, cmd.qdot_cmd);
        Ok(&self.sample)
    }
}
