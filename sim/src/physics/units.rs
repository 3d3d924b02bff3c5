//! The rapier world's units, and every conversion to and from them: the one place where a mass,
//! an inertia, a stiffness, a force or a torque changes unit.
//!
//! Outside the physics everything is SI. Inside, lengths are in `1 / per_metre` m (millimetres by
//! default: `physics.length_unit = 1000`), masses in kg and times in s, so forces are in
//! kg·mm/s² = 10⁻³ N, torques and joint stiffnesses in kg·mm²/s² = 10⁻⁶ N·m, inertias in kg·mm².
//! The reason: parry's GJK/EPA tolerances are fixed f32 constants, which at metre scale report
//! spurious penetrations of a flat peg at millimetre clearance (docs/physics.md, "Contacts").
//! With `per_metre = 1` every conversion is exact and the world is the SI one.

use nalgebra::{Isometry3, Vector3};
use rapier3d::prelude::{Pose, Real, Rotation, Vector, glamx};

/// The unit system of one rapier world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    /// World length units per metre (1000: millimetres).
    pub per_metre: f64,
}

impl Units {
    /// A length in m as world units.
    pub fn length(&self, m: f64) -> Real {
        (m * self.per_metre) as Real
    }

    /// A world length as m.
    pub fn length_si(&self, l: Real) -> f64 {
        l as f64 / self.per_metre
    }

    /// An SI pose as a world pose.
    pub fn pose(&self, t: &Isometry3<f64>) -> Pose {
        let mut t = *t;
        t.translation.vector *= self.per_metre;
        let t32: Isometry3<f32> = t.cast();
        t32.into()
    }

    /// A world pose as an SI pose.
    pub fn pose_si(&self, p: &Pose) -> Isometry3<f64> {
        let t32: Isometry3<f32> = (*p).into();
        let mut t: Isometry3<f64> = t32.cast();
        t.translation.vector /= self.per_metre;
        t
    }

    /// A world point or displacement as m.
    pub fn point_si(&self, v: Vector) -> Vector3<f64> {
        Vector3::new(v.x as f64, v.y as f64, v.z as f64) / self.per_metre
    }

    /// An SI point or displacement (m) as world units.
    pub fn point(&self, v: &Vector3<f64>) -> Vector {
        let v = v * self.per_metre;
        Vector::new(v.x as Real, v.y as Real, v.z as Real)
    }

    /// A force in N as world units (kg·unit/s²).
    pub fn force(&self, f: &Vector3<f64>) -> Vector {
        self.point(f)
    }

    /// A world force (or impulse rate) as N.
    pub fn force_si(&self, f: &Vector3<f64>) -> Vector3<f64> {
        f / self.per_metre
    }

    /// A torque in N·m as world units (kg·unit²/s²).
    pub fn torque(&self, t: &Vector3<f64>) -> Vector {
        let t = t * (self.per_metre * self.per_metre);
        Vector::new(t.x as Real, t.y as Real, t.z as Real)
    }

    /// A joint stiffness (N·m/rad) or damping (N·m·s/rad) as world units.
    pub fn joint_gain(&self, k: f64) -> Real {
        (k * self.per_metre * self.per_metre) as Real
    }

    /// A moment of inertia (kg·m²) as world units; also what a joint-space inertia scales by.
    pub fn inertia(&self, i: f64) -> f64 {
        i * self.per_metre * self.per_metre
    }

    /// A world moment of inertia as kg·m².
    pub fn inertia_si(&self, i: f64) -> f64 {
        i / (self.per_metre * self.per_metre)
    }

    /// A density in kg/m³ as kg/unit³.
    pub fn density(&self, rho: f64) -> Real {
        (rho / (self.per_metre * self.per_metre * self.per_metre)) as Real
    }

    /// Gravity along −z, in world units.
    pub fn gravity(&self, g: f64) -> Vector {
        Vector::new(0.0, 0.0, (-g * self.per_metre) as Real)
    }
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
