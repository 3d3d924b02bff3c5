//! Finds the initial postures of the shipped scenarios: arm A puts the hole mouth at a world pose,
//! arm B puts the peg tip on the hole axis at the approach distance. Prints TOML-ready q_init.
//!
//! Many deterministic IK starts are tried; the solution kept has the largest joint-limit margin
//! among those within 0.3 rad of the best margin, then the one closest to an elbow-bent posture.
//!
//! `cargo run --release -p cdsim-controller --example place_cell`

use std::f64::consts::PI;

use cdsim_controller::ik::{self, IkOptions};
use cdsim_controller::{ArmVector, SerialChain};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

fn pose(p: Vector3<f64>, r: Matrix3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
    )
}

fn fmt(q: &ArmVector) -> String {
    q.iter()
        .map(|v| format!("{v:.10}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Best IK solution for one arm over many starts.
fn place(chain: &SerialChain, target: &Isometry3<f64>, what: &str) -> (ArmVector, f64) {
    let (lo, hi) = chain.position_limits();
    let natural = ArmVector::from_column_slice(&[0.0, -0.4, 0.0, 1.6, 0.0, -0.6, 0.0]);
    let mut state = 12345u64;
    let mut uniform = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut found: Vec<(ArmVector, f64)> = Vec::new();
    for _ in 0..300 {
        let q0 = ArmVector::from_fn(|i, _| lo[i] * 0.8 + (hi[i] - lo[i]) * 0.8 * uniform());
        if let Ok(q) = ik::solve(chain, target, &q0, &q0, &IkOptions::default(), what) {
            let margin = (0..7)
                .map(|i| (q[i] - lo[i]).min(hi[i] - q[i]))
                .fold(f64::INFINITY, f64::min);
            found.push((q, margin));
        }
    }
    let best = found.iter().map(|f| f.1).fold(f64::NEG_INFINITY, f64::max);
    found
        .into_iter()
        .filter(|f| f.1 > best - 0.3)
        .min_by(|a, b| (a.0 - natural).norm().total_cmp(&(b.0 - natural).norm()))
        .unwrap_or_else(|| panic!("{what}: no start reached the pose"))
}

fn main() {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/urdf/kuka_lwr4.urdf");
    let chain = SerialChain::from_urdf_file(urdf, "lwr_base_link", "lwr_flange").unwrap();
    let t_world_base_b = Isometry3::from_parts(
        Translation3::new(1.1, 0.0, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, PI),
    );
    let t_flange_tool = Isometry3::translation(0.0, 0.0, 0.096);
    let mouth = Vector3::new(0.52, 0.0, 0.65);
    let approach = 0.02;
    // Every hole opens towards +x of the world (arm B); the peg points along −x, its x axis down.
    let r_world_tool = Matrix3::from_columns(&[-Vector3::z(), -Vector3::y(), -Vector3::x()]);
    let cases = [
        // name, R_world_obj (columns = Σ_obj axes in the world), T_flange_obj translation
        // hole_x: the flange faces sideways (+y); with it facing up, joint 6 ends 10° from its limit.
        (
            "hole_x",
            Matrix3::from_columns(&[Vector3::x(), -Vector3::z(), Vector3::y()]),
            Vector3::new(0.03, 0.0, 0.03),
        ),
        (
            "hole_y",
            Matrix3::from_columns(&[Vector3::y(), Vector3::x(), -Vector3::z()]),
            Vector3::new(0.0, 0.03, 0.03),
        ),
        (
            "hole_z",
            Matrix3::from_columns(&[-Vector3::z(), Vector3::y(), Vector3::x()]),
            Vector3::new(0.0, 0.0, 0.06),
        ),
    ];
    for (name, r_world_obj, flange_obj) in cases {
        let t_world_obj = pose(mouth, r_world_obj);
        let t_base_a_flange = t_world_obj
            * Isometry3::from_parts(flange_obj.into(), UnitQuaternion::identity()).inverse();
        let t_world_tool = pose(mouth + Vector3::x() * approach, r_world_tool);
        let t_base_b_flange = t_world_base_b.inverse() * t_world_tool * t_flange_tool.inverse();
        let (qa, ma) = place(&chain, &t_base_a_flange, "arm A");
        let (qb, mb) = place(&chain, &t_base_b_flange, "arm B");
        println!(
            "# {name}: joint-limit margins A {:.1}°, B {:.1}°",
            ma.to_degrees(),
            mb.to_degrees()
        );
        println!("arm_a.q_init = [{}]", fmt(&qa));
        println!("arm_b.q_init = [{}]", fmt(&qb));
    }
}
