#![allow(dead_code)]
//! Test fixtures: the shipped URDF, a facing dual-arm cell, a deterministic random source.

use std::path::PathBuf;

use cdsim_controller::{ArmVector, CellVector, DualArmCell, SerialChain};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

pub fn urdf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/urdf/kuka_lwr4.urdf")
}

pub fn lwr() -> SerialChain {
    SerialChain::from_urdf_file(urdf_path(), "lwr_base_link", "lwr_flange").expect("shipped URDF")
}

/// Bases 1.1 m apart facing each other, an offset object and tool frame (non-trivial rotations,
/// so that frame mistakes show).
pub fn cell() -> DualArmCell {
    let arm = lwr();
    DualArmCell {
        arm_a: arm.clone(),
        arm_b: arm,
        t_world_base_a: Isometry3::identity(),
        t_world_base_b: Isometry3::from_parts(
            Translation3::new(1.1, 0.02, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::PI),
        ),
        t_flange_obj: Isometry3::from_parts(
            Translation3::new(0.01, -0.02, 0.08),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
        ),
        t_flange_tool: Isometry3::from_parts(
            Translation3::new(0.0, 0.01, 0.12),
            UnitQuaternion::from_euler_angles(-0.1, 0.4, 0.2),
        ),
    }
}

/// A small deterministic generator (64-bit LCG), so that "random" configurations are reproducible.
pub struct Lcg(pub u64);

impl Lcg {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }

    pub fn arm(&mut self) -> ArmVector {
        ArmVector::from_fn(|_, _| self.uniform(-1.5, 1.5))
    }

    pub fn cell(&mut self) -> CellVector {
        CellVector::from_fn(|_, _| self.uniform(-1.5, 1.5))
    }

    pub fn vec3(&mut self) -> Vector3<f64> {
        Vector3::new(
            self.uniform(-1.0, 1.0),
            self.uniform(-1.0, 1.0),
            self.uniform(-1.0, 1.0),
        )
    }
}

/// Twist-like difference of two poses, `[Δp; log(R₊ R₋ᵀ)]`, both in the same frame.
pub fn pose_delta(plus: &Isometry3<f64>, minus: &Isometry3<f64>) -> nalgebra::Vector6<f64> {
    let dp = plus.translation.vector - minus.translation.vector;
    let dr = (plus.rotation * minus.rotation.inverse()).scaled_axis();
    nalgebra::Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}
