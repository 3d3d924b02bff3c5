//! Eq. 4–10: the stiffness Jacobian J_y against finite differences of vec(K_c), and the update law.

mod common;

use approx::assert_relative_eq;
use cdsim_controller::cds::{
    NULL_DIM, Y_DIM, jacobian_rate, stiffness_jacobian, stiffness_update, stiffness_update_target,
};
use cdsim_controller::cms::CmsProfile;
use cdsim_controller::dual_arm::RelativeJacobianRate;
use cdsim_controller::stiffness::cartesian_stiffness;
use cdsim_controller::stiffness::symvec::sym_vec;
use cdsim_controller::task_priority::{object_jacobian, prioritized_velocity};
use cdsim_controller::{CellVector, SymVec};
use common::{Lcg, cell};
use nalgebra::Vector3;

#[test]
fn stiffness_jacobian_matches_finite_differences_of_vec_kc() {
    let cell = cell();
    let cms = CmsProfile::default();
    let mut rng = Lcg(31);
    for _ in 0..3 {
        let q = rng.cell();
        let k_cms = [rng.uniform(200.0, 2000.0), rng.uniform(200.0, 2000.0)];
        let k_joint = cms.joint_stiffness(&k_cms);
        let s = cell.state(&q);
        let k_c = cartesian_stiffness(&s.j_rel, &k_joint, None).unwrap();
        let tasks = prioritized_velocity(&s, &Vector3::zeros(), &Default::default(), 1e-9);
        let (sa, sb) = (cms.scales_of(0), cms.scales_of(1));
        let rates = RelativeJacobianRate::new(&s);
        let j_y = stiffness_jacobian(
            &k_c,
            &s.j_rel,
            |n| rates.along(n),
            &k_joint,
            &tasks.null_basis,
            [&sa, &sb],
            &[true; Y_DIM],
        );
        let vec_kc = |q: &CellVector, k: &[f64; 2]| -> SymVec {
            let s = cell.state(q);
            sym_vec(&cartesian_stiffness(&s.j_rel, &cms.joint_stiffness(k), None).unwrap())
        };
        let h = 1e-6;
        for i in 0..NULL_DIM {
            let n: CellVector = tasks.null_basis.column(i).into_owned();
            let fd = (vec_kc(&(q + n * h), &k_cms) - vec_kc(&(q - n * h), &k_cms)) / (2.0 * h);
            assert_relative_eq!(
                j_y.column(i).into_owned(),
                fd,
                epsilon = 1e-5 * fd.norm().max(1.0)
            );
        }
        for arm in 0..2 {
            let hk = 1e-3;
            let mut kp = k_cms;
            let mut km = k_cms;
            kp[arm] += hk;
            km[arm] -= hk;
            let fd = (vec_kc(&q, &kp) - vec_kc(&q, &km)) / (2.0 * hk);
            assert_relative_eq!(
                j_y.column(NULL_DIM + arm).into_owned(),
                fd,
                epsilon = 1e-6 * fd.norm().max(1.0)
            );
        }
    }
}

#[test]
fn null_space_basis_is_orthonormal_and_leaves_both_tasks_still() {
    let cell = cell();
    let s = cell.state(&Lcg(32).cell());
    let tasks = prioritized_velocity(&s, &Vector3::zeros(), &Default::default(), 1e-9);
    let n = tasks.null_basis;
    assert_relative_eq!(
        n.transpose() * n,
        nalgebra::SMatrix::<f64, NULL_DIM, NULL_DIM>::identity(),
        epsilon = 1e-10
    );
    assert!((object_jacobian(&s) * n).amax() < 1e-10);
    assert!((s.j_rel * n).amax() < 1e-10);
    assert_eq!(tasks.rank, 9);
    // Column by column, up to sign, the last 5 columns of nalgebra's full Q of [J₁; J_R]ᵀ.
    let mut stacked = nalgebra::SMatrix::<f64, 9, 14>::zeros();
    stacked
        .fixed_rows_mut::<3>(0)
        .copy_from(&object_jacobian(&s));
    stacked.fixed_rows_mut::<6>(3).copy_from(&s.j_rel);
    let qr = stacked.transpose().qr();
    let mut q_t = nalgebra::SMatrix::<f64, 14, 14>::identity();
    qr.q_tr_mul(&mut q_t);
    for k in 0..NULL_DIM {
        let theirs = q_t.row(9 + k).transpose();
        let sign = n.column(k).dot(&theirs).signum();
        assert_relative_eq!(n.column(k).into_owned(), theirs * sign, epsilon = 1e-12);
    }
}

