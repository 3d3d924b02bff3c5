//! The posture term (`controller.posture_weight`, λ): Eq. 12's third term becomes
//! N (γ̇ + λ Nᵀ (q_rest − q)). Pinned where CDS has nothing to do (K_des = K_c, e_s = 0, no task
//! motion), so the whole null-space step is the pull.

mod common;

use approx::assert_relative_eq;
use cdsim_controller::cms::CmsProfile;
use cdsim_controller::controller::{
    CdsController, ControlInput, ControllerConfig, Mode, RelativeTarget,
};
use cdsim_controller::stiffness::cartesian_stiffness;
use cdsim_controller::task_priority::prioritized_velocity;
use cdsim_controller::{CellVector, Matrix6, Vector6};
use nalgebra::Vector3;

fn q0() -> CellVector {
    CellVector::from_column_slice(&[
        0.02, 0.008, -0.02, 1.73, 0.001, 0.156, -0.001, -0.01, -0.002, 0.01, 1.72, 0.0, 0.156, 0.0,
    ])
}

/// One tick at `q` with K_des the K_c there and the task targets where the arms are.
fn step(lambda: f64, q: &CellVector, rest: &CellVector) -> (CellVector, CellVector) {
    let cell = common::cell();
    let config = ControllerConfig {
        mode: Mode::CdsCms,
        posture_weight: lambda,
        ..Default::default()
    };
    let k0 = CmsProfile::default().joint_stiffness(&[800.0, 800.0]);
    let mut c = CdsController::new(cell.clone(), config, q, &k0).unwrap();
    c.set_posture_target(rest).unwrap();
    let s = cell.state(q);
    let input = ControlInput {
        q_measured: *q,
        object_position: s.t_world_obj.translation.vector,
        relative: RelativeTarget {
            pose: s.t_obj_tool,
            twist: Vector6::zeros(),
        },
        k_desired: cartesian_stiffness(&s.j_rel, &c.k_joint(), None).unwrap(),
        k_desired_rate: Matrix6::zeros(),
    };
    let out = c.tick(&input).unwrap();
    let n = prioritized_velocity(&s, &Vector3::zeros(), &Vector6::zeros(), 1e-6).null_basis;
    let expected = n * (n.transpose() * ((rest - q) * lambda));
    (out.qdot_cmd, expected)
}

#[test]
fn the_posture_term_is_lambda_times_the_null_space_projection_of_the_way_back() {
    let rest = q0();
    let mut q = rest;
    for (i, d) in [0.05, -0.04, 0.03, 0.02, -0.05, 0.04, 0.03]
        .iter()
        .enumerate()
    {
        q[i] += d;
        q[7 + i] -= d;
    }
    let (qdot, expected) = step(5.0, &q, &rest);
    assert!(
        expected.norm() > 1e-3,
        "the pull must be measurable: {}",
        expected.norm()
    );
    assert_relative_eq!(qdot, expected, epsilon = 1e-6 * expected.norm().max(1.0));
    // λ = 0 is the paper's controller: nothing moves here.
    let (still, _) = step(0.0, &q, &rest);
    assert!(
        still.norm() < 1e-6 * expected.norm().max(1.0),
        "{}",
        still.norm()
    );
}

#[test]
fn a_negative_or_unstable_posture_weight_is_refused_by_name() {
    for bad in [-1.0, f64::NAN, 2000.0] {
        let config = ControllerConfig {
            posture_weight: bad,
            ..Default::default()
        };
        let e = config.check().unwrap_err().to_string();
        assert!(e.contains("controller.posture_weight"), "{e}");
    }
}
