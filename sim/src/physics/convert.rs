//! Crossing the f32 boundary: rapier works in f32, the controller and the metrics in f64.

use nalgebra::Isometry3;
use rapier3d::prelude::{Pose, Rotation, glamx};

/// f64 isometry → rapier pose.
pub fn to_pose(t: &Isometry3<f64>) -> Pose {
    let t32: Isometry3<f32> = t.cast();
    t32.into()
}

/// rapier pose → f64 isometry.
pub fn from_pose(p: &Pose) -> Isometry3<f64> {
    let t32: Isometry3<f32> = (*p).into();
    t32.cast()
}

/// rapier rotation → f64 rotation matrix.
pub fn rotation_matrix(q: Rotation) -> nalgebra::Matrix3<f64> {
    mat3(glamx::Mat3::from_quat(q))
}

/// glam 3×3 → f64 matrix.
pub fn mat3(m: glamx::Mat3) -> nalgebra::Matrix3<f64> {
    let c = m.to_cols_array();
    nalgebra::Matrix3::from_column_slice(&c.map(|v| v as f64))
}
