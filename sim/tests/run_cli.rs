//! `cdsim run --kinematic` end to end: the summary file, mode override, and bad controller input.

use std::path::Path;

mod common;
use common::{assets, cdsim, fails_with};

fn shipped(name: &str) -> String {
    std::fs::read_to_string(assets().join(format!("scenarios/{name}.toml"))).unwrap()
}

/// Writes an edited scenario beside a copy of the URDF and returns its path.
fn scenario_with(dir: &Path, edit: impl FnOnce(&mut toml::Table)) -> String {
    let mut spec: toml::Table = toml::from_str(&shipped("hole_z")).unwrap();
    spec.insert("task".into(), toml::Value::Table(toml::Table::new()));
    spec["task"]
        .as_table_mut()
        .unwrap()
        .insert("duration".into(), toml::Value::Float(0.5));
    edit(&mut spec);
    common::write_scenario(dir, "edited.toml", &toml::to_string(&spec).unwrap())
}

/// A diagonal 6×6 of 100 with `(0,1) = a01`, `(1,0) = a10`, as `[stiffness] matrix`.
fn matrix_stiffness(spec: &mut toml::Table, a01: f64, a10: f64) {
    let mut m = vec![vec![0.0; 6]; 6];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = 100.0;
    }
    m[0][1] = a01;
    m[1][0] = a10;
    let st = spec["stiffness"].as_table_mut().unwrap();
    st.clear();
    st.insert("matrix".into(), toml::Value::try_from(m).unwrap());
}

fn set(spec: &mut toml::Table, table: &str, key: &str, v: toml::Value) {
    spec.entry(table)
        .or_insert(toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .unwrap()
        .insert(key.into(), v);
}

/// Runs `cdsim run <scenario> <args> --summary <dir>/<file>` and reads the summary back.
fn run_with_summary(
    dir: &Path,
    scenario: &str,
    args: &[&str],
    file: &str,
) -> (std::process::Output, serde_json::Value) {
    let summary = dir.join(file);
    let mut all = vec!["run", scenario];
    all.extend_from_slice(args);
    all.extend(["--summary", summary.to_str().unwrap()]);
    let out = cdsim(&all);
    let text = std::fs::read_to_string(&summary)
        .unwrap_or_else(|e| panic!("no summary ({e}): {}", String::from_utf8_lossy(&out.stderr)));
    (out, serde_json::from_str(&text).unwrap())
}

/// Whether one of the summary's warnings contains `needle`.
fn warns(v: &serde_json::Value, needle: &str) -> bool {
    v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains(needle))
}

#[test]
fn kinematic_run_writes_a_summary_with_the_documented_keys() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), |_| {});
    let (out, v) = run_with_summary(
        dir.path(),
        &p,
        &["--kinematic", "--mode", "cms_only"],
        "out/s.json",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for key in [
        "scenario",
        "mode",
        "duration_s",
        "e_K_initial",
        "e_K_final",
        "e_K_min",
        "k_cms_final",
        "q_a_final",
        "q_b_final",
        "K_joint_final",
        "K_c_final",
        "K_des",
        "object_position_drift_m",
        "relative_pose_error_m",
        "relative_pose_error_rad",
        "joint_limit_active_fraction",
        "time_series",
        "timing",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["mode"], "cms_only");
    assert_eq!(v["steps"], 500);
    assert_eq!(v["time_series"]["rate_hz"], 50.0);
    assert_eq!(v["time_series"]["e_K"].as_array().unwrap().len(), 25);
    assert_eq!(v["K_des"][2][2], 1000.0);
}

/// An edit of the shipped hole_z scenario.
type Edit = fn(&mut toml::Table);

