//! `[sensors]` in the loop: exact by default (the summary as without the table, bit for bit),
//! seeded (the same seed, the same summary; another seed, another), and what the controller
//! reads is what the channel's spec says (its rms error over a whole run).

use cdsim::run::{PlantKind, RunJob, Summary};
use serde_json::Value;

fn run(edits: &[(&str, toml::Value)]) -> Summary {
    let s = cdsim_suite::edit(&cdsim_suite::load("hole_z"), edits);
    RunJob::new(PlantKind::Kinematic).execute(&s).unwrap()
}

fn json(s: &Summary) -> Value {
    let mut v = serde_json::to_value(s).unwrap();
    v.as_object_mut().unwrap().remove("timing");
    v
}

#[test]
fn exact_sensors_leave_the_summary_bit_for_bit() {
    let plain = run(&[]);
    // A seed alone draws nothing: every channel is exact.
    let seeded = run(&[("sensors.seed", 9.into())]);
    assert_eq!(json(&plain), json(&seeded));
    assert!(json(&plain).get("sensor_error_rms").is_none());
}

#[test]
fn the_same_seed_gives_the_same_run_and_another_seed_another() {
    let noisy = |seed: i64| {
        run(&[
            ("sensors.seed", seed.into()),
            ("sensors.joint_angle.noise", 1e-4.into()),
            ("sensors.joint_angle.bias", 1e-4.into()),
        ])
    };
    // What the run did, without what the sensors report of themselves.
    let outcome = |s: &Summary| {
        let mut v = json(s);
        v.as_object_mut().unwrap().remove("sensor_error_rms");
        v
    };
    let (a, b, c) = (noisy(1), noisy(1), noisy(2));
    assert!(json(&a) == json(&b), "the same seed, another summary");
    assert!(outcome(&a) != outcome(&c), "another seed, the same run");
    // The paper's controller commands its own reference posture (CLIK on q_ref, Eq. 11–12):
    // the measured angles reach only its measured task error, none of its commands.
    let exact = run(&[]);
    assert_eq!(a.q_b_final, exact.q_b_final);
    assert_eq!(a.k_joint_final, exact.k_joint_final);
    assert_eq!(a.e_k_final, exact.e_k_final);
    assert_ne!(
        a.measured_relative_pose_error_m,
        exact.measured_relative_pose_error_m
    );
}

#[test]
fn a_controller_that_steers_by_the_measured_posture_reads_its_noise() {
    // The spiral search detects its stall and its drop from the measured tip (the measured
    // angles' kinematics): joint-angle noise changes its run, where the paper's does not.
    let spiral = |edits: &[(&str, toml::Value)]| {
        let mut all = vec![("controller.kind", "spiral_search".into())];
        all.extend_from_slice(edits);
        let s = cdsim_suite::edit(&cdsim_suite::load("hole_z"), &all);
        RunJob::new(PlantKind::Physics).execute(&s).unwrap()
    };
    // The hole 2 mm off: the tip stalls on the face and the search runs.
    let off = (
        "task.hole_position_error",
        cdsim_suite::array(&[0.002, 0.0]),
    );
    let exact = spiral(std::slice::from_ref(&off));
    let noisy = spiral(&[off, ("sensors.joint_angle.noise", 1e-4.into())]);
    assert_ne!(exact.q_b_final, noisy.q_b_final);
}

#[test]
fn the_ft_channels_read_the_physics_plant_s_sensor() {
    let s = cdsim_suite::edit(
        &cdsim_suite::load("hole_z"),
        &[
            ("task.duration", 1.0.into()),
            ("sensors.force.noise", 0.3.into()),
        ],
    );
    let e = RunJob::new(PlantKind::Physics)
        .execute(&s)
        .unwrap()
        .sensor_error_rms
        .unwrap();
    // 1000 ticks × 3 axes: the rms within 5 % of σ (its standard error is 1.3 %).
    assert!((e.force_n.unwrap() / 0.3 - 1.0).abs() < 0.05, "{e:?}");
    assert_eq!(e.torque_nm, Some(0.0));
    assert_eq!(e.joint_angle_rad, 0.0);
}

#[test]
fn a_sensor_setting_out_of_range_is_refused_by_name() {
    for (field, value, needle) in [
        (
            "sensors.force.noise",
            toml::Value::Float(-1.0),
            "sensors.force.noise",
        ),
        (
            "sensors.joint_velocity.cutoff_hz",
            toml::Value::Float(600.0),
            "below half the control rate",
        ),
        ("sensors.torque.nois", toml::Value::Float(1.0), "nois"),
    ] {
        let base = cdsim_suite::load("hole_z");
        let e = base
            .with(&[(field, value)])
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("hole_z.toml") && e.contains(needle),
            "{field}: {e}"
        );
    }
}
