//! Joint limits (paper footnote 4: Eq. 12 "accommodates additional subtasks such as joint and
//! torque limit avoidance"). Three rules, applied in this order each tick:
//!
//! 1. [`avoidance_push`]: within `margin` of a position limit, a joint velocity pushing away from
//!    it, growing linearly to `gain` at the limit; the controller projects it into the null space
//!    of both tasks, so it disturbs neither.
//! 2. [`task_speed_scale`]: if the two tasks alone ask a joint to exceed its speed cap, both are
//!    slowed by one common factor (reported), never clipped joint by joint.
//! 3. [`null_step_share`]: the largest share s ∈ [0, 1] of the null-space step that keeps every
//!    joint inside its speed cap and its position limits after one period.
//!
//! No joint is clamped or frozen except by [`JointBounds::clamp`], a last guard against rounding.

use crate::{CELL_DOF, CellVector, DualArmCell, Error, Result};

/// Position limits and speed caps of the 14 joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointBounds {
    /// Lower position limits (rad).
    pub lower: CellVector,
    /// Upper position limits (rad).
    pub upper: CellVector,
    /// Speed caps (rad/s): the URDF's velocity limits, capped at the controller's.
    pub speed: CellVector,
}

impl JointBounds {
    /// The URDF limits of both arms, every speed capped at `max_joint_speed`.
    pub fn of(cell: &DualArmCell, max_joint_speed: f64) -> Self {
        let (la, ua) = cell.arm_a.position_limits();
        let (lb, ub) = cell.arm_b.position_limits();
        let (va, vb) = (cell.arm_a.velocity_limits(), cell.arm_b.velocity_limits());
        let pick = |a: &[f64; 7], b: &[f64; 7]| {
            CellVector::from_fn(|i, _| if i < 7 { a[i] } else { b[i - 7] })
        };
        Self {
            lower: pick(&la, &lb),
            upper: pick(&ua, &ub),
            speed: pick(&va, &vb).map(|v| v.min(max_joint_speed)),
        }
    }

    /// Rejects a configuration outside the position limits, naming `field` and the joint.
    pub fn contains(&self, field: &str, q: &CellVector) -> Result<()> {
        for i in 0..CELL_DOF {
            if q[i] < self.lower[i] || q[i] > self.upper[i] {
                return Err(Error::Invalid {
                    field: field.into(),
                    message: format!(
                        "joint {i} at {:.4} rad is outside its limits [{:.4}, {:.4}]",
                        q[i], self.lower[i], self.upper[i]
                    ),
                });
            }
        }
        Ok(())
    }

    /// Clamps `q` into the position limits.
    pub fn clamp(&self, q: &mut CellVector) {
        for i in 0..CELL_DOF {
            q[i] = q[i].clamp(self.lower[i], self.upper[i]);
        }
    }
}

/// Rule 1: the limit-avoidance joint velocity at `q` (rad/s), zero outside the margins.
pub fn avoidance_push(q: &CellVector, bounds: &JointBounds, margin: f64, gain: f64) -> CellVector {
    let mut push = CellVector::zeros();
    let m = margin;
    for i in 0..CELL_DOF {
        let to_lower = q[i] - bounds.lower[i];
        let to_upper = bounds.upper[i] - q[i];
        push[i] = gain * (((m - to_lower) / m).max(0.0) - ((m - to_upper) / m).max(0.0));
    }
    push
}

/// Rule 2: the factor (≤ 1) that brings the task velocity within every speed cap.
pub fn task_speed_scale(task_qdot: &CellVector, bounds: &JointBounds) -> f64 {
    let mut scale: f64 = 1.0;
    for i in 0..CELL_DOF {
        if task_qdot[i].abs() > bounds.speed[i] {
            scale = scale.min(bounds.speed[i] / task_qdot[i].abs());
        }
    }
    scale
}

/// Result of [`null_step_share`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NullStepShare {
    /// Share s ∈ [0, 1] of the null-space step to take.
    pub share: f64,
    /// A position limit (not a speed cap) set the share.
    pub position_bound: bool,
}

/// Rule 3: the largest share s ∈ [0, 1] such that `task_qdot + s·null_qdot` keeps every joint
/// within its speed cap and, after one period `dt`, inside its position limits.
pub fn null_step_share(
    q: &CellVector,
    task_qdot: &CellVector,
    null_qdot: &CellVector,
    bounds: &JointBounds,
    dt: f64,
) -> NullStepShare {
    let mut s: f64 = 1.0;
    let mut position_bound = false;
    for i in 0..CELL_DOF {
        let n = null_qdot[i];
        if n == 0.0 {
            continue;
        }
        let t = task_qdot[i];
        let to_upper = (bounds.upper[i] - q[i]) / dt;
        let to_lower = (bounds.lower[i] - q[i]) / dt;
        let hi = bounds.speed[i].min(to_upper);
        let lo = (-bounds.speed[i]).max(to_lower);
        let bound = if n > 0.0 { (hi - t) / n } else { (lo - t) / n };
        let bound = bound.max(0.0);
        if bound < s {
            s = bound;
            position_bound |= if n > 0.0 {
                to_upper < bounds.speed[i]
            } else {
                to_lower > -bounds.speed[i]
            };
        }
    }
    NullStepShare {
        share: s,
        position_bound,
    }
}