/// Bad values, each with what its message must name. Every command that loads a scenario must
/// refuse it before doing anything, with the same message.
const REJECTED: &[(&str, Edit, &[&str])] = &[
    (
        "non-symmetric K_des",
        |s| matrix_stiffness(s, 5.0, 0.0),
        &["edited.toml", "stiffness", "not symmetric"],
    ),
    (
        "non-positive-definite K_des",
        |s| matrix_stiffness(s, 200.0, 200.0),
        &["stiffness", "not positive definite"],
    ),
    (
        "NaN gain",
        |s| set(s, "controller", "k_ps", toml::Value::Float(f64::NAN)),
        &["controller.k_ps", "not finite"],
    ),
    (
        "zero damping",
        |s| set(s, "controller", "task_damping", toml::Value::Float(0.0)),
        &["controller.task_damping", "must be > 0"],
    ),
    (
        "inverted CMS bounds",
        |s| {
            let bounds = toml::Value::try_from([500.0, 100.0]).unwrap();
            set(s, "controller", "k_cms_bounds", bounds)
        },
        &["controller.k_cms_bounds", "min 500 > max 100"],
    ),
    (
        "unstable gain",
        |s| set(s, "controller", "k_ps", toml::Value::Float(2500.0)),
        &["controller.k_ps", "diverges"],
    ),
    (
        "unknown controller field",
        |s| set(s, "controller", "kps", toml::Value::Float(2.0)),
        &["edited.toml", "unknown field `kps`"],
    ),
    (
        "zero clearance",
        |s| set(s, "hole", "clearance", toml::Value::Float(0.0)),
        &["edited.toml", "hole.clearance", "cannot fit"],
    ),
    (
        "chamfer deeper than the hole",
        |s| set(s, "hole", "chamfer", toml::Value::Float(0.05)),
        &["hole.chamfer", "0.05"],
    ),
    (
        "a rectangular peg without its section",
        |s| set(s, "peg", "shape", toml::Value::String("rectangular".into())),
        &["edited.toml", "peg.width", "must be finite and > 0"],
    ),
    (
        "an unknown NIST part",
        |s| set(s, "part", "nist", toml::Value::String("round_9".into())),
        &["edited.toml", "round_9", "round_4"],
    ),
    (
        "a round tip on a KET pin",
        |s| {
            set(s, "part", "nist", toml::Value::String("ket_8".into()));
            set(s, "peg", "tip", toml::Value::String("round".into()));
        },
        &["peg.tip", "rectangular"],
    ),
    (
        "a KET 16 hole too wide for its block",
        |s| {
            set(s, "part", "nist", toml::Value::String("ket_16".into()));
            set(s, "hole", "block_width", toml::Value::Float(0.02));
        },
        &["hole.block_width", "leaves no wall"],
    ),
    (
        "a KET 16 chamfer wider than its block's wall",
        |s| {
            set(s, "part", "nist", toml::Value::String("ket_16".into()));
            set(s, "hole", "block_width", toml::Value::Float(0.024));
            set(s, "hole", "chamfer", toml::Value::Float(0.003));
        },
        &["hole.chamfer", "0.003"],
    ),
    (
        "NaN peg diameter",
        |s| set(s, "peg", "diameter", toml::Value::Float(f64::NAN)),
        &["peg.diameter", "NaN"],
    ),
    (
        "a hole of 100 000 segments",
        |s| set(s, "hole", "segments", toml::Value::Integer(100_000)),
        &["hole.segments", "8..=512"],
    ),
    (
        "a 1 GHz controller",
        |s| set(s, "controller", "rate_hz", toml::Value::Float(1e9)),
        &["controller.rate_hz"],
    ),
    (
        "zero substeps",
        |s| set(s, "physics", "substeps", toml::Value::Integer(0)),
        &["physics.substeps"],
    ),
    (
        "zero stabilization iterations",
        |s| {
            set(
                s,
                "physics",
                "stabilization_iterations",
                toml::Value::Integer(0),
            )
        },
        &["physics.stabilization_iterations"],
    ),
];

#[test]
fn bad_values_are_rejected_by_every_command_with_the_same_message() {
    for (what, edit, needles) in REJECTED {
        let dir = tempfile::tempdir().unwrap();
        let p = scenario_with(dir.path(), *edit);
        let run = cdsim(&["run", &p, "--kinematic", "--no-record"]);
        fails_with(&run, needles);
        let message = String::from_utf8_lossy(&run.stderr).into_owned();
        for other in [
            cdsim(&["run", &p, "--no-record"]),
            cdsim(&["inspect", &p]),
            cdsim(&["probe-stiffness", &p]),
        ] {
            fails_with(&other, needles);
            assert_eq!(
                String::from_utf8_lossy(&other.stderr),
                message,
                "{what}: another message"
            );
        }
    }
}

#[test]
fn trajectory_out_of_the_workspace_degrades_with_a_warning() {
    // A 3 m deep "insertion" cannot be tracked: DLS keeps running, values stay finite, the summary
    // says so.
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), |s| {
        set(s, "task", "duration", toml::Value::Float(3.0));
        set(s, "task", "hold", toml::Value::Float(0.1));
        set(s, "task", "insertion_time", toml::Value::Float(2.0));
        set(s, "task", "depth", toml::Value::Float(3.0));
    });
    let (out, v) = run_with_summary(dir.path(), &p, &["--kinematic"], "s.json");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(warns(&v, "leave the workspace"), "{}", v["warnings"]);
    assert!(v["e_K_final"].as_f64().unwrap().is_finite());
    assert!(
        v["q_b_final"]
            .as_array()
            .unwrap()
            .iter()
            .all(|q| q.as_f64().unwrap().is_finite())
    );
}

