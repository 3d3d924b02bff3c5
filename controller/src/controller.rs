//! The per-tick controller API: measured joint state and task references in, joint commands out.
//!
//! The controller integrates its own joint reference `q_ref` (the springs' rest angles on a
//! joint-impedance robot): kinematics, K_c and the task errors are evaluated on it, not on the
//! measured angles, because under load the measured angles sit away from the equilibrium by
//! exactly the deflection the stiffness is meant to produce.

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::cds::{self, NULL_DIM, Y_DIM};
use crate::cms::CmsProfile;
use crate::stiffness::symvec::sym_vec;
use crate::stiffness::{cartesian_stiffness, stiffness_error};
use crate::task_priority::{self, prioritized_velocity};
use crate::{
    CELL_DOF, CellVector, DualArmCell, DualArmState, Error, Matrix6, Result, SymVec, Vector6,
    validate,
};

/// What the controller optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The paper: CMS and CDS together (Eq. 10).
    #[default]
    CdsCms,
    /// CMS only (γ̇ = 0): the paper's starting point in Fig. 6.
    CmsOnly,
    /// Constant K_J, no optimisation.
    Fixed,
}

impl Mode {
    /// `"cds_cms"`, `"cms_only"` or `"fixed"`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::CdsCms => "cds_cms",
            Mode::CmsOnly => "cms_only",
            Mode::Fixed => "fixed",
        }
    }
}

/// Gains and limits of the controller. SI units; rates in 1/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    pub mode: Mode,
    /// Control period (s).
    pub dt: f64,
    /// K_ps of Eq. 10 (1/s). Stable for K_ps·dt < 2.
    pub k_ps: f64,
    /// λ of the damped least-squares task inverses (m², for J₁ and Ĵ₂).
    pub task_damping: f64,
    /// λ of the stiffness update's least squares (dimensionless: columns are normalised).
    pub stiffness_damping: f64,
    /// CLIK gain on the object position error (1/s).
    pub object_gain: f64,
    /// CLIK gain on the relative pose error (1/s).
    pub relative_gain: f64,
    /// Cap on every joint speed (rad/s), applied below the URDF limits.
    pub max_joint_speed: f64,
    /// Distance from a position limit where limit avoidance starts (rad).
    pub limit_margin: f64,
    /// Speed of the limit-avoidance push at the limit (rad/s).
    pub limit_gain: f64,
    /// The CMS parametrisation (Eq. 8).
    pub cms: CmsProfile,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            mode: Mode::CdsCms,
            dt: 1e-3,
            k_ps: 2.0,
            task_damping: 1e-6,
            stiffness_damping: 1e-6,
            object_gain: 20.0,
            relative_gain: 20.0,
            max_joint_speed: 0.5,
            limit_margin: 0.2,
            limit_gain: 0.5,
            cms: CmsProfile::default(),
        }
    }
}

impl ControllerConfig {
    /// Rejects NaN, non-positive gains and unstable settings, naming the field.
    pub fn check(&self) -> Result<()> {
        let fields = [
            ("controller.dt", self.dt),
            ("controller.k_ps", self.k_ps),
            ("controller.task_damping", self.task_damping),
            ("controller.stiffness_damping", self.stiffness_damping),
            ("controller.object_gain", self.object_gain),
            ("controller.relative_gain", self.relative_gain),
            ("controller.max_joint_speed", self.max_joint_speed),
            ("controller.limit_margin", self.limit_margin),
            ("controller.limit_gain", self.limit_gain),
        ];
        for (field, v) in fields {
            validate::positive(field, &[v])?;
        }
        for (field, gain) in [
            ("controller.k_ps", self.k_ps),
            ("controller.object_gain", self.object_gain),
            ("controller.relative_gain", self.relative_gain),
        ] {
            if gain * self.dt >= 2.0 {
                return Err(Error::Invalid {
                    field: field.into(),
                    message: format!(
                        "gain·dt = {:.3} ≥ 2: the discrete update diverges",
                        gain * self.dt
                    ),
                });
            }
        }
        Ok(())
    }
}

