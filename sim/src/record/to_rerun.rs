//! From the simulation's f64 types to Rerun's f32 ones, the palette, and the stiffness ellipsoid.

use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Desired stiffness (ellipsoid, dashed ellipses).
pub const RED: [u8; 4] = [230, 40, 40, 255];
/// Realised stiffness.
pub const DARK: [u8; 4] = [30, 30, 30, 255];
/// Arm links.
pub const GREY: [u8; 4] = [170, 170, 180, 255];
/// The block.
pub const BLOCK: [u8; 4] = [180, 180, 200, 255];
/// The peg.
pub const PEG: [u8; 4] = [120, 120, 140, 255];
/// Contact forces on the peg.
pub const ORANGE: [u8; 4] = [255, 140, 0, 255];
/// The F/T force.
pub const BLUE: [u8; 4] = [0, 150, 255, 255];

pub fn quat(r: &UnitQuaternion<f64>) -> rerun::Quaternion {
    let q = r.cast::<f32>();
    rerun::Quaternion::from_xyzw([q.i, q.j, q.k, q.w])
}

pub fn v3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

pub fn transform(t: &Isometry3<f64>) -> rerun::Transform3D {
    rerun::Transform3D::from_translation_rotation(v3(&t.translation.vector), quat(&t.rotation))
}

/// Eigen-decomposition of a translational stiffness as ellipsoid half sizes and orientation.
pub fn ellipsoid_axes(k_trans: &Matrix3<f64>, scale: f64) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let eig = k_trans.symmetric_eigen();
    let mut v = eig.eigenvectors;
    if v.determinant() < 0.0 {
        let c = -v.column(2);
        v.set_column(2, &c);
    }
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(v));
    (eig.eigenvalues.map(|e| e.max(0.0) * scale), r)
}