#[test]
fn deliberately_unstable_damping_ends_with_a_divergence_error_and_a_valid_summary() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), |s| {
        set(s, "physics", "damping_ratio", toml::Value::Float(-2.0));
        set(s, "task", "duration", toml::Value::Float(3.0));
    });
    let (out, v) = run_with_summary(dir.path(), &p, &[], "s.json");
    fails_with(&out, &["diverged", "t = "]);
    assert!(v["error"].as_str().unwrap().contains("diverged"));
    assert!(v["steps"].as_u64().unwrap() < 3000);
}

#[test]
fn start_pose_in_collision_is_rejected() {
    // A tool frame 20 mm off the peg axis and 40 mm longer puts the peg into the block's wall.
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), |s| {
        let t = s["tool"].as_table_mut().unwrap();
        let mut pose = toml::Table::new();
        pose.insert(
            "xyz".into(),
            toml::Value::try_from([0.02, 0.0, 0.136]).unwrap(),
        );
        pose.insert(
            "rpy".into(),
            toml::Value::try_from([0.0, 0.0, 0.0]).unwrap(),
        );
        t.insert("flange_to_tool".into(), toml::Value::Table(pose));
    });
    fails_with(
        &cdsim(&["run", &p, "--no-record"]),
        &["start pose is in collision"],
    );
}

#[test]
fn output_paths_that_collide_or_cannot_be_written_are_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), |_| {});
    let before = std::fs::read_to_string(&p).unwrap();
    let same = dir.path().join("x.json");
    let same = same.to_str().unwrap();
    let blocked = dir.path().join("file");
    std::fs::write(&blocked, "").unwrap();
    let under_a_file = blocked.join("s.json");
    for (args, needles) in [
        (
            vec!["--summary", same, "--out", same],
            vec!["--summary and --out are the same file"],
        ),
        (
            vec!["--out", p.as_str()],
            vec!["--out", "would overwrite the input"],
        ),
        (
            vec!["--summary", p.as_str(), "--no-record"],
            vec!["would overwrite the input"],
        ),
        (
            vec!["--summary", under_a_file.to_str().unwrap(), "--no-record"],
            vec!["cannot write the summary"],
        ),
    ] {
        let mut all = vec!["run", p.as_str(), "--kinematic"];
        all.extend(args);
        let out = cdsim(&all);
        fails_with(&out, &needles);
        // Refused before the run: no summary table was printed.
        assert!(String::from_utf8_lossy(&out.stdout).is_empty());
    }
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        before,
        "the scenario was overwritten"
    );
    assert!(!Path::new(same).exists());
}

#[test]
fn a_scenario_name_that_is_a_path_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), |s| {
        s.insert("name".into(), toml::Value::String("../x".into()));
    });
    fails_with(
        &cdsim(&["inspect", &p]),
        &["edited.toml", "name", "plain file name"],
    );
}

#[test]
fn a_start_posture_beyond_the_urdf_limits_is_named_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), |s| {
        let arm = s["arm_b"].as_table_mut().unwrap();
        let mut q: Vec<f64> = arm["q_init"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect();
        q[3] = 3.0; // joint 4 of the LWR stops at ±2.09 rad
        arm.insert("q_init".into(), toml::Value::try_from(q).unwrap());
    });
    for cmd in ["inspect", "run"] {
        fails_with(
            &cdsim(&[cmd, &p]),
            &["arm_b.q_init", "joint 4", "URDF limits"],
        );
    }
}

#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args([
            "inspect",
            assets().join("scenarios/hole_z.toml").to_str().unwrap(),
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before anything is printed
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn implausible_forces_and_a_stroke_that_cannot_complete_are_said() {
    // ζ = 1e9: the damping, not the contact, produces MN "contact forces" — a warning, not a pass.
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), |s| {
        set(s, "physics", "damping_ratio", toml::Value::Float(1e9));
        set(s, "task", "duration", toml::Value::Float(8.0));
    });
    let (out, v) = run_with_summary(dir.path(), &p, &["--no-record"], "s.json");
    assert!(
        warns(&v, "physically implausible"),
        "{} ({})",
        v["warnings"],
        String::from_utf8_lossy(&out.stderr)
    );
    // A stroke ending short of 95 % of the hole depth is refused up front.
    let p = scenario_with(dir.path(), |s| {
        set(s, "task", "depth", toml::Value::Float(0.03));
    });
    fails_with(
        &cdsim(&["run", &p, "--kinematic"]),
        &["task.depth", "short of"],
    );
}

