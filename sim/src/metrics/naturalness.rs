//! How natural the posture stays (the paper's title, measured): posture change from the start,
//! joint-limit margin, each arm's manipulability, and the gravity-torque effort of the posture.
//! All from the *measured* joint angles of the plant.
//!
//! Definitions (docs/results.md, "Naturalness"):
//! - posture change, per arm: the largest |q_i(t) − q_i(0)| over the run and the arm's joints,
//!   and the RMS of q_i(t) − q_i(0) over every tick and the arm's 7 joints;
//! - joint-limit margin: min(q − q_min, q_max − q) / ((q_max − q_min)/2), 1 at mid-range and 0 at a
//!   limit; its minimum over the run and all 14 joints;
//! - manipulability (Yoshikawa): √det(J Jᵀ) of each arm's 6×7 geometric Jacobian of its task point
//!   (Σ_obj on arm A, Σ_T on arm B), at the start and the end;
//! - gravity effort: ‖W τ_g(q)‖ with τ_g the joint torques gravity exerts on the links (URDF masses
//!   and centres of mass; the object and the peg are not in the URDF) and W = diag(1/τ_max,i)
//!   (the URDF's joint effort limits), both arms stacked; the ratio of the end's to the start's.

use cdsim_controller::kinematics::link_point_jacobian;
use cdsim_controller::{ARM_DOF, CELL_DOF, CellVector, DualArmCell, dual_arm};
use nalgebra::{Isometry3, Matrix6, Vector3};
use serde::Serialize;

use crate::error::Error;
use crate::interface::observer::{Observer, Tick, TickOutput};
use crate::interface::plant::Sample;
use crate::scenario::loaded::Scenario;
use crate::scenario::robot::ArmModel;

/// Standard gravity (m/s²), along −z of the world.
pub const G: f64 = 9.81;

/// The links' masses and centres of mass along one arm's chain (both arms share the URDF).
#[derive(Clone, Debug)]
pub struct GravityModel {
    /// Per arm: (last joint before the link, T_joint_com, mass) of every link that moves (the
    /// chain's and what is rigid with them: a hand); links rigid with the base feel no torque
    /// and are left out.
    links: [Vec<(usize, Isometry3<f64>, f64)>; 2],
    /// Joint effort limits τ_max (N·m), arm A then arm B.
    pub torque_limits: CellVector,
}

/// (last joint before the link, T_joint_com, mass) of every massive link of `model` that moves:
/// the chain's links and those rigid with them (a hand), placed from the chain link they hang on.
fn moving_masses(model: &ArmModel) -> Vec<(usize, Isometry3<f64>, f64)> {
    model
        .hangs()
        .into_iter()
        .filter_map(|(name, i, rel)| {
            let link = model.link(&name)?;
            let hang = &model.chain.links[i];
            let j = hang.after_joint?;
            if link.inertial.mass.value <= 0.0 {
                return None;
            }
            let o = &link.inertial.origin;
            // Rotation of the inertial frame: irrelevant to its position.
            let com = Isometry3::new(Vector3::from(o.xyz.0), Vector3::zeros());
            Some((j, hang.offset * rel * com, link.inertial.mass.value))
        })
        .collect()
}

impl GravityModel {
    /// From the scenario's arm models.
    pub fn of(scenario: &Scenario) -> Self {
        let links = std::array::from_fn(|arm| moving_masses(&scenario.arms[arm]));
        let (ea, eb) = (
            scenario.chain(0).effort_limits(),
            scenario.chain(1).effort_limits(),
        );
        let torque_limits =
            CellVector::from_fn(|i, _| if i < ARM_DOF { ea[i] } else { eb[i - ARM_DOF] });
        Self {
            links,
            torque_limits,
        }
    }

    /// τ_g(q): the joint torques gravity exerts on both arms' links (N·m), from the links' point
    /// Jacobians at their centres of mass: τ_g = Σ_links J_v,comᵀ m g.
    pub fn torque(&self, cell: &DualArmCell, q: &CellVector) -> CellVector {
        let (qa, qb) = dual_arm::split(q);
        let mut tau = CellVector::zeros();
        for (arm, chain, q, base) in [
            (0, &cell.arm_a, qa, &cell.t_world_base_a),
            (1, &cell.arm_b, qb, &cell.t_world_base_b),
        ] {
            let state = chain.forward(&q);
            let g_base = base.rotation.inverse() * Vector3::new(0.0, 0.0, -G);
            for (j, t_joint_com, m) in &self.links[arm] {
                let p = (state.t_base_joint[*j] * t_joint_com).translation.vector;
                let jac = link_point_jacobian(&state, *j, &p);
                let t = jac.fixed_rows::<3>(0).transpose() * (g_base * *m);
                for i in 0..ARM_DOF {
                    tau[arm * ARM_DOF + i] += t[i];
                }
            }
        }
        tau
    }

    /// The potential energy of both arms' links in gravity (J), U = Σ m g z_com: τ_g = −∂U/∂q.
    pub fn potential(&self, cell: &DualArmCell, q: &CellVector) -> f64 {
        let (qa, qb) = dual_arm::split(q);
        let mut u = 0.0;
        for (arm, chain, q, base) in [
            (0, &cell.arm_a, qa, &cell.t_world_base_a),
            (1, &cell.arm_b, qb, &cell.t_world_base_b),
        ] {
            let state = chain.forward(&q);
            for (j, t_joint_com, m) in &self.links[arm] {
                let z = (base * state.t_base_joint[*j] * t_joint_com).translation.z;
                u += m * G * z;
            }
        }
        u
    }

