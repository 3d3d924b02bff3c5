//! The rapier cell against the controller's own model: the same kinematics, gravity compensated,
//! the stiffness Eq. 3 claims, the contact force the springs predict, and the insertion itself.

use cdsim::interface::plant::ContactReading;
use cdsim::physics::world::CellWorld;
use cdsim::run::RunJob;
use cdsim::scenario::PegTip;
use cdsim::studies::probe;
use cdsim_controller::ARM_DOF;
use nalgebra::Vector3;

fn world(name: &str) -> (cdsim::Scenario, CellWorld) {
    let s = cdsim_suite::load(name);
    let w = CellWorld::new(&s, &s.cell(), &s.q_init()).unwrap();
    (s, w)
}

/// The physics plant at the run's start.
#[test]
fn rapier_flange_poses_match_the_controller_kinematics() {
    for (name, _) in cdsim_suite::SHIPPED {
        let (s, w) = world(name);
        let state = s.cell().state(&s.q_init());
        assert!(
            (w.joint_angles() - s.q_init()).amax() < 1e-6,
            "{name}: joint angles"
        );
        let (obj, tool) = w.object_and_tool();
        let d_obj = (obj.translation.vector - state.t_world_obj.translation.vector).norm();
        let d_tool = (tool.translation.vector - state.t_world_tool.translation.vector).norm();
        let r_obj = (obj.rotation.inverse() * state.t_world_obj.rotation).angle();
        assert!(
            d_obj < 1e-5 && d_tool < 1e-5 && r_obj < 1e-5,
            "{name}: {d_obj} {d_tool} {r_obj}"
        );
    }
}

#[test]
fn gravity_compensated_arms_hold_their_posture() {
    // Without compensation joint 2 alone would sag by ~0.05 rad at these stiffnesses.
    let (s, mut w) = world("hole_z");
    let q0 = s.q_init();
    let mut reading = ContactReading::default();
    for _ in 0..500 {
        w.set_impedance(&q0, &s.joint_stiffness());
        w.advance(1e-3, &mut reading).unwrap();
    }
    let dq = (w.joint_angles() - q0).amax();
    assert!(dq < 1e-5, "sagged by {dq} rad");
}

/// The broad phase pairs a moving collider only with those within its skin: the peg 20 mm above
/// the mouth, moved by a 2 mrad step of arm B's elbow (a leaf is fattened once it moves), is
/// paired with no piece of the block at the cell's 1 mm skin, and with 96 of its 97 at rapier's
/// default (4 % of the length unit: 40 mm in the cell's millimetres), each such pair filtered
/// by the narrow phase every step.
#[test]
fn the_peg_above_the_hole_is_paired_with_no_block_piece() {
    for (rapier_default, expected) in [(true, 96), (false, 0)] {
        let (s, mut w) = world("hole_z");
        if rapier_default {
            w.world.broad_phase.change_detection_margin = None;
        }
        let mut q = s.q_init();
        q[ARM_DOF + 3] += 2e-3;
        let mut reading = ContactReading::default();
        for _ in 0..200 {
            w.set_impedance(&q, &s.joint_stiffness());
            w.advance(1e-3, &mut reading).unwrap();
        }
        let pairs = w.world.narrow_phase.contact_pairs_with(w.peg).count();
        assert_eq!(pairs, expected, "rapier's default skin: {rapier_default}");
    }
}

/// Measured: 0.11 % (hole_x), 0.06 % (hole_y), 0.09 % (hole_z); the docs say 0.1–0.7 % over
/// every physics setting of the convergence study, and this holds the shipped ones to 1 %.
#[test]
fn probed_stiffness_matches_eq3_within_1_percent() {
    for (name, _) in cdsim_suite::SHIPPED {
        let s = cdsim_suite::load(name);
        let r = probe::probe_stiffness(&s, 0.0, &Default::default()).unwrap();
        assert!(
            r.relative_error < 0.01,
            "{name}: {:.2} %",
            100.0 * r.relative_error
        );
    }
}

