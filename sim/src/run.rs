//! The closed loop, once for every plant: each tick the controller reads the last sample, the
//! plant advances, the events are detected, and every observer sees `(tick, output, sample)`.
//!
//! ```text
//! scenario ─► Run::new ─► each tick: sample → controller → plant.advance → events → observers
//!                                                                       └► Summary::build
//! ```

use std::time::Instant;

use cdsim_controller::Matrix6;
use cdsim_controller::controller::{CdsController, ControlInput, Mode};
use cdsim_controller::stiffness::{cartesian_stiffness, stiffness_error};

use crate::error::{Error, Result};
use crate::events::InsertionEvents;
use crate::metrics::control::ControlMetrics;
use crate::metrics::insertion::InsertionMetrics;
use crate::metrics::naturalness::Naturalness;
use crate::observer::{Observer, Tick};
use crate::plant::Plant;
use crate::scenario::Scenario;
use crate::summary::{FinalState, RunInfo, Summary};
use crate::trajectory::InsertionTrajectory;

/// A run's fixed inputs: the controller, the references and the timing.
#[derive(Clone, Debug)]
pub struct Run {
    pub scenario: Scenario,
    pub controller: CdsController,
    pub trajectory: InsertionTrajectory,
    pub object_position: nalgebra::Vector3<f64>,
    pub k_desired: Matrix6,
    /// Number of control ticks (default: `task.duration` at the control rate).
    pub steps: u64,
}

impl Run {
    /// Prepares a run of `scenario`, with `mode` overriding the scenario's.
    pub fn new(scenario: &Scenario, mode: Option<Mode>) -> Result<Self> {
        let cell = scenario.cell();
        let mut config = scenario.spec.controller;
        if let Some(mode) = mode {
            config.mode = mode;
        }
        let k_desired = scenario.k_desired()?;
        let q0 = scenario.start_configuration(&cell)?;
        let state = cell.state(&q0);
        let trajectory =
            InsertionTrajectory::new(state.t_obj_tool, scenario.hole_axis(), &scenario.spec.task);
        let object_position = state.t_world_obj.translation.vector;
        let controller = CdsController::new(cell, config, &q0, &scenario.joint_stiffness())
            .map_err(|cause| Error::Controller {
                what: format!("{}: start configuration", scenario.path.display()),
                cause,
            })?;
        let steps = (scenario.spec.task.duration / config.dt()).round() as u64;
        Ok(Self {
            scenario: scenario.clone(),
            controller,
            trajectory,
            object_position,
            k_desired,
            steps,
        })
    }

    /// The control period (s).
    pub fn dt(&self) -> f64 {
        self.controller.config().dt()
    }

    /// Runs the loop on `plant`, every tick shown to `observers` in order. Stops early on a
    /// controller, plant or observer error, which the summary then reports.
    pub fn execute(
        &mut self,
        plant: &mut dyn Plant,
        observers: &mut [&mut dyn Observer],
    ) -> Summary {
        let cfg = *self.controller.config();
        let dt = cfg.dt();
        let task = &self.scenario.spec.task;
        let start = plant.sample();
        let mut control = ControlMetrics::new(
            cfg.rate_hz,
            task.sample_rate_hz,
            task.hold,
            start.q,
            self.controller.k_cms(),
        );
        let mut naturalness = Naturalness::new(&self.scenario, start.q);
        let mut insertion = start.contact.is_some().then(|| {
            let axis = self.scenario.t_obj_hole().rotation * self.scenario.hole_axis();
            InsertionMetrics::new(start, axis, dt)
        });
        let mut detector = InsertionEvents::new(&self.scenario, &self.trajectory, dt);
        let mut events = Vec::new();
        let mut q_measured = start.q;
        let plant_name = plant.name();
        let force_bound_n = self.force_bound();
        let zero = Matrix6::zeros();
        let started = Instant::now();
        let mut error = None;
        let mut interrupted = false;
        'ticks: for step in 0..self.steps {
            let t_control = step as f64 * dt;
            let input = ControlInput {
                q_measured,
                object_position: self.object_position,
                relative: self.trajectory.sample(t_control),
                k_desired: self.k_desired,
                k_desired_rate: zero,
            };
            let out = match self.controller.tick(&input) {
                Ok(out) => out,
                Err(e) => {
                    error = Some(format!("controller at t = {t_control:.4} s: {e}"));
                    break;
                }
            };
            let sample = match plant.advance(&out, dt) {
                Ok(sample) => sample,
                Err(e) => {
                    error = Some(format!("{plant_name} plant at t = {t_control:.4} s: {e}"));
                    break;
                }
            };
            let t = t_control + dt;
            let tip = detector.tip(sample);
            events.clear();
            detector.detect(t_control, t, sample, &tip, &mut events);
            let tick = Tick {
                step,
                t_control,
                t,
                tip,
                events: &events,
            };
            let builtin: [Option<&mut dyn Observer>; 3] = [
                Some(&mut control),
                Some(&mut naturalness),
                insertion.as_mut().map(|m| m as &mut dyn Observer),
            ];
            for o in builtin
                .into_iter()
                .flatten()
                .chain(observers.iter_mut().map(|o| &mut **o))
            {
                if let Err(e) = o.observe(&tick, &out, sample) {
                    interrupted = matches!(e, Error::Interrupted { .. });
                    error = Some(format!("at t = {t:.4} s: {e}"));
                    break 'ticks;
                }
            }
            q_measured = sample.q;
        }
        let wall = started.elapsed().as_secs_f64();
        let info = RunInfo {
            scenario: self.scenario.spec.name.clone(),
            description: self.scenario.spec.description.clone(),
            mode: cfg.mode,
            plant: plant_name,
            rate_hz: cfg.rate_hz,
            k_des: self.k_desired,
            force_bound_n,
        };
        let mut summary = Summary::build(
            &info,
            &control,
            naturalness.summary(),
            insertion.map(|m| m.summary),
            &self.final_state(),
            error,
            wall,
        );
        summary.interrupted = interrupted;
        summary
    }

    /// The largest force the springs can plausibly press the peg with (N): the stiffest
    /// translational direction K_c can reach (k_cms at its upper bound, the start posture) over the
    /// whole stroke plus 10 mm, and 50 N for the dynamics. A loose bound: it flags the kN–MN
    /// artefacts of a broken simulation, not a hard contact.
    pub fn force_bound(&self) -> f64 {
        let c = &self.controller;
        let k_max = c.cms_profile().joint_stiffness(&[c.cms_profile().k_max; 2]);
        let k_joint = k_max.zip_map(&c.k_joint(), f64::max);
        let state = c.cell().state(c.q_ref());
        let stiffest = cartesian_stiffness(&state.j_rel, &k_joint, None)
            .map(|k| k.fixed_view::<3, 3>(0, 0).symmetric_eigenvalues().max())
            .unwrap_or(f64::INFINITY);
        stiffest * (self.trajectory.travel.abs() + 0.01) + 50.0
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
            t_world_obj: state.t_world_obj,
            t_world_tool: state.t_world_tool,
        }
    }
}