    /// ‖W τ_g(q)‖, W = diag(1/τ_max).
    pub fn effort(&self, cell: &DualArmCell, q: &CellVector) -> f64 {
        self.torque(cell, q)
            .component_div(&self.torque_limits)
            .norm()
    }
}

/// Yoshikawa's manipulability √det(J Jᵀ) of each arm's task-point Jacobian: `[arm A, arm B]`.
pub fn manipulability(cell: &DualArmCell, q: &CellVector) -> [f64; 2] {
    let s = cell.state(q);
    [&s.j_world_obj, &s.j_world_tool].map(|j| {
        let jjt: Matrix6<f64> = j * j.transpose();
        jjt.determinant().max(0.0).sqrt()
    })
}

/// The normalised margin of one joint to its nearer limit: 1 at mid-range, 0 at a limit.
pub fn limit_margin(q: f64, lower: f64, upper: f64) -> f64 {
    (q - lower).min(upper - q) / (0.5 * (upper - lower))
}

/// The naturalness metrics of a run (summary keys).
#[derive(Clone, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct NaturalnessSummary {
    /// Largest joint change from the start, `[arm A, arm B]` (rad).
    pub posture_change_max_rad: [f64; 2],
    /// RMS joint change from the start over the run, `[arm A, arm B]` (rad).
    pub posture_change_rms_rad: [f64; 2],
    /// Smallest normalised joint-limit margin over the run and all joints (1: mid-range).
    pub joint_limit_margin_min: f64,
    pub manipulability_initial: [f64; 2],
    pub manipulability_final: [f64; 2],
    /// ‖W τ_g‖ of the final posture over the start's.
    pub gravity_effort_ratio: f64,
}

/// The change of a posture from its start, per arm: the largest |q_i − q_i(0)| and the sum of
/// squares for the RMS. One accumulator for the measured posture (the naturalness metrics) and
/// the commanded one (the summary's `max_joint_excursion_rad`).
#[derive(Clone, Debug)]
pub struct PostureChange {
    q0: CellVector,
    max: [f64; 2],
    sum_sq: [f64; 2],
    ticks: u64,
}

impl PostureChange {
    /// From the start `q0`.
    pub fn new(q0: CellVector) -> Self {
        Self {
            q0,
            max: [0.0; 2],
            sum_sq: [0.0; 2],
            ticks: 0,
        }
    }

    /// One posture.
    pub fn record(&mut self, q: &CellVector) {
        let d = q - self.q0;
        for arm in 0..2 {
            let part = d.fixed_rows::<ARM_DOF>(arm * ARM_DOF);
            self.max[arm] = self.max[arm].max(part.amax());
            self.sum_sq[arm] += part.norm_squared();
        }
        self.ticks += 1;
    }

    /// `[arm A, arm B]`: the largest change of any joint so far (rad).
    pub fn max(&self) -> [f64; 2] {
        self.max
    }

    /// `[arm A, arm B]`: the RMS over the ticks and the arm's 7 joints (rad).
    pub fn rms(&self) -> [f64; 2] {
        let n = (self.ticks.max(1) * ARM_DOF as u64) as f64;
        self.sum_sq.map(|s| (s / n).sqrt())
    }
}

/// Accumulates the naturalness metrics from the measured joint angles.
#[derive(Clone, Debug)]
pub struct Naturalness {
    cell: DualArmCell,
    gravity: GravityModel,
    lower: CellVector,
    upper: CellVector,
    q0: CellVector,
    last: CellVector,
    change: PostureChange,
    margin_min: f64,
}

impl Naturalness {
    /// Starting at the measured `q0`.
    pub fn new(scenario: &Scenario, q0: CellVector) -> Self {
        let ((la, ha), (lb, hb)) = (
            scenario.chain(0).position_limits(),
            scenario.chain(1).position_limits(),
        );
        let pick = |a: [f64; ARM_DOF], b: [f64; ARM_DOF]| {
            CellVector::from_fn(|i, _| if i < ARM_DOF { a[i] } else { b[i - ARM_DOF] })
        };
        let (lower, upper) = (pick(la, lb), pick(ha, hb));
        let mut n = Self {
            cell: scenario.cell(),
            gravity: GravityModel::of(scenario),
            lower,
            upper,
            q0,
            last: q0,
            change: PostureChange::new(q0),
            margin_min: f64::INFINITY,
        };
        n.margin_min = n.margin(&q0);
        n
    }

    fn margin(&self, q: &CellVector) -> f64 {
        (0..CELL_DOF)
            .map(|i| limit_margin(q[i], self.lower[i], self.upper[i]))
            .fold(f64::INFINITY, f64::min)
    }

    /// One measured configuration.
    pub fn record(&mut self, q: &CellVector) {
        self.change.record(q);
        self.margin_min = self.margin_min.min(self.margin(q));
        self.last = *q;
    }

    /// The metrics so far.
    pub fn summary(&self) -> NaturalnessSummary {
        NaturalnessSummary {
            posture_change_max_rad: self.change.max(),
            posture_change_rms_rad: self.change.rms(),
            joint_limit_margin_min: self.margin_min,
            manipulability_initial: manipulability(&self.cell, &self.q0),
            manipulability_final: manipulability(&self.cell, &self.last),
            gravity_effort_ratio: self.gravity.effort(&self.cell, &self.last)
                / self.gravity.effort(&self.cell, &self.q0),
        }
    }
}

impl Observer for Naturalness {
    fn observe(&mut self, _: &Tick<'_>, _: &TickOutput, sample: &Sample) -> Result<(), Error> {
        self.record(&sample.q);
        Ok(())
    }
}
