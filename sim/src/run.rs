//! The closed loop: scenario → cell → each tick (sense → controller → plant → record) → summary.
//!
//! The plant is where the commands go: [`KinematicPlant`] integrates them exactly (no physics);
//! the rapier world is the other plant.

use std::time::Instant;

use cdsim_controller::controller::{CdsController, ControlInput, ControlOutput, Mode};
use cdsim_controller::stiffness::{cartesian_stiffness, stiffness_error};
use cdsim_controller::{CellVector, Matrix6};

use crate::scenario::Scenario;
use crate::summary::{self, FinalState, MetricsAccumulator, Summary};
use crate::trajectory::InsertionTrajectory;

/// What the controller commands go to.
pub trait Plant {
    /// `"kinematic"` or `"physics"`.
    fn name(&self) -> &'static str;
    /// Measured joint angles `[q_A; q_B]`.
    fn measure(&self) -> CellVector;
    /// Applies one tick's commands and advances the plant by `dt`.
    fn advance(&mut self, cmd: &ControlOutput, dt: f64) -> Result<(), String>;
}

/// Exact integration of the commands: the arms are where they are told to be.
#[derive(Clone, Debug)]
pub struct KinematicPlant {
    q: CellVector,
}

impl KinematicPlant {
    /// Starts at `q0`.
    pub fn new(q0: CellVector) -> Self {
        Self { q: q0 }
    }
}

impl Plant for KinematicPlant {
    fn name(&self) -> &'static str {
        "kinematic"
    }

    fn measure(&self) -> CellVector {
        self.q
    }

    fn advance(&mut self, cmd: &ControlOutput, _dt: f64) -> Result<(), String> {
        self.q = cmd.q_cmd;
        Ok(())
    }
}

/// A run's fixed inputs: the controller, the references and the timing.
pub struct Run {
    pub scenario: Scenario,
    pub controller: CdsController,
    pub trajectory: InsertionTrajectory,
    pub object_position: nalgebra::Vector3<f64>,
    pub k_desired: Matrix6,
    pub steps: u64,
}

impl Run {
    /// Prepares a run of `scenario`, with `mode` overriding the scenario's.
    pub fn new(scenario: Scenario, mode: Option<Mode>) -> anyhow::Result<Self> {
        let path = scenario.path.display().to_string();
        let cell = scenario.cell()?;
        let mut config = scenario
            .controller_config()
            .map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
        if let Some(mode) = mode {
            config.mode = mode;
        }
        let k_desired = scenario
            .k_desired()
            .map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
        let q0 = scenario.start_configuration(&cell)?;
        let state = cell.state(&q0);
        let axis = nalgebra::Vector3::ith(scenario.spec.object.hole_axis.index(), 1.0);
        let trajectory = InsertionTrajectory::new(state.t_obj_tool, axis, &scenario.spec.task);
        let object_position = state.t_world_obj.translation.vector;
        let controller = CdsController::new(cell, config, &q0, &scenario.joint_stiffness())
            .map_err(|e| anyhow::anyhow!("{path}: start configuration: {e}"))?;
        let steps = (scenario.spec.task.duration / config.dt).round() as u64;
        Ok(Self {
            scenario,
            controller,
            trajectory,
            object_position,
            k_desired,
            steps,
        })
    }

    /// Runs the loop on `plant`; `on_tick` sees every tick (for recording and progress). Stops
    /// early on a controller or plant error, which the summary then reports.
    pub fn execute<P: Plant>(
        &mut self,
        plant: &mut P,
        mut on_tick: impl FnMut(u64, f64, &ControlOutput, &P),
    ) -> Summary {
        let cfg = *self.controller.config();
        let rate_hz = 1.0 / cfg.dt;
        let task = &self.scenario.spec.task;
        let mut metrics = MetricsAccumulator::new(
            rate_hz,
            task.sample_rate_hz,
            task.hold,
            plant.measure(),
            self.controller.k_cms(),
        );
        let zero = Matrix6::zeros();
        let started = Instant::now();
        let mut error = None;
        for step in 0..self.steps {
            let t = step as f64 * cfg.dt;
            let input = ControlInput {
                q_measured: plant.measure(),
                object_position: self.object_position,
                relative: self.trajectory.sample(t),
                k_desired: self.k_desired,
                k_desired_rate: zero,
            };
            let out = match self.controller.tick(&input) {
                Ok(out) => out,
                Err(e) => {
                    error = Some(format!("controller at t = {t:.4} s: {e}"));
                    break;
                }
            };
            metrics.tick(t, &out);
            if let Err(e) = plant.advance(&out, cfg.dt) {
                error = Some(format!("{} plant at t = {t:.4} s: {e}", plant.name()));
                break;
            }
            on_tick(step, t, &out, plant);
        }
        let wall = started.elapsed().as_secs_f64();
        let last = self.final_state();
        summary::build(
            &self.scenario.spec.name,
            cfg.mode,
            plant.name(),
            rate_hz,
            &self.k_desired,
            &metrics,
            &last,
            error,
            wall,
        )
    }

    /// The stiffness state at the controller's reference configuration now.
    pub fn final_state(&self) -> FinalState {
        let q = *self.controller.q_ref();
        let k_joint = self.controller.k_joint();
        let state = self.controller.cell().state(&q);
        let k_c = cartesian_stiffness(&state.j_rel, &k_joint, None).unwrap_or(Matrix6::zeros());
        FinalState {
            q,
            k_joint,
            k_cms: self.controller.k_cms(),
            k_c,
            e_k: stiffness_error(&k_c, &self.k_desired),
        }
    }
}
