//! `cdsim probe-stiffness`: the physical check of Eq. 3. With the controller's commands frozen,
//! equal and opposite wrenches are applied between the object and the tool in the simulation,
//! the arms settle, and the realised 6×6 stiffness is fitted from the relative displacement.

use cdsim_controller::ik::pose_error;
use cdsim_controller::stiffness::cartesian_stiffness;
use cdsim_controller::{CellVector, DualArmCell, Matrix6, Vector6};
use nalgebra::Vector3;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::interface::plant::ContactReading;
use crate::json_matrix::rows;
use crate::physics::world::CellWorld;
use crate::run::runner::{PlantKind, RunJob, completed};
use crate::scenario::loaded::Scenario;

/// Probe magnitudes and timing.
#[derive(Clone, Copy, Debug)]
pub struct ProbeOptions {
    /// Force of each translational probe (N).
    pub force: f64,
    /// Torque of each rotational probe (N·m).
    pub torque: f64,
    /// Time given to the arms to settle (s).
    pub settle_s: f64,
    /// Final part of it over which the displacement is averaged (s).
    pub average_s: f64,
}

impl Default for ProbeOptions {
    fn default() -> Self {
        Self {
            force: 1.0,
            torque: 0.05,
            settle_s: 1.0,
            average_s: 0.2,
        }
    }
}

/// What the probe found.
#[derive(Clone, Debug, Serialize)]
pub struct ProbeResult {
    pub scenario: String,
    /// Time of the run at which the commands were frozen (s).
    pub at_time_s: f64,
    /// The frozen joint reference and stiffness.
    pub q: Vec<f64>,
    #[serde(rename = "K_joint")]
    pub k_joint: Vec<f64>,
    /// The fitted stiffness, Σ_obj, rows.
    #[serde(rename = "K_meas")]
    pub k_meas: Vec<Vec<f64>>,
    /// Eq. 3 at the same state.
    #[serde(rename = "K_c")]
    pub k_c: Vec<Vec<f64>>,
    /// ‖K_meas − K_c‖_F / ‖K_c‖_F.
    pub relative_error: f64,
    /// Largest asymmetry of K_meas relative to its norm.
    pub asymmetry: f64,
}

/// Runs the scenario's controller (kinematically) to `at_time`, freezes q and K_J, and probes.
pub fn probe_stiffness(
    scenario: &Scenario,
    at_time: f64,
    opts: &ProbeOptions,
) -> Result<ProbeResult> {
    let request = |message: String| Error::Request {
        path: scenario.path.clone(),
        message,
    };
    let dt = scenario.spec().controller.cds.dt();
    let duration = scenario.spec().task.duration;
    if at_time.is_nan() || at_time < 0.0 || at_time > duration {
        return Err(request(format!(
            "--at-time {at_time} s is outside the run [0, {duration}] s"
        )));
    }
    // The paper's controller on the kinematic plant up to `at_time`: its last command is the
    // posture and stiffness probed.
    let job = RunJob::new(PlantKind::Kinematic).steps((at_time / dt).round() as u64);
    let summary = completed(job, scenario, &format!("kinematic run to {at_time} s"))?;
    let q: CellVector =
        CellVector::from_iterator(summary.q_a_final.iter().chain(&summary.q_b_final).copied());
    let k = CellVector::from_column_slice(&summary.k_joint_final);
    let cell = scenario.cell();
    let state = cell.state(&q);
    let axis = scenario.hole_axis();
    let depth = -state.t_obj_tool.translation.vector.dot(&axis);
    if depth > -0.002 {
        return Err(request(format!(
            "at t = {at_time} s the peg tip is {:.1} mm from the mouth: the probe needs it out of contact (use a time in the hold phase)",
            -1e3 * depth
        )));
    }
    let k_c = cartesian_stiffness(&state.j_rel, &k, None).map_err(|cause| Error::Controller {
        what: format!("{}: K_c at t = {at_time} s", scenario.path.display()),
        cause,
    })?;
    let mut displacement = [[Vector6::zeros(); 2]; 6];
    for (axis_i, pair) in displacement.iter_mut().enumerate() {
        for (sign_i, slot) in pair.iter_mut().enumerate() {
            let sign = if sign_i == 0 { 1.0 } else { -1.0 };
            *slot = probe_one(scenario, &cell, &q, &k, opts, axis_i, sign)?;
        }
    }
    // Central difference of the ± probes: first order in the load, K_g effects cancel.
    let mut x = Matrix6::zeros();
    let mut f = Matrix6::zeros();
    for j in 0..6 {
        x.set_column(j, &((displacement[j][0] - displacement[j][1]) * 0.5));
        f[(j, j)] = if j < 3 { opts.force } else { opts.torque };
    }
    let x_inv = x
        .try_inverse()
        .ok_or_else(|| request("the probe displacements are singular".into()))?;
    let k_meas = f * x_inv;
    let relative_error = (k_meas - k_c).norm() / k_c.norm();
    let asymmetry = (k_meas - k_meas.transpose()).norm() / k_meas.norm();
    Ok(ProbeResult {
        scenario: scenario.spec().name.clone(),
        at_time_s: at_time,
        q: q.iter().copied().collect(),
        k_joint: k.iter().copied().collect(),
        k_meas: rows(&k_meas),
        k_c: rows(&k_c),
        relative_error,
        asymmetry,
    })
}