/// One sample of the desired relative motion of the tool in Σ_obj.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelativeTarget {
    /// Desired `T_obj_tool`.
    pub pose: Isometry3<f64>,
    /// Its twist `[v; ω]` in Σ_obj (feed-forward).
    pub twist: Vector6,
}

/// What the controller needs each tick.
#[derive(Clone, Copy, Debug)]
pub struct ControlInput {
    /// Measured joint angles `[q_A; q_B]` (rad); used for the realised-state diagnostics.
    pub q_measured: CellVector,
    /// Desired object origin in the world (m).
    pub object_position: Vector3<f64>,
    /// Desired relative pose and twist.
    pub relative: RelativeTarget,
    /// Desired Cartesian stiffness K_cd in Σ_obj (symmetric positive definite).
    pub k_desired: Matrix6,
    /// dK_cd/dt (symmetric).
    pub k_desired_rate: Matrix6,
}

/// Diagnostics of one tick.
#[derive(Clone, Copy, Debug)]
pub struct Diagnostics {
    /// K_c (Eq. 3) at the reference configuration, before this tick's update.
    pub k_c: Matrix6,
    /// e_K = ‖K_c − K_cd‖_F/‖K_cd‖_F.
    pub e_k: f64,
    /// e_s = vec(K_cd − K_c) (√2-weighted off-diagonals).
    pub e_s: SymVec,
    /// Numerical rank of [J₁; J_R] (9 = both tasks feasible).
    pub task_rank: usize,
    /// Condition number of the task directions of [J₁; J_R].
    pub task_condition: f64,
    /// Condition number of the (normalised) J_y used by Eq. 10.
    pub stiffness_condition: f64,
    /// Object position error (world, m).
    pub object_error: Vector3<f64>,
    /// Relative pose error `[m; rad]` of the reference configuration, Σ_obj.
    pub relative_error: Vector6,
    /// Relative pose error of the measured configuration (what the springs realise).
    pub measured_relative_error: Vector6,
    /// Fraction (0–1) of the null-space step kept after the speed and position limits.
    pub null_scale: f64,
    /// Factor applied to the task velocity when it alone exceeded the speed cap (1 = none).
    pub task_scale: f64,
    /// A position limit shaped this tick (avoidance push or step cut).
    pub limit_active: bool,
    /// A common mode stiffness sat on a bound.
    pub cms_saturated: bool,
}

/// The controller's commands for one tick.
#[derive(Clone, Copy, Debug)]
pub struct ControlOutput {
    /// Commanded joint positions (the joint springs' rest angles), rad.
    pub q_cmd: CellVector,
    /// Commanded joint velocities, rad/s.
    pub qdot_cmd: CellVector,
    /// Joint stiffness K_J (N·m/rad) to apply from now on.
    pub k_joint: CellVector,
    /// The two common mode stiffnesses (N·m/rad at a scale-1 joint).
    pub k_cms: [f64; 2],
    pub diagnostics: Diagnostics,
}

/// The CDS/CMS controller. Construct once; [`CdsController::tick`] allocates nothing.
#[derive(Clone, Debug)]
pub struct CdsController {
    cell: DualArmCell,
    config: ControllerConfig,
    q_ref: CellVector,
    k_cms: [f64; 2],
    k_fixed: CellVector,
    lower: CellVector,
    upper: CellVector,
    speed: CellVector,
}

