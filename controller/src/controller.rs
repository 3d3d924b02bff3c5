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
use crate::dual_arm::RelativeJacobianRate;
use crate::interface::{Diagnostics, TaskPriorityDiagnostics};
use crate::limits::{self, JointBounds};
use crate::stiffness::symvec::sym_vec;
use crate::stiffness::{cartesian_stiffness, stiffness_error};
use crate::task_priority::{self, prioritized_velocity};
use crate::{
    ARM_DOF, CellVector, DualArmCell, DualArmState, Error, Matrix6, Result, SymVec, Vector6,
    validate,
};

/// What the controller optimises.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default,
)]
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
    /// Every mode, in the order the tables list them.
    pub const ALL: [Mode; 3] = [Mode::CdsCms, Mode::CmsOnly, Mode::Fixed];

    /// `"cds_cms"`, `"cms_only"` or `"fixed"` (the names of scenario files and summaries).
    pub fn name(self) -> &'static str {
        match self {
            Mode::CdsCms => "cds_cms",
            Mode::CmsOnly => "cms_only",
            Mode::Fixed => "fixed",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Mode {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Mode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| Error::Invalid {
                field: "mode".into(),
                message: format!(
                    "unknown mode `{s}`; expected one of {}",
                    Mode::ALL.map(Mode::name).join(", ")
                ),
            })
    }
}

/// Gains and limits of the controller: the `[controller]` table of a scenario file, field by
/// field. SI units; rates in 1/s. Every field has a default, so an empty table is valid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// `cds_cms` (the paper), `cms_only` or `fixed`.
    pub mode: Mode,
    /// Control rate (Hz); the period is [`ControllerConfig::dt`].
    pub rate_hz: f64,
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
    /// Distance from a position limit where limit avoidance starts (rad, footnote 4).
    pub limit_margin: f64,
    /// Speed of the limit-avoidance push at the limit (rad/s).
    pub limit_gain: f64,
    /// Arm A's K_scales of Eq. 8 (7, > 0); `None`: the profile of the start K_J of arm A, divided by
    /// its first joint's value.
    pub k_scales_a: Option<[f64; ARM_DOF]>,
    /// Arm B's K_scales (7); `None` as for arm A.
    pub k_scales_b: Option<[f64; ARM_DOF]>,
    /// [min, max] of each k_cms (N·m/rad at a joint of scale 1).
    pub k_cms_bounds: [f64; 2],
    /// w of the posture term (dimensionless): in `cds_cms`, Eq. 10's least squares also asks the
    /// null-space velocities for γ̇* = Nᵀ (q_rest − q) / (1 s), a return to the rest posture (the
    /// start, unless [`CdsController::set_posture_target`] names another) with weight w against
    /// the stiffness error ([`crate::cds::stiffness_update_with_prior`]). 0: the paper's controller.
    pub posture_weight: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        let cms = CmsProfile::default();
        Self {
            mode: Mode::CdsCms,
            rate_hz: 1000.0,
            k_ps: 2.0,
            task_damping: 1e-6,
            stiffness_damping: 1e-6,
            object_gain: 20.0,
            relative_gain: 20.0,
            max_joint_speed: 0.5,
            limit_margin: 0.2,
            limit_gain: 0.5,
            k_scales_a: None,
            k_scales_b: None,
            k_cms_bounds: [cms.k_min, cms.k_max],
            posture_weight: 0.0,
        }
    }
}

