//! Eq. 3, K_g, the vec operator, e_K and the projected ellipses.

mod common;

use approx::assert_relative_eq;
use cdsim_controller::stiffness::ellipse::{Plane, plane_ellipse, plane_ellipses};
use cdsim_controller::stiffness::symvec::{sym_unvec, sym_vec, sym_vec_of_product};
use cdsim_controller::stiffness::{
    MIN_RCOND, cartesian_compliance, cartesian_stiffness, geometric_stiffness, invert_compliance,
    stiffness_error,
};
use cdsim_controller::{
    CELL_DOF, CellMatrix, CellVector, Error, Matrix6, RelativeJacobian, Vector6,
};
use common::{Lcg, cell, pose_delta};
use nalgebra::Rotation3;

fn joint_stiffness() -> CellVector {
    CellVector::from_column_slice(&[
        1000., 900., 700., 600., 400., 300., 200., 1200., 1000., 800., 700., 500., 300., 250.,
    ])
}

#[test]
fn compliance_is_the_inverse_of_eq3_stiffness() {
    let cell = cell();
    let s = cell.state(&Lcg(21).cell());
    let k = joint_stiffness();
    let kc = cartesian_stiffness(&s.j_rel, &k, None).unwrap();
    let c_direct = s.j_rel * CellMatrix::from_diagonal(&k.map(|v| 1.0 / v)) * s.j_rel.transpose();
    assert_relative_eq!(kc * c_direct, Matrix6::identity(), epsilon = 1e-9);
    assert_relative_eq!(kc, kc.transpose(), epsilon = 1e-9 * kc.amax());
}

#[test]
fn eq3_predicts_the_deflection_of_the_nonlinear_springs() {
    // An independent physical check: load the tool with a small wrench, solve the static
    // equilibrium K_J (q0 − q) + J_R(q)ᵀ F = 0 by Newton on the exact kinematics, and measure the
    // relative displacement with forward kinematics. It must equal K_c⁻¹ F to first order.
    let cell = cell();
    let q0 = Lcg(22).cell();
    let k = joint_stiffness();
    let s0 = cell.state(&q0);
    let kc = cartesian_stiffness(&s0.j_rel, &k, None).unwrap();
    let f = Vector6::new(2.0, -1.0, 1.5, 0.1, 0.05, -0.08);
    let mut q = q0;
    for _ in 0..20 {
        let s = cell.state(&q);
        let residual = CellMatrix::from_diagonal(&k) * (q0 - q) + s.j_rel.transpose() * f;
        let kg = geometric_stiffness(&cell.relative_jacobian_derivatives(&s), &f);
        let tangent = CellMatrix::from_diagonal(&k) - kg;
        q += tangent.lu().solve(&residual).unwrap();
    }
    let dx = pose_delta(&cell.state(&q).t_obj_tool, &s0.t_obj_tool);
    let predicted = kc.lu().solve(&f).unwrap();
    // Second-order terms scale with |F|²: 1 % of the deflection is ample and still fails for any
    // frame or sign mistake.
    assert_relative_eq!(dx, predicted, epsilon = 0.01 * predicted.norm());
}

#[test]
fn geometric_stiffness_matches_finite_differences_of_jrt_f() {
    let cell = cell();
    let q = Lcg(23).cell();
    let f = Vector6::new(5.0, -3.0, 8.0, 0.4, -0.2, 0.3);
    let kg = geometric_stiffness(&cell.relative_jacobian_derivatives(&cell.state(&q)), &f);
    let h = 1e-6;
    let mut fd = CellMatrix::zeros();
    for k in 0..CELL_DOF {
        let mut qp = q;
        let mut qm = q;
        qp[k] += h;
        qm[k] -= h;
        let tp = cell.state(&qp).j_rel.transpose() * f;
        let tm = cell.state(&qm).j_rel.transpose() * f;
        fd.set_column(k, &((tp - tm) / (2.0 * h)));
    }
    assert_relative_eq!(kg, fd, epsilon = 1e-6);
}

#[test]
fn geometric_stiffness_enters_eq3_with_the_papers_sign() {
    let cell = cell();
    let s = cell.state(&Lcg(24).cell());
    let k = joint_stiffness();
    let f = Vector6::new(5.0, -3.0, 8.0, 0.4, -0.2, 0.3);
    let kg = geometric_stiffness(&cell.relative_jacobian_derivatives(&s), &f);
    let c = cartesian_compliance(&s.j_rel, &k, Some(&kg)).unwrap();
    let k_eff_inv = (CellMatrix::from_diagonal(&k) - kg).try_inverse().unwrap();
    assert_relative_eq!(
        c,
        s.j_rel * k_eff_inv * s.j_rel.transpose(),
        epsilon = 1e-12
    );
}

#[test]
fn sym_vec_round_trips_and_preserves_the_frobenius_norm() {
    let mut rng = Lcg(25);
    let a = Matrix6::from_fn(|_, _| rng.uniform(-10.0, 10.0));
    let a = a + a.transpose();
    let v = sym_vec(&a);
    assert_eq!(v.len(), 21);
    assert_relative_eq!(sym_unvec(&v), a, epsilon = 1e-12);
    assert_relative_eq!(v.norm(), a.norm(), epsilon = 1e-10);
    // Element order: (0,0) first, (0,1) second (weighted), (5,5) last.
    assert_relative_eq!(v[0], a[(0, 0)]);
    assert_relative_eq!(v[1], std::f64::consts::SQRT_2 * a[(0, 1)]);
    assert_relative_eq!(v[20], a[(5, 5)]);
}