impl CdsController {
    /// A controller starting at `q0` with joint stiffness `k_joint0`. In the CMS modes K_J is the
    /// profile times the k_cms fitted to `k_joint0`; in `fixed` mode K_J stays `k_joint0`.
    pub fn new(
        cell: DualArmCell,
        config: ControllerConfig,
        q0: &CellVector,
        k_joint0: &CellVector,
    ) -> Result<Self> {
        config.check()?;
        validate::finite("q0", q0.as_slice())?;
        validate::positive("K_joint", k_joint0.as_slice())?;
        let (la, ua) = cell.arm_a.position_limits();
        let (lb, ub) = cell.arm_b.position_limits();
        let (va, vb) = (cell.arm_a.velocity_limits(), cell.arm_b.velocity_limits());
        let pick = |a: &[f64; 7], b: &[f64; 7]| {
            CellVector::from_fn(|i, _| if i < 7 { a[i] } else { b[i - 7] })
        };
        let lower = pick(&la, &lb);
        let upper = pick(&ua, &ub);
        for i in 0..CELL_DOF {
            if q0[i] < lower[i] || q0[i] > upper[i] {
                return Err(Error::Invalid {
                    field: "q0".into(),
                    message: format!(
                        "joint {i} at {:.4} rad is outside its limits [{:.4}, {:.4}]",
                        q0[i], lower[i], upper[i]
                    ),
                });
            }
        }
        let speed = pick(&va, &vb).map(|v| v.min(config.max_joint_speed));
        let k_cms = crate::cms::fit_common_mode(&config.cms, k_joint0);
        let controller = Self {
            cell,
            config,
            q_ref: *q0,
            k_cms,
            k_fixed: *k_joint0,
            lower,
            upper,
            speed,
        };
        // Fail early on a singular start rather than at the first tick.
        let state = controller.cell.state(q0);
        cartesian_stiffness(&state.j_rel, &controller.k_joint(), None)?;
        Ok(controller)
    }