/// The mean relative displacement (Σ_obj, `[m; rad]`) under one probe: `sign` times the
/// probe's force (axes 0–2) or torque (3–5) along `axis_i`, applied between the flanges at the
/// tool frame with the posture `q` and stiffness `k` held.
#[allow(clippy::too_many_arguments)]
fn probe_one(
    scenario: &Scenario,
    cell: &DualArmCell,
    q: &CellVector,
    k: &CellVector,
    opts: &ProbeOptions,
    axis_i: usize,
    sign: f64,
) -> Result<Vector6> {
    let dt = scenario.spec().controller.cds.dt();
    let steps = (opts.settle_s / dt).round() as usize;
    let avg_from = steps - (opts.average_s / dt).round().max(1.0) as usize;
    let mut reading = ContactReading::default();
    let mut world = CellWorld::new(scenario, cell, q)?;
    world.set_impedance(q, k);
    let (obj0, tool0) = world.object_and_tool();
    let rest = obj0.inverse() * tool0;
    let mut w = Vector6::zeros();
    w[axis_i] = sign * if axis_i < 3 { opts.force } else { opts.torque };
    let f_world = obj0.rotation * Vector3::new(w[0], w[1], w[2]);
    let tau_world = obj0.rotation * Vector3::new(w[3], w[4], w[5]);
    let p_tool = tool0.translation.vector;
    {
        let u = world.units;
        let bodies = &mut world.world.bodies;
        let (a, b) = (world.arms[0].flange, world.arms[1].flange);
        let at = u.point(&p_tool);
        bodies[b].add_force_at_point(u.force(&f_world), at, true);
        bodies[b].add_torque(u.torque(&tau_world), true);
        bodies[a].add_force_at_point(u.force(&-f_world), at, true);
        bodies[a].add_torque(u.torque(&-tau_world), true);
    }
    let mut sum = Vector6::zeros();
    for step in 0..steps {
        world.set_impedance(q, k);
        world
            .advance(dt, &mut reading)
            .map_err(|e| Error::Request {
                path: scenario.path.clone(),
                message: format!("probe {axis_i}{}: {e}", if sign > 0.0 { '+' } else { '-' }),
            })?;
        if step >= avg_from {
            let (obj, tool) = world.object_and_tool();
            sum += pose_error(&(obj.inverse() * tool), &rest);
        }
    }
    Ok(sum / (steps - avg_from) as f64)
}

impl std::fmt::Display for ProbeResult {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let show = |f: &mut std::fmt::Formatter<'_>, name: &str, m: &[Vec<f64>]| {
            writeln!(f, "{name}:")?;
            for row in m {
                let cells: String = row.iter().map(|v| format!("{v:>10.2}")).collect();
                writeln!(f, "  {cells}")?;
            }
            Ok(())
        };
        writeln!(
            f,
            "{} at t = {} s (rows/cols [x y z rx ry rz] of Σ_obj)",
            self.scenario, self.at_time_s
        )?;
        show(f, "K_meas (physics)", &self.k_meas)?;
        show(f, "K_c (Eq. 3)", &self.k_c)?;
        writeln!(
            f,
            "‖K_meas − K_c‖_F / ‖K_c‖_F = {:.2} %   (asymmetry of K_meas {:.2} %)",
            100.0 * self.relative_error,
            100.0 * self.asymmetry
        )
    }
}

/// [`pressed_on_the_bottom`]'s result: the F/T force at rest against what the springs predict
/// (N, in Σ_obj).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PressedCheck {
    pub measured_n: [f64; 3],
    pub predicted_n: [f64; 3],
    /// |measured − predicted| / |predicted|.
    pub relative_error: f64,
}

/// The F/T sensor against Eq. 3 in contact: the scenario's tip commanded 3 mm below the hole's
/// bottom, aligned, with its start K_J held (`fixed`), run for its duration; over the last 200
/// ticks the F/T force on the peg is averaged and compared with K_c Δx (Δx = simulated −
/// commanded relative pose, all six components: a flat end face also takes a moment).
pub fn pressed_on_the_bottom(scenario: &Scenario) -> Result<PressedCheck> {
    use crate::interface::observer::{Tick, TickOutput};
    use crate::interface::plant::Sample;
    use cdsim_controller::controller::Mode;

    let s = scenario.edited(|s| {
        s.task.depth = s.hole.depth + 0.003;
        s.task.misalignment_offset = [0.0; 2];
        s.task.misalignment_tilt = [0.0; 2];
    })?;
    let cell = s.cell();
    // `fixed`: K_J stays the scenario's.
    let k = s.joint_stiffness();
    let (mut measured, mut predicted, mut n) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    let steps = (s.spec().task.duration / s.spec().controller.cds.dt()).round() as u64;
    let mut last_200 = |tick: &Tick, out: &TickOutput, sample: &Sample| -> Result<()> {
        if tick.step + 200 < steps {
            return Ok(());
        }
        let sim_rel = sample.t_world_obj.inverse() * sample.t_world_tool;
        let cmd = cell.state(&out.command.q_cmd);
        let dx = pose_error(&sim_rel, &cmd.t_obj_tool);
        let k_c = cartesian_stiffness(&cmd.j_rel, &k, None).map_err(|cause| Error::Controller {
            what: "K_c while pressed".into(),
            cause,
        })?;
        predicted += (k_c * dx).fixed_rows::<3>(0).into_owned();
        if let Some(c) = &sample.contact {
            measured += sim_rel.rotation * c.wrench.force;
        }
        n += 1.0;
        Ok(())
    };
    let job = RunJob::new(PlantKind::Physics)
        .mode(Mode::Fixed)
        .steps(steps)
        .observer(&mut last_200);
    completed(job, &s, "pressed-on-the-bottom")?;
    let (measured, predicted) = (measured / n, predicted / n);
    Ok(PressedCheck {
        measured_n: measured.into(),
        predicted_n: predicted.into(),
        relative_error: (measured - predicted).norm() / predicted.norm(),
    })
}
