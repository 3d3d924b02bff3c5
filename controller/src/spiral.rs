//! Spiral search, the industry's baseline for peg-in-hole under position uncertainty: approach
//! along the nominal hole axis pushing with a set axial force; when the tip stalls in contact
//! short of the hole, move it on an Archimedean spiral across the axis (constant path speed,
//! pitch below the capture width of clearance plus chamfer), still pushing, until it drops into
//! the hole; then insert along the axis, compliantly; give up past a radius or a time.
//!
//! The motion is tracked by the paper's task-priority scheme (Eq. 11–12: the object held, the
//! tool's relative pose second) inside [`CdsController`], whose relative target this controller
//! moves. Its stiffness is `fixed` (the scenario's K_J) or `cds` (the paper's CDS/CMS shaping
//! K_c towards K_des underneath the same search), in both cases scaled up by
//! `joint_stiffness_scale` while searching (the tip must follow the spiral against friction)
//! and back to compliant once it dropped in.
//!
//! The push is a force rule on the springs: the target tip is kept at most `push_n / k_axial`
//! beyond the measured tip along the axis, k_axial the axial entry of K_c (Eq. 3) at the start,
//! so the springs press with at most `push_n`; the target advances at `approach_speed` until
//! that bound holds it.

use nalgebra::{Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::controller::{CdsController, ControlInput, ControlOutput, RelativeTarget};
use crate::interface::{Controller, Diagnostics, JointCommand, Measurement};
use crate::{Error, Matrix6, Result, Vector6};

/// `[controller.spiral_search]`: the search's thresholds (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpiralParams {
    /// `fixed` (the scenario's K_J × `joint_stiffness_scale`) or `cds` (the paper's CDS/CMS
    /// underneath, shaping K_c towards the scenario's K_des).
    pub stiffness: SpiralStiffness,
    /// K_J times this while approaching and searching (with either stiffness): the spiral needs
    /// the tip to follow it across the face against friction (μ·push), so a lateral K_c well above
    /// μ·push / pitch. Once the tip dropped in, the insertion runs on the unscaled K_J, compliant
    /// again, as the bore needs.
    pub joint_stiffness_scale: f64,
    /// Largest axial force the springs press with while approaching and searching (N).
    pub push_n: f64,
    /// … and while inserting, against the bore's friction (N).
    pub insert_push_n: f64,
    /// Speed of the target along the axis while approaching and inserting (m/s).
    pub approach_speed: f64,
    /// A stall: the tip advanced less than `stall_progress` (m) …
    pub stall_progress: f64,
    /// … in `stall_time` (s) while pushing (the spring compressed by at least half the push).
    pub stall_time: f64,
    /// Radial growth of the spiral per turn (m).
    pub pitch: f64,
    /// Path speed of the tip on the spiral (m/s).
    pub spiral_speed: f64,
    /// A stall shallower than this below the mouth (m) starts the spiral (the tip is on the
    /// face or the chamfer); a deeper one is a jam inside the bore, where a spiral cannot help.
    pub search_depth: f64,
    /// The tip dropped into the hole: it advanced this far (m) past where it stalled.
    pub drop_depth: f64,
    /// Give up past this spiral radius (m) …
    pub max_radius: f64,
    /// … or after this long searching (s).
    pub max_search_time: f64,
}

/// The stiffness under the search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SpiralStiffness {
    #[default]
    Fixed,
    Cds,
}

impl Default for SpiralParams {
    fn default() -> Self {
        Self {
            stiffness: SpiralStiffness::Fixed,
            joint_stiffness_scale: 10.0,
            push_n: 3.0,
            insert_push_n: 10.0,
            approach_speed: 0.02,
            stall_progress: 1e-4,
            stall_time: 0.2,
            pitch: 0.0008,
            spiral_speed: 0.01,
            search_depth: 0.002,
            drop_depth: 0.0005,
            max_radius: 0.005,
            max_search_time: 4.0,
        }
    }
}

impl SpiralParams {
    /// Rejects non-finite and non-positive thresholds, naming the field under `prefix`.
    pub fn check(&self, prefix: &str) -> Result<()> {
        for (name, v) in [
            ("joint_stiffness_scale", self.joint_stiffness_scale),
            ("push_n", self.push_n),
            ("insert_push_n", self.insert_push_n),
            ("approach_speed", self.approach_speed),
            ("stall_progress", self.stall_progress),
            ("stall_time", self.stall_time),
            ("pitch", self.pitch),
            ("spiral_speed", self.spiral_speed),
            ("search_depth", self.search_depth),
            ("drop_depth", self.drop_depth),
            ("max_radius", self.max_radius),
            ("max_search_time", self.max_search_time),
        ] {
            crate::validate::positive(&format!("{prefix}{name}"), &[v])?;
        }
        Ok(())
    }
}

