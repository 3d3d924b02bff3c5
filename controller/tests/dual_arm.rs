//! The relative Jacobian (Eq. 1) and its derivatives against finite differences of the relative pose.

mod common;

use approx::assert_relative_eq;
use cdsim_controller::dual_arm::RelativeJacobianRate;
use cdsim_controller::{CELL_DOF, RelativeJacobian};
use common::{Lcg, cell, pose_delta};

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
    for _ in 0..5 {
        let q = rng.cell();
        let s = cell.state(&q);
        assert_eq!(cell.frames(&q), (s.t_world_obj, s.t_world_tool));
    }
}