#[test]
fn a_run_estimated_past_the_limit_is_refused_before_it_starts_unless_the_flag_raises_it() {
    let dir = tempfile::tempdir().unwrap();
    // 10⁵ s at 1 kHz: 10⁸ ticks, about a day of compute in the physics.
    let path = scenario_with(dir.path(), |s| {
        set(s, "task", "duration", toml::Value::Float(1e5))
    });
    let out = cdsim(&["run", &path, "--no-record"]);
    fails_with(
        &out,
        &[
            "above the limit of 30 min",
            "task.duration",
            "controller.rate_hz",
            "--max-minutes",
        ],
    );
    // The estimate is what `inspect` prints.
    let inspect = cdsim(&["inspect", &path, "--json"]);
    let report: serde_json::Value = serde_json::from_slice(&inspect.stdout).unwrap();
    let estimate = report["physics_run_cost"]["estimate_s"].as_f64().unwrap();
    assert!(estimate > 1800.0, "{estimate}");
    // Refused as well when the limit is raised but not enough, and the flag is checked.
    fails_with(
        &cdsim(&["run", &path, "--no-record", "--max-minutes", "60"]),
        &["above the limit of 60 min"],
    );
    fails_with(
        &cdsim(&["run", &path, "--no-record", "--max-minutes", "nan"]),
        &["--max-minutes must be > 0"],
    );
    // A short run under a small limit is not refused.
    let short = scenario_with(dir.path(), |_| {});
    let out = cdsim(&[
        "run",
        &short,
        "--kinematic",
        "--no-record",
        "--max-minutes",
        "0.1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn converge_tabulates_each_setting_against_its_finest_value() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("converge.json");
    let out = cdsim(&[
        "converge",
        &assets().join("scenarios/hole_z.toml").to_string_lossy(),
        "--rate-hz",
        "500,1000",
        "--substeps",
        "2,4",
        "--stabilization",
        "1,2",
        "--prediction",
        "0.002",
        "--active-contact",
        "0.0005",
        "--contact-hz",
        "240",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| `physics.substeps` | 2 |"), "{table}");
    assert!(table.contains("| `controller.rate_hz` | 500 |"), "{table}");
    assert!(
        table.contains("| `physics.stabilization_iterations` | 1 |"),
        "{table}"
    );
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(rows.len(), 9, "{rows:?}");
    // The finest value of each setting is its own reference; the coarser one differs from it.
    for i in [1, 3, 5, 6, 7, 8] {
        assert_eq!(rows[i]["max_force_deviation"], 0.0, "{:?}", rows[i]);
    }
    for (i, what) in [
        (0, "500 vs 1000 Hz"),
        (2, "2 vs 4 substeps"),
        (4, "1 vs 2 unbiased passes"),
    ] {
        let coarse = rows[i]["max_force_deviation"].as_f64().unwrap();
        assert!(coarse > 0.0 && coarse < 1.0, "{what}: {coarse}");
    }
    assert_eq!(rows[0]["knob"], "tick_rate", "{:?}", rows[0]);
    assert!(rows.iter().all(|r| r["success"] == true), "{rows:?}");
    // Each row carries the two physical checks of Eq. 3 at its setting.
    for r in &rows {
        let (probe, pressed) = (
            r["probe_error"].as_f64().unwrap(),
            r["pressed_error"].as_f64().unwrap(),
        );
        assert!(probe > 0.0 && probe < 0.05, "{r:?}");
        assert!(pressed > 0.0 && pressed < 0.1, "{r:?}");
    }
}

#[test]
fn check_names_the_fields_of_a_scenario_changed_since_its_bless_and_reports_junit_even_then() {
    let dir = tempfile::tempdir().unwrap();
    let changed = scenario_with(dir.path(), |t| {
        set(t, "physics", "friction", toml::Value::Float(0.55));
    });
    let baseline = assets().join("baselines/hole_z.json");
    let junit = dir.path().join("check.xml");
    let out = cdsim(&[
        "check",
        &changed,
        "--baseline",
        baseline.to_str().unwrap(),
        "--junit",
        junit.to_str().unwrap(),
    ]);
    fails_with(
        &out,
        &[
            "differs from the scenario blessed",
            "physics.friction",
            "--allow-changed-scenario",
        ],
    );
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(
        xml.contains("errors=\"1\"") && xml.contains("physics.friction"),
        "{xml}"
    );
    // --baseline names one baseline.
    let (z, y) = (
        assets().join("scenarios/hole_z.toml"),
        assets().join("scenarios/hole_y.toml"),
    );
    let out = cdsim(&[
        "check",
        z.to_str().unwrap(),
        y.to_str().unwrap(),
        "--baseline",
        baseline.to_str().unwrap(),
    ]);
    fails_with(&out, &["--baseline names one baseline"]);
}