/// Where the search is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Moving along the nominal axis towards and into the hole.
    Approach,
    /// Stalled short of the hole: on the spiral since `since` (s), stalled at `depth` (m).
    Spiral { since: f64, depth: f64 },
    /// Dropped in: inserting along the axis from the lateral offset where it dropped.
    Insert,
    /// Gave up (radius or time): holding where it is.
    GaveUp,
}

/// The spiral search on a dual-arm cell, around [`CdsController`]'s task-priority tracking.
#[derive(Clone, Debug)]
pub struct SpiralSearch {
    tracker: CdsController,
    params: SpiralParams,
    /// Nominal hole axis in Σ_obj (opening direction) and two unit vectors across it.
    axis: Vector3<f64>,
    across: [Vector3<f64>; 2],
    /// The start relative pose (its orientation is held).
    start: nalgebra::Isometry3<f64>,
    object_position: Vector3<f64>,
    k_desired: Matrix6,
    /// Axial stiffness of K_c at the start (N/m), unscaled: the push's spring.
    k_axial: f64,
    /// The target's axial coordinate (m, along `axis`) and lateral offset (m, in `across`).
    target_axial: f64,
    lateral: [f64; 2],
    /// The deepest target depth the task asks for (m below the mouth).
    final_depth: f64,
    phase: Phase,
    theta: f64,
    /// Measured depths of the last `stall_time`, for the stall test.
    depths: std::collections::VecDeque<f64>,
    last: Option<ControlOutput>,
}

impl SpiralSearch {
    /// The search with `tracker` (a [`CdsController`] at the start, in `fixed` or `cds_cms` mode
    /// by `params.stiffness`), the nominal hole `axis` in Σ_obj, the start relative pose, where
    /// the object is held, K_des, and the task's final depth below the mouth (m).
    pub fn new(
        tracker: CdsController,
        params: SpiralParams,
        axis: Vector3<f64>,
        final_depth: f64,
        object_position: Vector3<f64>,
        k_desired: Matrix6,
    ) -> Result<Self> {
        params.check("controller.spiral_search.")?;
        crate::validate::finite("final_depth", &[final_depth])?;
        let axis = axis.normalize();
        let helper = if axis.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = axis.cross(&helper).normalize();
        let v = axis.cross(&u);
        let state = tracker.reference_state();
        let k_c = crate::stiffness::cartesian_stiffness(&state.j_rel, &tracker.k_joint(), None)?;
        let k_axial = (axis.transpose() * k_c.fixed_view::<3, 3>(0, 0) * axis)[(0, 0)];
        if !(k_axial.is_finite() && k_axial > 0.0) {
            return Err(Error::Invalid {
                field: "controller.spiral_search".into(),
                message: format!("the axial stiffness at the start is {k_axial} N/m"),
            });
        }
        let start = state.t_obj_tool;
        let along = start.translation.vector.dot(&axis);
        Ok(Self {
            tracker,
            params,
            axis,
            across: [u, v],
            start,
            object_position,
            k_desired,
            k_axial,
            target_axial: along,
            lateral: [0.0; 2],
            final_depth,
            phase: Phase::Approach,
            theta: 0.0,
            depths: std::collections::VecDeque::new(),
            last: None,
        })
    }

    /// Where the search is.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The axial stiffness the push is computed with now (N/m).
    pub fn k_axial(&self) -> f64 {
        self.k_axial * self.scale()
    }

    /// The push now (N): `insert_push_n` once the tip dropped in, `push_n` before.
    fn push(&self) -> f64 {
        match self.phase {
            Phase::Insert => self.params.insert_push_n,
            _ => self.params.push_n,
        }
    }

    /// The factor on K_J now: `joint_stiffness_scale` until the tip dropped in, 1 after.
    fn scale(&self) -> f64 {
        match self.phase {
            Phase::Insert => 1.0,
            _ => self.params.joint_stiffness_scale,
        }
    }