    /// The kinematic cell.
    pub fn cell(&self) -> &DualArmCell {
        &self.cell
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The reference joint configuration (the commanded equilibrium).
    pub fn q_ref(&self) -> &CellVector {
        &self.q_ref
    }

    /// Current common mode stiffnesses.
    pub fn k_cms(&self) -> [f64; 2] {
        self.k_cms
    }

    /// Current joint stiffness K_J.
    pub fn k_joint(&self) -> CellVector {
        match self.config.mode {
            Mode::Fixed => self.k_fixed,
            _ => self.config.cms.joint_stiffness(&self.k_cms),
        }
    }

    /// Kinematic state at the reference configuration.
    pub fn reference_state(&self) -> DualArmState {
        self.cell.state(&self.q_ref)
    }

    /// One control period: task-priority motion (Eq. 11–12) plus the CMS/CDS stiffness update
    /// (Eq. 10), limited in speed and position; advances the internal reference by `dt`.
    pub fn tick(&mut self, input: &ControlInput) -> Result<ControlOutput> {
        validate::finite("q_measured", input.q_measured.as_slice())?;
        validate::finite("object_position", input.object_position.as_slice())?;
        validate::finite("k_desired", input.k_desired.as_slice())?;
        validate::finite("k_desired_rate", input.k_desired_rate.as_slice())?;
        let cfg = &self.config;
        let state = self.cell.state(&self.q_ref);
        let k_joint = self.k_joint();
        let k_c = cartesian_stiffness(&state.j_rel, &k_joint, None)?;
        let e_k = stiffness_error(&k_c, &input.k_desired);
        let e_s = sym_vec(&(input.k_desired - k_c));

        // First and second tasks with CLIK feedback.
        let object_error = input.object_position - state.t_world_obj.translation.vector;
        let relative_error =
            task_priority::relative_pose_error(&input.relative.pose, &state.t_obj_tool);
        let r1_dot = object_error * cfg.object_gain;
        let r2_dot = input.relative.twist + relative_error * cfg.relative_gain;
        let tasks = prioritized_velocity(&state, &r1_dot, &r2_dot, cfg.task_damping);
        let mut task_qdot = tasks.qdot;

        // Third task: the stiffness update in the null space of both tasks.
        let mut ydot = nalgebra::SVector::<f64, Y_DIM>::zeros();
        let mut stiffness_condition = f64::NAN;
        if cfg.mode != Mode::Fixed {
            let dj = self.cell.relative_jacobian_derivatives(&state);
            let scales = [cfg.cms.scales_of(0), cfg.cms.scales_of(1)];
            let j_y = cds::stiffness_jacobian(
                &k_c,
                &state.j_rel,
                &dj,
                &k_joint,
                &tasks.null_basis,
                [&scales[0], &scales[1]],
            );
            // vec(dK̃_c/dt): the desired rate less what the task motion already does (P1 terms).
            let task_rate = cds::stiffness_rate_from_motion(
                &k_c,
                &state.j_rel,
                &cds::jacobian_rate(&dj, &task_qdot),
                &k_joint,
            );
            let rhs = sym_vec(&input.k_desired_rate) - sym_vec(&task_rate) + e_s * cfg.k_ps;
            let mut active = [true; Y_DIM];
            if cfg.mode == Mode::CmsOnly {
                active[..NULL_DIM].fill(false);
            }
            let (y, cond) = cds::stiffness_update(&j_y, &rhs, &active, cfg.stiffness_damping);
            ydot = y;
            stiffness_condition = cond;
        }
        let gamma_dot = ydot.fixed_rows::<NULL_DIM>(0).into_owned();
        let mut null_qdot = tasks.null_basis * gamma_dot;

        // Limit avoidance (footnote 4): a push away from near limits, inside the same null space.
        let mut push = CellVector::zeros();
        let m = cfg.limit_margin;
        for i in 0..CELL_DOF {
            let to_lower = self.q_ref[i] - self.lower[i];
            let to_upper = self.upper[i] - self.q_ref[i];
            push[i] =
                cfg.limit_gain * (((m - to_lower) / m).max(0.0) - ((m - to_upper) / m).max(0.0));
        }
        let mut limit_active = push.iter().any(|p| *p != 0.0);
        if limit_active {
            null_qdot += tasks.null_basis * (tasks.null_basis.transpose() * push);
        }

        // Task velocity over the cap: slow the tasks (reported), never exceed the cap.
        let mut task_scale: f64 = 1.0;
        for i in 0..CELL_DOF {
            if task_qdot[i].abs() > self.speed[i] {
                task_scale = task_scale.min(self.speed[i] / task_qdot[i].abs());
            }
        }
        task_qdot *= task_scale;

        // Largest share s ∈ [0, 1] of the null-space step that keeps speed and position limits.
        let mut s: f64 = 1.0;
        for i in 0..CELL_DOF {
            let n = null_qdot[i];
            if n == 0.0 {
                continue;
            }
            let t = task_qdot[i];
            let hi = self.speed[i].min((self.upper[i] - self.q_ref[i]) / cfg.dt);
            let lo = (-self.speed[i]).max((self.lower[i] - self.q_ref[i]) / cfg.dt);
            let bound = if n > 0.0 { (hi - t) / n } else { (lo - t) / n };
            let bound = bound.max(0.0);
            if bound < s {
                s = bound;
                let position_bound = if n > 0.0 {
                    (self.upper[i] - self.q_ref[i]) / cfg.dt < self.speed[i]
                } else {
                    (self.lower[i] - self.q_ref[i]) / cfg.dt > -self.speed[i]
                };
                limit_active |= position_bound;
            }
        }
        let qdot = task_qdot + null_qdot * s;
        self.q_ref += qdot * cfg.dt;
        for i in 0..CELL_DOF {
            self.q_ref[i] = self.q_ref[i].clamp(self.lower[i], self.upper[i]);
        }

        let mut cms_saturated = false;
        if cfg.mode != Mode::Fixed {
            for arm in 0..2 {
                let k = self.k_cms[arm] + ydot[NULL_DIM + arm] * s * cfg.dt;
                let clamped = cfg.cms.clamp(k);
                cms_saturated |= clamped != k;
                self.k_cms[arm] = clamped;
            }
        }

        let measured = self.cell.state(&input.q_measured);
        let measured_relative_error =
            task_priority::relative_pose_error(&input.relative.pose, &measured.t_obj_tool);
        Ok(ControlOutput {
            q_cmd: self.q_ref,
            qdot_cmd: qdot,
            k_joint: self.k_joint(),
            k_cms: self.k_cms,
            diagnostics: Diagnostics {
                k_c,
                e_k,
                e_s,
                task_rank: tasks.rank,
                task_condition: tasks.condition,
                stiffness_condition,
                object_error,
                relative_error,
                measured_relative_error,
                null_scale: s,
                task_scale,
                limit_active,
                cms_saturated,
            },
        })
    }
}
