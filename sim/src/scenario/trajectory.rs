//! The relative trajectory of the tool in Σ_obj: hold at the start pose, then move along −axis of
//! the hole to the final depth with a quintic (zero velocity and acceleration at both ends) timing,
//! turning a rectangular peg's roll back to its hole's on the way.

use cdsim_controller::Vector6;
use cdsim_controller::controller::RelativeTarget;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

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
    /// The start's roll about the axis the stroke turns back (rad; 0: none).
    pub roll: f64,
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
            roll: 0.0,
        }
    }

    /// The same stroke turning the tool by `−roll` about the axis (about the tip) on the same
    /// timing, so that a rectangular peg's section arrives square to its hole's.
    pub fn unrolling(self, roll: f64) -> Self {
        Self { roll, ..self }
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
        if self.roll == 0.0 {
            return RelativeTarget {
                pose: Translation3::from(offset) * self.start,
                twist: Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0),
            };
        }
        let turn = UnitQuaternion::from_scaled_axis(-self.axis * (self.roll * s));
        let w = -self.axis * (self.roll * ds);
        let start = Isometry3::from_parts(self.start.translation, turn * self.start.rotation);
        RelativeTarget {
            pose: Translation3::from(offset) * start,
            twist: Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z),
        }
    }
}
