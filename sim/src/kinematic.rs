//! The plant without physics: the arms are exactly where they are told to be.

use cdsim_controller::controller::ControlOutput;
use cdsim_controller::{CellVector, DualArmCell};

use crate::error::Error;
use crate::plant::{Plant, Sample};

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
        plant.measure(q0);
        plant
    }

    fn measure(&mut self, q: CellVector) {
        (self.sample.t_world_obj, self.sample.t_world_tool) = self.cell.frames(&q);
        self.sample.q = q;
    }
}

impl Plant for KinematicPlant {
    fn name(&self) -> &'static str {
        "kinematic"
    }

    fn sample(&self) -> &Sample {
        &self.sample
    }

    fn advance(&mut self, cmd: &ControlOutput, _dt: f64) -> Result<&Sample, Error> {
        self.measure(cmd.q_cmd);
        Ok(&self.sample)
    }
}
