//! The relative trajectory of the tool in Σ_obj: hold at the start pose, then move along −axis of
//! the hole to the final depth with a quintic (zero velocity and acceleration at both ends) timing.

use cdsim_controller::Vector6;
use cdsim_controller::controller::RelativeTarget;
use nalgebra::{Isometry3, Translation3, Vector3};

use crate::scenario::tables::TaskSpec;

/// Hold, then a straight insertion stroke along the hole axis.
#[derive(Clone, Copy, Debug)]
pub struct InsertionTrajectory {
    /// `T_obj_tool` at the start.
    pub start: Isometry3<f64>,
    /// Unit hole axis in Σ_obj (the opening direction; the peg moves along −axis).
    pub axis: Vector3<f64>,
    /// Start of the stroke (s).
    pub t_start: f64,
    /// Duration of the stroke (s).
    pub duration: f64,
    /// Length of the stroke (m).
    pub travel: f64,
}

impl InsertionTrajectory {
    /// From the start pose to `task.depth` below the mouth; the stroke starts after `task.hold`.
    pub fn new(start: Isometry3<f64>, axis: Vector3<f64>, task: &TaskSpec) -> Self {
        let axis = axis.normalize();
        Self {
            start,
            axis,
            t_start: task.hold,
            duration: task.insertion_time,
            travel: start.translation.vector.dot(&axis) + task.depth,
        }
    }

    /// Time at which the stroke ends.
    pub fn t_end(&self) -> f64 {
        self.t_start + self.duration
    }

    /// The desired pose and twist at time `t`.
    pub fn sample(&self, t: f64) -> RelativeTarget {
        let u = ((t - self.t_start) / self.duration).clamp(0.0, 1.0);
        let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        let ds = if (0.0..=1.0).contains(&((t - self.t_start) / self.duration)) {
            30.0 * u * u * (1.0 - u) * (1.0 - u) / self.duration
        } else {
            0.0
        };
        let offset = -self.axis * (self.travel * s);
        let v = -self.axis * (self.travel * ds);
        RelativeTarget {
            pose: Translation3::from(offset) * self.start,
            twist: Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0),
        }
    }
}
