//! The posture term (`controller.posture_weight`, w): Eq. 10's least squares also asks the
//! null-space velocities for γ̇* = Nᵀ (q_rest − q) / (1 s). Checked against an independent
//! stacked least-squares solve, and in the controller where CDS has nothing to do (K_des = K_c,
//! e_s = 0, no task motion): no motion at w = 0, the whole way back as w grows.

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
fn step(weight: f64, q: &CellVector, rest: &CellVector) -> (CellVector, CellVector) {
    let cell = common::cell();
    let config = ControllerConfig {
        mode: Mode::CdsCms,
        posture_weight: weight,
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
    // Where a dominant posture prior goes: N Nᵀ (q_rest − q) per second.
    let back = n * (n.transpose() * (rest - q));
    (out.qdot_cmd, back)
}

#[test]
fn the_posture_prior_is_the_stacked_least_squares_solution() {
    use cdsim_controller::cds::{NULL_DIM, Y_DIM, stiffness_update_with_prior};
    use nalgebra::{DMatrix, DVector, SMatrix, SVector};
    let j_y = SMatrix::<f64, 21, Y_DIM>::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0)
        + SMatrix::<f64, 21, Y_DIM>::from_fn(
            |i, j| if i == j { 10f64.powi(j as i32) } else { 0.0 },
        );
    let r = SVector::<f64, 21>::from_fn(|i, _| (i as f64).sin());
    let target = SVector::<f64, Y_DIM>::from_fn(|i, _| {
        if i < NULL_DIM {
            0.1 * i as f64 - 0.2
        } else {
            0.0
        }
    });
    let (damping, w) = (1e-3, 0.7);
    let (y, _) = stiffness_update_with_prior(&j_y, &r, &[true; Y_DIM], damping, w, &target);
    // [A; √λ_d I; √w E_γ] z = [r; 0; √w t/c], A = J_y diag(c), c_i = 1/‖J_y,i‖, ẏ = c ∘ z.
    let c: Vec<f64> = (0..Y_DIM).map(|i| 1.0 / j_y.column(i).norm()).collect();
    let rows = 21 + Y_DIM + NULL_DIM;
    let mut m = DMatrix::<f64>::zeros(rows, Y_DIM);
    let mut b = DVector::<f64>::zeros(rows);
    for j in 0..Y_DIM {
        for i in 0..21 {
            m[(i, j)] = j_y[(i, j)] * c[j];
        }
        m[(21 + j, j)] = damping.sqrt();
    }
    for i in 0..21 {
        b[i] = r[i];
    }
    for k in 0..NULL_DIM {
        m[(21 + Y_DIM + k, k)] = w.sqrt();
        b[21 + Y_DIM + k] = w.sqrt() * target[k] / c[k];
    }
    let z = m.svd(true, true).solve(&b, 1e-14).unwrap();
    for i in 0..Y_DIM {
        assert_relative_eq!(y[i], z[i] * c[i], max_relative = 1e-8, epsilon = 1e-12);
    }
    // w = 0 is the paper's update to the bit.
    let (y0, _) = stiffness_update_with_prior(&j_y, &r, &[true; Y_DIM], damping, 0.0, &target);
    let (paper, _) = cdsim_controller::cds::stiffness_update(&j_y, &r, &[true; Y_DIM], damping);
    assert_eq!(y0, paper);
}

#[test]
fn the_posture_term_brings_the_arms_back_and_nothing_moves_without_it() {
    let rest = q0();
    let mut q = rest;
    for (i, d) in [0.05, -0.04, 0.03, 0.02, -0.05, 0.04, 0.03]
        .iter()
        .enumerate()
    {
        q[i] += d;
        q[7 + i] -= d;
    }
    // With everything else at rest, a dominant prior is the whole way back in 1 s.
    let (qdot, back) = step(1e9, &q, &rest);
    assert!(
        back.norm() > 1e-3,
        "the pull must be measurable: {}",
        back.norm()
    );
    assert_relative_eq!(qdot, back, epsilon = 1e-6 * back.norm());
    // A moderate one goes part of the way, in that direction.
    let (part, _) = step(0.3, &q, &rest);
    assert!(part.dot(&back) > 0.0 && part.norm() < back.norm());
    // w = 0 is the paper's controller: nothing moves here.
    let (still, _) = step(0.0, &q, &rest);
    assert!(still.norm() < 1e-6 * back.norm(), "{}", still.norm());
}

#[test]
fn a_negative_or_nan_posture_weight_is_refused_by_name() {
    for bad in [-1.0, f64::NAN] {
        let config = ControllerConfig {
            posture_weight: bad,
            ..Default::default()
        };
        let e = config.check().unwrap_err().to_string();
        assert!(e.contains("controller.posture_weight"), "{e}");
    }
}