/// The tip commanded 3 mm below the bottom of the hole, aligned, constant K_J: at rest the F/T
/// force on the peg must be K_c Δx (`probe::pressed_on_the_bottom`), pushing the peg out
/// of the hole (+axis).
fn pressed_on_the_bottom(tip: PegTip) {
    let tip_name = match tip {
        PegTip::Flat => "flat",
        PegTip::Round => "round",
    };
    let s = cdsim_suite::edit(
        &cdsim_suite::load("hole_z"),
        &[("peg.tip", tip_name.into())],
    );
    let r = probe::pressed_on_the_bottom(&s).unwrap();
    let (measured, predicted) = (Vector3::from(r.measured_n), Vector3::from(r.predicted_n));
    eprintln!("{tip:?} tip at rest: F/T {measured:?} N, K_c Δx {predicted:?} N");
    assert!(
        measured.z > 3.0,
        "the bottom pushes the peg out: {measured:?}"
    );
    assert!(
        (measured - predicted).norm() < 0.1 * predicted.norm() + 0.1,
        "{tip:?} tip: F/T {measured:?} vs K_c Δx {predicted:?}"
    );
}

#[test]
fn round_peg_pressed_on_the_bottom_reads_the_force_the_springs_predict() {
    pressed_on_the_bottom(PegTip::Round);
}

#[test]
fn flat_peg_pressed_on_the_bottom_reads_the_force_the_springs_predict() {
    pressed_on_the_bottom(PegTip::Flat);
}

#[test]
fn shipped_scenarios_insert_with_bounded_forces_and_the_object_held() {
    for (name, _) in cdsim_suite::SHIPPED {
        let summary = RunJob::default().execute(&cdsim_suite::load(name)).unwrap();
        assert!(summary.stop.completed(), "{name}: {:?}", summary.stop);
        let p = summary.physics.as_ref().unwrap();
        assert!(p.success, "{name}: depth {:.4} m", p.max_insertion_depth_m);
        assert!(
            p.first_contact_s.is_some(),
            "{name}: the misaligned peg never touched the hole"
        );
        for f in [
            p.peak_contact_force_n,
            p.peak_ft_force_n,
            p.peak_lateral_force_n,
        ] {
            // The LWR carries 7 kg: contact forces stay well below that scale.
            assert!(f.is_finite() && f < 70.0, "{name}: {f} N");
        }
        assert!(
            p.object_displacement_m < 1e-3,
            "{name}: object moved {:.2} mm",
            1e3 * p.object_displacement_m
        );
    }
}

/// The peg pressed 3 mm past the hole's bottom: its contacts' overlap is reported, a small share
/// of the 0.2 mm radial clearance (measured 2.0 µm, 1.0 %), and grows when the contact is made
/// ten times softer (measured 32.5 µm at 24 Hz).
#[test]
fn the_peak_penetration_is_measured_and_follows_the_contact_softness() {
    let s = cdsim_suite::load("hole_z");
    let pressed = cdsim_suite::edit(&s, &[("task.depth", (s.spec().hole.depth + 0.003).into())]);
    let run = |s: &cdsim::Scenario| {
        let summary = RunJob::default().execute(s).unwrap();
        summary.physics.unwrap()
    };
    let stiff = run(&pressed);
    assert!(
        stiff.peak_penetration_m > 0.0 && stiff.peak_penetration_share < 0.02,
        "{} m, {} of the clearance",
        stiff.peak_penetration_m,
        stiff.peak_penetration_share
    );
    let half_clearance = 0.5 * s.spec().hole.clearance;
    assert!(
        (stiff.peak_penetration_share - stiff.peak_penetration_m / half_clearance).abs() < 1e-12
    );
    let soft = run(&cdsim_suite::edit(
        &pressed,
        &[("physics.contact_frequency_hz", 24.0.into())],
    ));
    assert!(
        soft.peak_penetration_m > 5.0 * stiff.peak_penetration_m,
        "{} against {} m",
        soft.peak_penetration_m,
        stiff.peak_penetration_m
    );
}