/// The upper-triangle product is `sym_vec` of the full product bit for bit, for the inner sizes
/// the controller uses (6 and 14) and for products that are not symmetric in floating point.
#[test]
fn sym_vec_of_a_product_is_that_of_the_full_product_to_the_bit() {
    fn check<const K: usize>(rng: &mut Lcg) {
        for _ in 0..200 {
            let a = nalgebra::SMatrix::<f64, 6, K>::from_fn(|_, _| rng.uniform(-1e3, 1e3));
            let b_t = nalgebra::SMatrix::<f64, 6, K>::from_fn(|_, _| rng.uniform(-1e-3, 1e3));
            let full = sym_vec(&(a * b_t.transpose()));
            let upper = sym_vec_of_product(&a, &b_t);
            for (x, y) in full.iter().zip(upper.iter()) {
                assert_eq!(x.to_bits(), y.to_bits(), "{full} against {upper}");
            }
        }
    }
    let mut rng = Lcg(31);
    check::<6>(&mut rng);
    check::<14>(&mut rng);
}

#[test]
fn stiffness_error_reference_value() {
    let k_des = Matrix6::from_diagonal(&Vector6::new(300., 300., 1000., 30., 30., 30.));
    let mut k_c = k_des;
    k_c[(2, 2)] = 700.0;
    k_c[(0, 1)] = 40.0;
    k_c[(1, 0)] = 40.0;
    let expected = (300.0f64.powi(2) + 2.0 * 40.0f64.powi(2)).sqrt()
        / (2.0 * 300.0f64.powi(2) + 1000.0f64.powi(2) + 3.0 * 900.0).sqrt();
    assert_relative_eq!(stiffness_error(&k_c, &k_des), expected, epsilon = 1e-12);
}

#[test]
fn plane_ellipses_of_a_diagonal_stiffness() {
    let k = Matrix6::from_diagonal(&Vector6::new(1000., 300., 500., 30., 30., 30.));
    let [xy, xz, yz] = plane_ellipses(&k);
    assert_eq!(
        (xy.plane, xz.plane, yz.plane),
        (Plane::Xy, Plane::Xz, Plane::Yz)
    );
    assert_relative_eq!(xy.alpha_max, 1000.0, epsilon = 1e-9);
    assert_relative_eq!(xy.alpha_min, 300.0, epsilon = 1e-9);
    assert_relative_eq!(xy.phi, 0.0, epsilon = 1e-12);
    assert_relative_eq!(yz.alpha_max, 500.0, epsilon = 1e-9);
    assert_relative_eq!(yz.phi.abs(), std::f64::consts::FRAC_PI_2, epsilon = 1e-9);
}

#[test]
fn plane_ellipse_angle_follows_a_rotation_of_the_stiffness() {
    for angle in [0.3, -0.7, 1.2] {
        let r = Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), angle);
        let kt = r.matrix()
            * nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1000., 300., 300.))
            * r.matrix().transpose();
        let mut k = Matrix6::identity() * 30.0;
        k.fixed_view_mut::<3, 3>(0, 0).copy_from(&kt);
        let e = plane_ellipse(&k, Plane::Xy);
        assert_relative_eq!(e.phi, angle, epsilon = 1e-9);
        assert_relative_eq!(e.alpha_max, 1000.0, epsilon = 1e-9);
    }
}

#[test]
fn rank_deficient_relative_jacobian_is_a_singular_error() {
    let mut j = RelativeJacobian::zeros();
    for i in 0..5 {
        j[(i, i)] = 1.0;
    }
    let err = cartesian_stiffness(&j, &joint_stiffness(), None).unwrap_err();
    assert!(matches!(err, Error::Singular { .. }), "{err}");
}

#[test]
fn non_positive_or_nan_joint_stiffness_is_rejected() {
    let s = cell().state(&Lcg(26).cell());
    let mut k = joint_stiffness();
    k[3] = 0.0;
    let err = cartesian_stiffness(&s.j_rel, &k, None).unwrap_err();
    assert!(matches!(err, Error::NonPositive { index: 3, .. }), "{err}");
    k[3] = f64::NAN;
    let err = cartesian_stiffness(&s.j_rel, &k, None).unwrap_err();
    assert!(matches!(err, Error::NonFinite { index: 3, .. }), "{err}");
    assert!(err.to_string().contains("K_joint"));
}

#[test]
fn compliance_is_rejected_near_the_rcond_guard_on_the_safe_side() {
    // Eigenvalues 1 … s in a rotated basis: the 2-norm rcond is s exactly.
    let r = Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
    let mut rot = Matrix6::zeros();
    rot.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    rot.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    let with_rcond = |s: f64| {
        let d = Vector6::new(1.0, 0.5, 0.3, 0.2, 0.1, s);
        rot * Matrix6::from_diagonal(&d) * rot.transpose()
    };
    // Well inside: accepted, and the inverse is the inverse.
    let c = with_rcond(1e-6);
    assert_relative_eq!(
        invert_compliance(&c).unwrap() * c,
        Matrix6::identity(),
        epsilon = 1e-6
    );
    // Below the guard: rejected, with a reported rcond no larger than the true one.
    // (‖C‖_F ≈ 1.17 here, so even a true rcond 1.1× the guard is refused.)
    for s in [MIN_RCOND * 0.5, MIN_RCOND * 1.1] {
        let Err(Error::Singular { rcond, .. }) = invert_compliance(&with_rcond(s)) else {
            panic!("rcond {s:e} accepted");
        };
        assert!(
            rcond <= s && rcond >= s / 6.0,
            "reported {rcond:e}, true {s:e}"
        );
    }
}
