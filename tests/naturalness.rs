//! The naturalness metrics against independent computations: τ_g against finite differences of
//! the links' potential energy, manipulability against the singular values of J and a singular
//! posture, the joint-limit margin and the posture change on hand-computed configurations, and
//! the keys in a run's summary, its recording and a sweep's table.

use approx::assert_relative_eq;
use cdsim::metrics::naturalness::{GravityModel, Naturalness, limit_margin, manipulability};
use cdsim_controller::{CELL_DOF, CellVector};

fn q_hole_z() -> CellVector {
    cdsim_suite::load("hole_z").q_init()
}

#[test]
fn gravity_torque_is_minus_the_gradient_of_the_links_potential_energy() {
    let s = cdsim_suite::load("hole_z");
    let (cell, g) = (s.cell(), GravityModel::of(&s));
    let h = 1e-6;
    for shift in [0.0, 0.3, -0.5] {
        let q = q_hole_z().add_scalar(shift);
        let tau = g.torque(&cell, &q);
        for k in 0..CELL_DOF {
            let mut qp = q;
            let mut qm = q;
            qp[k] += h;
            qm[k] -= h;
            let fd = -(g.potential(&cell, &qp) - g.potential(&cell, &qm)) / (2.0 * h);
            assert_relative_eq!(tau[k], fd, epsilon = 1e-6 * tau.amax());
        }
        // The shoulders carry several N·m: the model is not empty.
        assert!(tau.amax() > 5.0, "{tau}");
    }
}

#[test]
fn manipulability_is_the_product_of_the_singular_values_and_vanishes_when_singular() {
    let s = cdsim_suite::load("hole_z");
    let cell = s.cell();
    let q = q_hole_z();
    let st = cell.state(&q);
    let w = manipulability(&cell, &q);
    for (arm, j) in [st.j_world_obj, st.j_world_tool].iter().enumerate() {
        let product: f64 = j.svd(false, false).singular_values.iter().product();
        assert_relative_eq!(w[arm], product, max_relative = 1e-9);
        assert!(w[arm] > 1e-3);
    }
    // Stretched straight up, joints 1, 3, 5 and 7 share an axis: rank 4 < 6.
    let w0 = manipulability(&cell, &CellVector::zeros());
    assert!(w0[0] < 1e-9 && w0[1] < 1e-9, "{w0:?}");
}

#[test]
fn joint_limit_margin_and_posture_change_on_hand_computed_configurations() {
    assert_eq!(limit_margin(0.0, -2.0, 2.0), 1.0);
    assert_eq!(limit_margin(2.0, -2.0, 2.0), 0.0);
    assert_eq!(limit_margin(-1.0, -2.0, 2.0), 0.5);
    let s = cdsim_suite::load("hole_z");
    let q0 = q_hole_z();
    let mut n = Naturalness::new(&s, q0);
    let mut q1 = q0;
    q1[3] += 0.3; // arm A, joint 4
    let mut q2 = q0;
    q2[9] -= 0.4; // arm B, joint 3
    q2[3] += 0.1;
    n.record(&q1);
    n.record(&q2);
    let m = n.summary();
    assert_relative_eq!(m.posture_change_max_rad[0], 0.3, epsilon = 1e-15);
    assert_relative_eq!(m.posture_change_max_rad[1], 0.4, epsilon = 1e-15);
    // RMS over 2 ticks × 7 joints.
    assert_relative_eq!(
        m.posture_change_rms_rad[0],
        ((0.09 + 0.01) / 14.0f64).sqrt(),
        epsilon = 1e-12
    );
    assert_relative_eq!(
        m.posture_change_rms_rad[1],
        (0.16 / 14.0f64).sqrt(),
        epsilon = 1e-12
    );
    // Joint 4 of arm A (limits ±2.0944) at 1.7347 + 0.3 = 2.0347 is the nearest to a limit.
    assert_relative_eq!(
        m.joint_limit_margin_min,
        limit_margin(q0[3] + 0.3, -2.094395, 2.094395),
        epsilon = 1e-6
    );
    // Ends at q2: the gravity effort is q2's over q0's.
    let (cell, g) = (s.cell(), GravityModel::of(&s));
    assert_relative_eq!(
        m.gravity_effort_ratio,
        g.effort(&cell, &q2) / g.effort(&cell, &q0),
        epsilon = 1e-12
    );
    assert_eq!(m.manipulability_final, manipulability(&cell, &q2));
}

#[test]
fn a_run_reports_the_naturalness_keys_in_its_summary() {
    let s = cdsim_suite::edit(
        &cdsim_suite::load("hole_z"),
        &[("task.duration", 0.5.into()), ("task.hold", 0.5.into())],
    );
    let summary = cdsim::run::RunJob::new(cdsim::run::PlantKind::Kinematic)
        .execute(&s)
        .unwrap();
    let v = serde_json::to_value(&summary).unwrap();
    for key in [
        "posture_change_max_rad",
        "posture_change_rms_rad",
        "manipulability_initial",
        "manipulability_final",
    ] {
        assert_eq!(v[key].as_array().map(Vec::len), Some(2), "{key}");
    }
    assert!(v["joint_limit_margin_min"].as_f64().unwrap() > 0.0);
    assert!(v["gravity_effort_ratio"].as_f64().unwrap() > 0.0);
    // The kinematic plant follows q_ref exactly: the largest change is the controller's own.
    assert_relative_eq!(
        summary.naturalness.posture_change_max_rad[0]
            .max(summary.naturalness.posture_change_max_rad[1]),
        summary.max_joint_excursion_rad,
        epsilon = 1e-12
    );
}
