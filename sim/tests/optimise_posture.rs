//! `cdsim optimise-posture`: the optimum honours the budget and the held task, its e_K is what
//! Eq. 3 gives at the posture and joint stiffness it prints (recomputed here), it does no worse
//! than CMS alone or a smaller budget, and it prints the interface's keys.

use cdsim::Scenario;
use cdsim_controller::stiffness::{cartesian_stiffness, stiffness_error};
use cdsim_controller::{CellVector, dual_arm};

mod common;
use common::{assets, cdsim};

fn optimum(budget: &str) -> serde_json::Value {
    let file = assets().join("scenarios/hole_z.toml");
    let out = cdsim(&[
        "optimise-posture",
        file.to_str().unwrap(),
        "--budget",
        budget,
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn vec(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn the_optimum_keeps_the_budget_and_the_task_and_its_e_k_is_eq_3s() {
    let s = Scenario::load(assets().join("scenarios/hole_z.toml")).unwrap();
    let cell = s.cell();
    let q0 = s.start_configuration(&cell).unwrap();
    let small = optimum("10");
    let o = optimum("30");
    for key in [
        "e_K",
        "q_a",
        "q_b",
        "k_joint",
        "posture_change_max_rad",
        "posture_change_rms_rad",
        "joint_limit_margin_min",
        "manipulability_initial",
        "manipulability_final",
        "gravity_effort_ratio",
    ] {
        assert!(!o[key].is_null(), "{key} missing");
    }
    let q = dual_arm::join(
        &nalgebra::SVector::from_column_slice(&vec(&o["q_a"])),
        &nalgebra::SVector::from_column_slice(&vec(&o["q_b"])),
    );
    let k = CellVector::from_column_slice(&vec(&o["k_joint"]));
    assert_eq!(k.len(), 14);
    // Every joint within 30° of the start.
    assert!(
        (q - q0).amax() <= 30f64.to_radians() + 1e-9,
        "{}",
        (q - q0).amax()
    );
    // The object where it was, the peg at the task's last relative pose (40 mm in).
    let st = cell.state(&q);
    let st0 = cell.state(&q0);
    assert!((st.t_world_obj.translation.vector - st0.t_world_obj.translation.vector).norm() < 1e-9);
    let run = cdsim::run::Run::new(&s, None).unwrap();
    let end = run.trajectory.sample(s.spec().task.duration).pose;
    assert!((st.t_obj_tool.translation.vector - end.translation.vector).norm() < 1e-9);
    // e_K recomputed from Eq. 3 at the printed posture and K_J.
    let k_c = cartesian_stiffness(&st.j_rel, &k, None).unwrap();
    let e_k = stiffness_error(&k_c, &s.k_desired());
    assert!((e_k - o["e_K"].as_f64().unwrap()).abs() < 1e-12);
    // No worse than CMS alone, nor than the smaller budget.
    assert!(e_k < o["e_K_start"].as_f64().unwrap());
    assert!(e_k <= small["e_K"].as_f64().unwrap() + 1e-9);
}

#[test]
fn a_negative_budget_is_refused() {
    let file = assets().join("scenarios/hole_z.toml");
    let out = cdsim(&["optimise-posture", file.to_str().unwrap(), "--budget", "-5"]);
    common::fails_with(&out, &["--budget"]);
    // Past half a turn: refused at once rather than searched.
    let out = cdsim(&[
        "optimise-posture",
        file.to_str().unwrap(),
        "--budget",
        "1e300",
    ]);
    common::fails_with(&out, &["--budget must be in [0, 180] degrees"]);
}

#[test]
fn a_budget_below_the_task_s_own_motion_is_called_infeasible_by_how_much() {
    let file = assets().join("scenarios/hole_z.toml");
    let out = cdsim(&["optimise-posture", file.to_str().unwrap(), "--budget", "0"]);
    common::fails_with(&out, &["--budget 0° is infeasible", "beyond it"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("INFEASIBLE"), "{text}");
    // By how much: the excess printed is the task's own joint motion, several degrees.
    let stderr = String::from_utf8_lossy(&out.stderr);
    let by: f64 = stderr
        .split("moves a joint ")
        .nth(1)
        .and_then(|r| r.split('°').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{stderr}"));
    assert!((1.0..30.0).contains(&by), "{by}");
    // With that much more it is feasible.
    let enough = format!("{}", by.ceil() + 1.0);
    let out = cdsim(&[
        "optimise-posture",
        file.to_str().unwrap(),
        "--budget",
        &enough,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_optimum_written_as_a_start_loads_with_that_start() {
    let dir = tempfile::tempdir().unwrap();
    let start = dir.path().join("start.toml");
    let file = assets().join("scenarios/hole_y.toml");
    let out = cdsim(&[
        "optimise-posture",
        file.to_str().unwrap(),
        "--budget",
        "15",
        "--json",
        "--write-start",
        start.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let o: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = Scenario::load(&start).unwrap();
    assert_eq!(s.spec().arm_a.q_init, vec(&o["q_a"]));
    assert_eq!(s.spec().arm_b.q_init, vec(&o["q_b"]));
    assert_eq!(s.joint_stiffness().as_slice(), &vec(&o["k_joint"])[..]);
}
