//! Forward kinematics and Jacobians of one arm against the reference values and finite differences.

mod common;

use approx::assert_relative_eq;
use cdsim_controller::kinematics::{
    point_jacobian, point_jacobian_derivatives, point_jacobian_rate,
};
use cdsim_controller::{ARM_DOF, ArmJacobian, ArmVector};
use common::{Lcg, lwr, pose_delta};
use nalgebra::{Matrix4, Vector3};

const H: f64 = 1e-6;

#[test]
fn flange_is_straight_up_at_zero() {
    let s = lwr().forward(&ArmVector::zeros());
    assert_relative_eq!(
        s.t_base_tip.translation.vector,
        Vector3::new(0.0, 0.0, 1.1785),
        epsilon = 1e-12
    );
    assert_relative_eq!(s.t_base_tip.rotation.angle(), 0.0, epsilon = 1e-12);
}

#[test]
fn flange_pose_and_jacobian_match_reference_configuration() {
    // ../shared/reference/lwr4.md, computed by an independent DH library.
    let q = ArmVector::from_column_slice(&[0.3, -0.5, 0.2, 1.2, -0.4, 0.6, 0.1]);
    #[rustfmt::skip]
    let t_ref = Matrix4::new(
        0.477077, -0.529027, 0.701803, 0.580006,
        0.082659, 0.822006, 0.563448, 0.282024,
        -0.874966, -0.210798, 0.435889, 0.648757,
        0.0, 0.0, 0.0, 1.0,
    );
    #[rustfmt::skip]
    let j_ref = ArmJacobian::from_row_slice(&[
        -0.282024, -0.323149, -0.199575, -0.032768, 0.021085, -0.041146, 0.000000,
        0.580006, -0.099962, 0.354077, 0.031966, -0.036385, -0.000014, 0.000000,
        0.000000, 0.637444, 0.046995, -0.453881, 0.013085, 0.066265, 0.000000,
        -0.000000, 0.295520, 0.458013, -0.456191, 0.877077, 0.478756, 0.701803,
        0.000000, -0.955336, 0.141680, 0.884770, 0.465136, -0.826152, 0.563448,
        1.000000, -0.000000, 0.877583, 0.095247, -0.119937, 0.297096, 0.435889,
    ]);
    let chain = lwr();
    let s = chain.forward(&q);
    // The reference is printed to 6 decimals: agreement to 1e-6 is all it can show.
    assert_relative_eq!(s.t_base_tip.to_homogeneous(), t_ref, epsilon = 1e-6);
    let j = point_jacobian(&s, &s.t_base_tip.translation.vector);
    assert_relative_eq!(j, j_ref, epsilon = 1e-6);
}

#[test]
fn every_link_pose_is_reported_in_chain_order() {
    let chain = lwr();
    let poses = chain.link_poses(&ArmVector::zeros());
    let names: Vec<&str> = poses.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names.first(), Some(&"lwr_base_link"));
    assert_eq!(names.last(), Some(&"lwr_flange"));
    assert_eq!(poses.len(), 9);
    // Shoulder centre 0.3105 m above the base plate (link 2's frame sits at joint 2).
    assert_relative_eq!(poses[2].1.translation.vector.z, 0.3105, epsilon = 1e-12);
}

#[test]
fn point_jacobian_matches_finite_differences_of_forward_kinematics() {
    let chain = lwr();
    let mut rng = Lcg(7);
    for _ in 0..5 {
        let q = rng.arm();
        let s = chain.forward(&q);
        let j = point_jacobian(&s, &s.t_base_tip.translation.vector);
        let mut j_fd = ArmJacobian::zeros();
        for k in 0..ARM_DOF {
            let mut qp = q;
            let mut qm = q;
            qp[k] += H;
            qm[k] -= H;
            let d = pose_delta(
                &chain.forward(&qp).t_base_tip,
                &chain.forward(&qm).t_base_tip,
            );
            j_fd.set_column(k, &(d / (2.0 * H)));
        }
        assert_relative_eq!(j, j_fd, epsilon = 1e-8);
    }
}

/// The Jacobian of a point fixed on the flange at `offset` from its origin (flange frame).
fn flange_point_jacobian(
    chain: &cdsim_controller::SerialChain,
    q: &ArmVector,
    offset: &Vector3<f64>,
) -> cdsim_controller::ArmJacobian {
    let s = chain.forward(q);
    let p = s.t_base_tip * nalgebra::Point3::from(*offset);
    point_jacobian(&s, &p.coords)
}

#[test]
fn jacobian_derivatives_match_finite_differences() {
    let chain = lwr();
    let mut rng = Lcg(11);
    let jac_at = |q: &ArmVector, offset: &Vector3<f64>| flange_point_jacobian(&chain, q, offset);
    for _ in 0..5 {
        let q = rng.arm();
        let offset = rng.vec3() * 0.1;
        let s = chain.forward(&q);
        let j = jac_at(&q, &offset);
        let dj = point_jacobian_derivatives(&s, &j);
        for (k, djk) in dj.iter().enumerate() {
            let mut qp = q;
            let mut qm = q;
            qp[k] += H;
            qm[k] -= H;
            let fd = (jac_at(&qp, &offset) - jac_at(&qm, &offset)) / (2.0 * H);
            assert_relative_eq!(*djk, fd, epsilon = 1e-7);
        }
    }
}

#[test]
fn point_jacobian_rate_is_the_derivative_along_the_joint_velocity() {
    let chain = lwr();
    let mut rng = Lcg(12);
    let jac_at = |q: &ArmVector, offset: &Vector3<f64>| flange_point_jacobian(&chain, q, offset);
    for _ in 0..5 {
        let q = rng.arm();
        let v = rng.arm();
        let offset = rng.vec3() * 0.1;
        let s = chain.forward(&q);
        let rate = point_jacobian_rate(&s.axes, &jac_at(&q, &offset), &v);
        let fd = (jac_at(&(q + v * H), &offset) - jac_at(&(q - v * H), &offset)) / (2.0 * H);
        assert_relative_eq!(rate, fd, epsilon = 1e-7 * v.norm());
    }
}
