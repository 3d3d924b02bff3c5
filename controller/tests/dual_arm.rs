//! The relative Jacobian (Eq. 1) and its derivatives against finite differences of the relative pose.

mod common;

use approx::assert_relative_eq;
use cdsim_controller::dual_arm::{RelativeJacobianRate, split};
use cdsim_controller::{ARM_DOF, CELL_DOF, CellVector, DualArmState, RelativeJacobian, kinematics};
use common::{Lcg, cell, pose_delta};
use nalgebra::Vector3;

const H: f64 = 1e-6;

#[test]
fn relative_jacobian_matches_finite_differences_of_relative_pose() {
    let cell = cell();
    let mut rng = Lcg(3);
    for _ in 0..5 {
        let q = rng.cell();
        let s = cell.state(&q);
        let mut fd = RelativeJacobian::zeros();
        for k in 0..CELL_DOF {
            let mut qp = q;
            let mut qm = q;
            qp[k] += H;
            qm[k] -= H;
            // Both poses are in Σ_obj: Δp is the change of the tool origin's Σ_obj coordinates and
            // log(R₊R₋ᵀ) the relative rotation expressed in Σ_obj.
            let d = pose_delta(&cell.state(&qp).t_obj_tool, &cell.state(&qm).t_obj_tool);
            fd.set_column(k, &(d / (2.0 * H)));
        }
        assert_relative_eq!(s.j_rel, fd, epsilon = 1e-8);
    }
}

#[test]
fn relative_jacobian_derivatives_match_finite_differences() {
    let cell = cell();
    let mut rng = Lcg(5);
    for _ in 0..4 {
        let q = rng.cell();
        let s = cell.state(&q);
        let dj = cell.relative_jacobian_derivatives(&s);
        for (k, djk) in dj.iter().enumerate() {
            let mut qp = q;
            let mut qm = q;
            qp[k] += H;
            qm[k] -= H;
            let fd = (cell.state(&qp).j_rel - cell.state(&qm).j_rel) / (2.0 * H);
            assert_relative_eq!(*djk, fd, epsilon = 1e-7);
        }
    }
}

#[test]
fn relative_jacobian_rate_is_the_derivative_along_the_joint_velocity() {
    let cell = cell();
    let mut rng = Lcg(6);
    for _ in 0..4 {
        let q = rng.cell();
        let qdot = rng.cell();
        let s = cell.state(&q);
        let rate = RelativeJacobianRate::new(&s).along(&qdot);
        let fd =
            (cell.state(&(q + qdot * H)).j_rel - cell.state(&(q - qdot * H)).j_rel) / (2.0 * H);
        assert_relative_eq!(rate, fd, epsilon = 1e-7 * qdot.norm());
        // The same as contracting the 14 partials, to rounding.
        let dj = cell.relative_jacobian_derivatives(&s);
        assert_relative_eq!(
            rate,
            cdsim_controller::cds::jacobian_rate(&dj, &qdot),
            epsilon = 1e-12
        );
    }
}

/// `RelativeJacobianRate::along` in the matrix form it had: [·]× matrices times Jacobian blocks
/// and nalgebra's `gemm`.
fn rate_by_cross_matrices(s: &DualArmState, qdot: &CellVector) -> RelativeJacobian {
    let rt = s.t_world_obj.rotation.inverse().to_rotation_matrix();
    let r = rt * (s.t_world_tool.translation.vector - s.t_world_obj.translation.vector);
    let axes_a: [Vector3<f64>; ARM_DOF] = std::array::from_fn(|i| rt * s.axes_world[i]);
    let axes_b: [Vector3<f64>; ARM_DOF] = std::array::from_fn(|i| rt * s.axes_world[ARM_DOF + i]);
    let j_a = kinematics::express_in(&rt, &s.j_world_obj);
    let j_b = kinematics::express_in(&rt, &s.j_world_tool);
    let (va, vb) = split(qdot);
    let dja = kinematics::point_jacobian_rate(&axes_a, &j_a, &va);
    let djb = kinematics::point_jacobian_rate(&axes_b, &j_b, &vb);
    let jaw = j_a.fixed_rows::<3>(3);
    let omega_a: Vector3<f64> = jaw * va;
    let r_dot: Vector3<f64> = j_b.fixed_rows::<3>(0) * vb - j_a.fixed_rows::<3>(0) * va;
    let mut out = RelativeJacobian::zeros();
    out.fixed_view_mut::<3, ARM_DOF>(0, 0).copy_from(
        &(-dja.fixed_rows::<3>(0)
            + r_dot.cross_matrix() * jaw
            + r.cross_matrix() * dja.fixed_rows::<3>(3)),
    );
    out.fixed_view_mut::<3, ARM_DOF>(3, 0)
        .copy_from(&(-dja.fixed_rows::<3>(3)));
    out.fixed_view_mut::<6, ARM_DOF>(0, ARM_DOF).copy_from(&djb);
    let w = omega_a.cross_matrix();
    for block in [0, 3] {
        let jr = s.j_rel.fixed_rows::<3>(block).into_owned();
        out.fixed_rows_mut::<3>(block).gemm(-1.0, &w, &jr, 1.0);
    }
    out
}

#[test]
fn relative_jacobian_rate_is_the_matrix_form_to_the_bit() {
    let cell = cell();
    let mut rng = Lcg(11);
    for trial in 0..200 {
        let q = rng.cell();
        let mut qdot = rng.cell();
        if trial % 4 == 1 {
            qdot.fixed_rows_mut::<ARM_DOF>(0).fill(0.0); // arm A still: ω_A = 0
        }
        if trial % 4 == 2 {
            qdot.fixed_rows_mut::<ARM_DOF>(ARM_DOF).fill(0.0);
        }
        let s = cell.state(&q);
        let rate = RelativeJacobianRate::new(&s).along(&qdot);
        let reference = rate_by_cross_matrices(&s, &qdot);
        // `==` on every entry: the same rounding, not merely close (±0 compare equal).
        for (k, (a, b)) in rate.iter().zip(reference.iter()).enumerate() {
            assert!(a == b, "trial {trial}, entry {k}: {a:e} against {b:e}");
        }
    }
}

#[test]
fn moving_arm_b_alone_moves_only_the_tool() {
    // Arm B's columns are arm B's own Jacobian rotated into Σ_obj: a pure check of the block layout.
    let cell = cell();
    let q = Lcg(9).cell();
    let s = cell.state(&q);
    let r_obj_world = s.t_world_obj.rotation.inverse().to_rotation_matrix();
    let expected = cdsim_controller::kinematics::express_in(&r_obj_world, &s.j_world_tool);
    assert_relative_eq!(
        s.j_rel.fixed_columns::<7>(7).into_owned(),
        expected,
        epsilon = 1e-12
    );
}

#[test]
fn frames_are_the_full_states_poses_to_the_bit() {
    let cell = cell();
    let mut rng = Lcg(11);
    for _ in 0..50 {
        let q = rng.cell();
        let s = cell.state(&q);
        assert_eq!(cell.frames(&q), (s.t_world_obj, s.t_world_tool));
    }
}