impl ControllerConfig {
    /// Control period (s).
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Rejects NaN, non-positive gains and unstable settings, naming the field.
    pub fn check(&self) -> Result<()> {
        let fields = [
            ("controller.rate_hz", self.rate_hz),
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
        validate::finite("controller.posture_weight", &[self.posture_weight])?;
        if self.posture_weight < 0.0 {
            return Err(Error::Invalid {
                field: "controller.posture_weight".into(),
                message: format!("must be ≥ 0, got {}", self.posture_weight),
            });
        }
        for (field, gain) in [
            ("controller.k_ps", self.k_ps),
            ("controller.object_gain", self.object_gain),
            ("controller.relative_gain", self.relative_gain),
        ] {
            if gain * self.dt() >= 2.0 {
                return Err(Error::Invalid {
                    field: field.into(),
                    message: format!(
                        "gain·dt = {:.3} ≥ 2: the discrete update diverges",
                        gain * self.dt()
                    ),
                });
            }
        }
        Ok(())
    }

    /// The CMS parametrisation (Eq. 8) for a start joint stiffness `k_joint0`: the configured
    /// K_scales, or the start profile of each arm divided by its first joint's value.
    pub fn cms_profile(&self, k_joint0: &CellVector) -> Result<CmsProfile> {
        let scales = |given: Option<[f64; ARM_DOF]>, arm: usize| -> [f64; ARM_DOF] {
            given.unwrap_or_else(|| {
                let k0 = k_joint0[arm * ARM_DOF];
                std::array::from_fn(|i| k_joint0[arm * ARM_DOF + i] / k0)
            })
        };
        CmsProfile::new(
            &scales(self.k_scales_a, 0),
            &scales(self.k_scales_b, 1),
            self.k_cms_bounds[0],
            self.k_cms_bounds[1],
        )
        .map_err(|e| e.with_field_prefix("controller."))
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

impl ControlOutput {
    /// The joint-impedance command of this output: rest angles, their rate and K_J; the robot's
    /// damping, no feed-forward torque.
    pub fn command(&self) -> crate::interface::JointCommand {
        crate::interface::JointCommand {
            q_cmd: self.q_cmd,
            qdot_cmd: self.qdot_cmd,
            k_joint: self.k_joint,
            damping_ratio: None,
            tau_ff: CellVector::zeros(),
        }
    }
}

/// The CDS/CMS controller. Construct once; [`CdsController::tick`] allocates nothing.
#[derive(Clone, Debug)]
pub struct CdsController {
    cell: DualArmCell,
    config: ControllerConfig,
    cms: CmsProfile,
    q_ref: CellVector,
    /// Where the posture term pulls (`controller.posture_weight`).
    q_rest: CellVector,
    k_cms: [f64; 2],
    k_fixed: CellVector,
    limits: JointBounds,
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
        let cms = config.cms_profile(k_joint0)?;
        let limits = JointBounds::of(&cell, config.max_joint_speed);
        limits.contains("q0", q0)?;
        let k_cms = crate::cms::fit_common_mode(&cms, k_joint0);
        let controller = Self {
            cell,
            config,
            cms,
            q_ref: *q0,
            q_rest: *q0,
            k_cms,
            k_fixed: *k_joint0,
            limits,
        };
        // Fail early on a singular start rather than at the first tick.
        let state = controller.cell.state(q0);
        cartesian_stiffness(&state.j_rel, &controller.k_joint(), None)?;
        Ok(controller)
    }

    /// The posture the posture term pulls towards (default: the start).
    pub fn set_posture_target(&mut self, q_rest: &CellVector) -> Result<()> {
        validate::finite("q_rest", q_rest.as_slice())?;
        self.limits.contains("q_rest", q_rest)?;
        self.q_rest = *q_rest;
        Ok(())
    }

    /// The kinematic cell.
    pub fn cell(&self) -> &DualArmCell {
        &self.cell
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The CMS parametrisation in use (Eq. 8).
    pub fn cms_profile(&self) -> &CmsProfile {
        &self.cms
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
            _ => self.cms.joint_stiffness(&self.k_cms),
        }
    }

    /// Kinematic state at the reference configuration.
    pub fn reference_state(&self) -> DualArmState {
        self.cell.state(&self.q_ref)
    }

    /// One control period: task-priority motion (Eq. 11–12) plus the CMS/CDS stiffness update
    /// (Eq. 10), limited in speed and position (footnote 4); advances the internal reference by
    /// `dt`.
    pub fn tick(&mut self, input: &ControlInput) -> Result<ControlOutput> {
        validate::finite("q_measured", input.q_measured.as_slice())?;
        validate::finite("object_position", input.object_position.as_slice())?;
        validate::finite("k_desired", input.k_desired.as_slice())?;
        validate::finite("k_desired_rate", input.k_desired_rate.as_slice())?;
        let cfg = &self.config;
        let dt = cfg.dt();
        let state = self.cell.state(&self.q_ref);
        let k_joint = self.k_joint();
        let k_c = cartesian_stiffness(&state.j_rel, &k_joint, None)?;
        let e_k = stiffness_error(&k_c, &input.k_desired);
        let e_s = sym_vec(&(input.k_desired - k_c));

        // First and second tasks with CLIK feedback (Eq. 11–12).
        let object_error = input.object_position - state.t_world_obj.translation.vector;
        let relative_error =
            task_priority::relative_pose_error(&input.relative.pose, &state.t_obj_tool);
        let r1_dot = object_error * cfg.object_gain;
        let r2_dot = input.relative.twist + relative_error * cfg.relative_gain;
        let tasks = prioritized_velocity(&state, &r1_dot, &r2_dot, cfg.task_damping);

        // Third task: the stiffness update in the null space of both tasks (Eq. 9–10).
        let (ydot, stiffness_condition) = self.stiffness_step(input, &state, &tasks, &k_c, &e_s);
        let gamma_dot = ydot.fixed_rows::<NULL_DIM>(0).into_owned();
        let mut null_qdot = tasks.null_basis * gamma_dot;

        // Joint limits (footnote 4): a push away from near limits inside the same null space, the
        // tasks slowed to the speed cap, and the null-space step cut to what the limits allow.
        let push =
            limits::avoidance_push(&self.q_ref, &self.limits, cfg.limit_margin, cfg.limit_gain);
        let mut limit_active = push.iter().any(|p| *p != 0.0);
        if limit_active {
            null_qdot += tasks.null_basis * (tasks.null_basis.transpose() * push);
        }
        let task_scale = limits::task_speed_scale(&tasks.qdot, &self.limits);
        let task_qdot = tasks.qdot * task_scale;
        let share = limits::null_step_share(&self.q_ref, &task_qdot, &null_qdot, &self.limits, dt);
        limit_active |= share.position_bound;
        let s = share.share;
        let qdot = task_qdot + null_qdot * s;
        self.q_ref += qdot * dt;
        self.limits.clamp(&mut self.q_ref);

        let cms_saturated = self.cms_step(&ydot, s, dt);

        // Forward kinematics only: the measured pose needs no Jacobians.
        let (obj, tool) = self.cell.frames(&input.q_measured);
        let measured_relative_error =
            task_priority::relative_pose_error(&input.relative.pose, &(obj.inverse() * tool));
        Ok(ControlOutput {
            q_cmd: self.q_ref,
            qdot_cmd: qdot,
            k_joint: self.k_joint(),
            k_cms: self.k_cms,
            diagnostics: Diagnostics {
                k_c,
                e_k,
                e_s,
                object_error,
                relative_error,
                measured_relative_error,
                task_priority: Some(TaskPriorityDiagnostics {
                    task_rank: tasks.rank,
                    task_condition: tasks.condition,
                    stiffness_condition,
                    null_scale: s,
                    task_scale,
                    limit_active,
                    cms_saturated,
                }),
            },
        })
    }

    /// The third task's ẏ = [γ̇; k̇_cms] of Eq. 10 (zero in `fixed` mode) and the condition number
    /// of its J_y (NaN in `fixed` mode).
    fn stiffness_step(
        &self,
        input: &ControlInput,
        state: &DualArmState,
        tasks: &task_priority::TaskSolution,
        k_c: &Matrix6,
        e_s: &SymVec,
    ) -> (nalgebra::SVector<f64, Y_DIM>, f64) {
        let cfg = &self.config;
        if cfg.mode == Mode::Fixed {
            return (nalgebra::SVector::<f64, Y_DIM>::zeros(), f64::NAN);
        }
        let k_joint = self.k_joint();
        let mut active = [true; Y_DIM];
        if cfg.mode == Mode::CmsOnly {
            active[..NULL_DIM].fill(false);
        }
        let rates = RelativeJacobianRate::new(state);
        let scales = [self.cms.scales_of(0), self.cms.scales_of(1)];
        let j_y = cds::stiffness_jacobian(
            k_c,
            &state.j_rel,
            |n| rates.along(n),
            &k_joint,
            &tasks.null_basis,
            [&scales[0], &scales[1]],
            &active,
        );
        let rhs = cds::stiffness_update_target(
            &input.k_desired_rate,
            k_c,
            &state.j_rel,
            &rates.along(&tasks.qdot),
            &k_joint,
            e_s,
            cfg.k_ps,
        );
        // The posture term: γ̇* = Nᵀ (q_rest − q) / (1 s), held with weight w in Eq. 10's
        // least squares.
        let mut target = nalgebra::SVector::<f64, Y_DIM>::zeros();
        if cfg.mode == Mode::CdsCms && cfg.posture_weight > 0.0 {
            let back = tasks.null_basis.transpose() * (self.q_rest - self.q_ref);
            target.fixed_rows_mut::<NULL_DIM>(0).copy_from(&back);
        }
        cds::stiffness_update_with_prior(
            &j_y,
            &rhs,
            &active,
            cfg.stiffness_damping,
            if cfg.mode == Mode::CdsCms {
                cfg.posture_weight
            } else {
                0.0
            },
            &target,
        )
    }

    /// Integrates k̇_cms of `ydot`, cut to the null-space `share`, over `dt` within the profile's
    /// bounds (Eq. 8); whether a bound held it.
    fn cms_step(&mut self, ydot: &nalgebra::SVector<f64, Y_DIM>, share: f64, dt: f64) -> bool {
        let mut saturated = false;
        if self.config.mode != Mode::Fixed {
            for arm in 0..2 {
                let k = self.k_cms[arm] + ydot[NULL_DIM + arm] * share * dt;
                let clamped = self.cms.clamp(k);
                saturated |= clamped != k;
                self.k_cms[arm] = clamped;
            }
        }
        saturated
    }
}