    fn advance(&mut self, t: f64, dt: f64, measured: &nalgebra::Isometry3<f64>) {
        let p = &self.params;
        let tip = measured.translation.vector;
        let depth = -tip.dot(&self.axis);
        let reference = self.tracker.reference_state().t_obj_tool.translation.vector;
        let k_axial = self.k_axial();
        let push = self.push();
        let pushing = depth - (-reference.dot(&self.axis)) < -0.5 * push / k_axial;
        let window = ((p.stall_time / dt).round() as usize).max(1);
        self.depths.push_back(depth);
        if self.depths.len() > window + 1 {
            self.depths.pop_front();
        }
        let stalled = self.depths.len() > window
            && depth - self.depths[0] < p.stall_progress
            && pushing
            && depth < self.final_depth;
        match self.phase {
            Phase::Approach if stalled && depth < p.search_depth => {
                self.phase = Phase::Spiral { since: t, depth };
                self.theta = 0.0;
            }
            // Straight in, past where a search would start: inserting.
            Phase::Approach if depth > p.search_depth => self.phase = Phase::Insert,
            Phase::Spiral { since, depth: d0 } => {
                let r = p.pitch * self.theta / std::f64::consts::TAU;
                if depth > d0 + p.drop_depth {
                    // Dropped in: hold the lateral offset where the tip is now.
                    let off = tip - self.axis * tip.dot(&self.axis);
                    self.lateral = [off.dot(&self.across[0]), off.dot(&self.across[1])];
                    self.phase = Phase::Insert;
                } else if r > p.max_radius || t - since > p.max_search_time {
                    self.phase = Phase::GaveUp;
                } else {
                    // Constant path speed: ds = √(r² + (pitch/2π)²) dθ.
                    let b = p.pitch / std::f64::consts::TAU;
                    self.theta += p.spiral_speed * dt / (r * r + b * b).sqrt();
                    let r = b * self.theta;
                    self.lateral = [r * self.theta.cos(), r * self.theta.sin()];
                }
            }
            _ => {}
        }
        // The push: the target advances at the approach speed while the springs are compressed
        // by less than push/k along the axis; beyond, it is held at push/k past the tip.
        let compression = (-reference.dot(&self.axis)) - depth;
        let floor = -self.final_depth;
        if self.phase != Phase::GaveUp {
            let (k_axial, push) = (self.k_axial(), self.push());
            self.target_axial = if compression < push / k_axial {
                self.target_axial - p.approach_speed * dt
            } else {
                tip.dot(&self.axis) - push / k_axial
            }
            .max(floor);
        }
    }
}

impl Controller for SpiralSearch {
    fn name(&self) -> &str {
        "spiral_search"
    }

    fn tick(&mut self, m: &Measurement) -> Result<JointCommand> {
        let dt = self.tracker.config().dt();
        let (obj, tool) = self.tracker.cell().frames(&m.q);
        self.advance(m.t, dt, &(obj.inverse() * tool));
        let [a, b] = self.across;
        let position = self.axis * self.target_axial + a * self.lateral[0] + b * self.lateral[1];
        let input = ControlInput {
            q_measured: m.q,
            object_position: self.object_position,
            relative: RelativeTarget {
                pose: Translation3::from(position)
                    * nalgebra::Isometry3::from_parts(
                        Translation3::identity(),
                        self.start.rotation,
                    ),
                twist: Vector6::zeros(),
            },
            k_desired: self.k_desired,
            k_desired_rate: Matrix6::zeros(),
        };
        let out = self.tracker.tick(&input)?;
        self.last = Some(out);
        let mut command = out.command();
        command.k_joint *= self.scale();
        Ok(command)
    }

    fn diagnostics(&self) -> Option<&Diagnostics> {
        self.last.as_ref().map(|o| &o.diagnostics)
    }

    fn k_cms(&self) -> Option<[f64; 2]> {
        Some(self.tracker.k_cms())
    }

    /// The search's state: `phase` (0 approach, 1 spiral, 2 insert, 3 gave up), the spiral's
    /// `radius_m`, the target's `target_depth_m` and the push's `k_axial_n_per_m`.
    fn report(&self, record: &mut dyn FnMut(&'static str, f64)) {
        let phase = match self.phase {
            Phase::Approach => 0.0,
            Phase::Spiral { .. } => 1.0,
            Phase::Insert => 2.0,
            Phase::GaveUp => 3.0,
        };
        record("phase", phase);
        record(
            "radius_m",
            self.params.pitch * self.theta / std::f64::consts::TAU,
        );
        record("target_depth_m", -self.target_axial);
        record("k_axial_n_per_m", self.k_axial());
    }
}