#[test]
fn prioritized_velocity_realises_both_tasks_when_feasible() {
    let cell = cell();
    let s = cell.state(&Lcg(33).cell());
    let r1 = Vector3::new(0.01, -0.02, 0.005);
    let r2 = nalgebra::Vector6::new(0.01, 0.0, -0.02, 0.05, 0.0, 0.01);
    let sol = prioritized_velocity(&s, &r1, &r2, 1e-10);
    assert_relative_eq!(object_jacobian(&s) * sol.qdot, r1, epsilon = 1e-6);
    assert_relative_eq!(s.j_rel * sol.qdot, r2, epsilon = 1e-6);
    // The first task uses arm A only: the second cannot be satisfied by disturbing it.
}

#[test]
fn stiffness_update_is_the_least_squares_step() {
    // With full column rank and negligible damping, J_y ẏ is the projection of r onto range(J_y):
    // the residual is orthogonal to every column.
    let mut rng = Lcg(34);
    let j_y = nalgebra::SMatrix::<f64, 21, Y_DIM>::from_fn(|_, c| {
        rng.uniform(-1.0, 1.0) * 10f64.powi(c as i32 - 3)
    });
    let r = SymVec::from_fn(|_, _| rng.uniform(-1.0, 1.0));
    let (y, _) = stiffness_update(&j_y, &r, &[true; Y_DIM], 1e-14);
    let residual = r - j_y * y;
    assert!((j_y.transpose() * residual).amax() < 1e-9 * 1e3);
    // Inactive columns stay at zero.
    let mut active = [true; Y_DIM];
    active[..NULL_DIM].fill(false);
    let (y, _) = stiffness_update(&j_y, &r, &active, 1e-14);
    assert!(y.fixed_rows::<NULL_DIM>(0).amax() == 0.0);
    assert!(y[NULL_DIM] != 0.0);
}

#[test]
fn eq10_target_is_the_desired_rate_less_what_the_task_motion_does_plus_the_error_term() {
    // With dK_cd/dt = 0 the right-hand side of Eq. 10 is −vec(dK_c/dt along the task motion)
    // + K_ps e_s: check the first part against a finite difference of vec(K_c) along q̇_tasks.
    let cell = cell();
    let cms = CmsProfile::default();
    let mut rng = Lcg(47);
    let q = rng.cell();
    let k_joint = cms.joint_stiffness(&[800.0, 600.0]);
    let s = cell.state(&q);
    let k_c = cartesian_stiffness(&s.j_rel, &k_joint, None).unwrap();
    let twist = nalgebra::Vector6::new(0.01, -0.02, 0.03, 0.1, 0.0, -0.05);
    let tasks = prioritized_velocity(&s, &Vector3::new(0.0, 0.01, 0.0), &twist, 1e-9);
    let dj = cell.relative_jacobian_derivatives(&s);
    let e_s = sym_vec(&(nalgebra::Matrix6::identity() * 5.0));
    let k_ps = 2.0;
    let rhs = stiffness_update_target(
        &nalgebra::Matrix6::zeros(),
        &k_c,
        &s.j_rel,
        &jacobian_rate(&dj, &tasks.qdot),
        &k_joint,
        &e_s,
        k_ps,
    );
    let vec_kc = |q: &CellVector| {
        sym_vec(&cartesian_stiffness(&cell.state(q).j_rel, &k_joint, None).unwrap())
    };
    let h = 1e-6;
    let rate = (vec_kc(&(q + tasks.qdot * h)) - vec_kc(&(q - tasks.qdot * h))) / (2.0 * h);
    assert_relative_eq!(
        rhs,
        -rate + e_s * k_ps,
        epsilon = 1e-5 * rate.norm().max(1.0)
    );
}

#[test]
fn stiffness_condition_is_a_lower_bound_within_reach_of_the_true_one() {
    let mut rng = Lcg(53);
    let j_y = nalgebra::SMatrix::<f64, 21, Y_DIM>::from_fn(|_, _| rng.uniform(-1.0, 1.0))
        * nalgebra::SMatrix::<f64, Y_DIM, Y_DIM>::from_diagonal(&nalgebra::SVector::from_fn(
            |i, _| 10f64.powi(i as i32 - 3),
        ));
    let r = SymVec::from_fn(|i, _| i as f64);
    let (_, cond) = stiffness_update(&j_y, &r, &[true; Y_DIM], 1e-3);
    // The exact condition of the scaled, damped normal matrix.
    let mut a = j_y;
    for mut col in a.column_iter_mut() {
        let n = col.norm();
        col /= n;
    }
    let normal = a.transpose() * a + nalgebra::SMatrix::<f64, Y_DIM, Y_DIM>::identity() * 1e-3;
    let eig = normal.symmetric_eigenvalues();
    let exact = (eig.max() / eig.min()).sqrt();
    assert!(
        cond <= exact * (1.0 + 1e-12) && cond >= 1.0,
        "{cond} vs {exact}"
    );
}
