//! `cdsim inspect` end to end: the shipped scenarios, and bad input as clear errors.

use std::path::Path;

mod common;
use common::{assets, cdsim, fails_with};

fn scenario(name: &str) -> String {
    assets()
        .join("scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

fn temp_scenario(dir: &Path, text: &str) -> String {
    common::write_scenario(dir, "test.toml", text)
}

fn shipped_text() -> String {
    std::fs::read_to_string(scenario("hole_z")).unwrap()
}

#[test]
fn inspect_json_on_each_shipped_scenario_parses_with_the_documented_keys() {
    for name in ["hole_x", "hole_y", "hole_z"] {
        let out = cdsim(&["inspect", &scenario(name), "--json"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for key in [
            "T_world_base_a",
            "T_world_base_b",
            "T_flange_obj",
            "T_flange_tool",
            "T_obj_tool",
        ] {
            assert_eq!(v[key].as_array().unwrap().len(), 4, "{name}: {key}");
        }
        for arm in ["arm_a", "arm_b"] {
            assert_eq!(v[arm]["q"].as_array().unwrap().len(), 7);
            assert_eq!(v[arm]["T_base_flange"].as_array().unwrap().len(), 4);
            let j = v[arm]["J_base_flange"].as_array().unwrap();
            assert_eq!((j.len(), j[0].as_array().unwrap().len()), (6, 7));
        }
        let j = v["J_rel"].as_array().unwrap();
        assert_eq!((j.len(), j[0].as_array().unwrap().len()), (6, 14));
        assert_eq!(v["K_joint"].as_array().unwrap().len(), 14);
        assert_eq!(v["K_c"].as_array().unwrap().len(), 6);
        for plane in ["xy", "xz", "yz"] {
            let e = &v["ellipses"][plane];
            assert!(e["alpha_max"].as_f64().unwrap() >= e["alpha_min"].as_f64().unwrap());
            assert!(e["phi"].as_f64().unwrap().is_finite());
        }
    }
}

#[test]
fn inspect_text_output_names_the_stiffness() {
    let out = cdsim(&["inspect", &scenario("hole_y")]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("K_c") && text.contains("J_rel") && text.contains("xy:"));
}

#[test]
fn joint_overrides_change_the_reported_state() {
    let q = ["--q-a", "0.1", "-0.5", "0.2", "1.2", "-0.4", "0.6", "0.1"];
    let mut args = vec![
        "inspect",
        &*Box::leak(scenario("hole_z").into_boxed_str()),
        "--json",
    ];
    args.extend(q);
    let out = cdsim(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["arm_a"]["q"][1].as_f64(), Some(-0.5));
    let k: Vec<String> = (0..14).map(|i| format!("{}", 100 + i)).collect();
    let mut args = vec![
        "inspect".to_string(),
        scenario("hole_z"),
        "--json".into(),
        "--k-joint".into(),
    ];
    args.extend(k);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = cdsim(&args);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["K_joint"][13].as_f64(), Some(113.0));
}

#[test]
fn wrong_number_of_joint_values_is_named() {
    let s = scenario("hole_z");
    fails_with(
        &cdsim(&["inspect", &s, "--q-b", "0.1", "0.2"]),
        &["--q-b", "expected 7 values, got 2"],
    );
}

#[test]
fn nan_joint_value_is_rejected() {
    let s = scenario("hole_z");
    fails_with(
        &cdsim(&["inspect", &s, "--q-a", "0", "0", "0", "NaN", "0", "0", "0"]),
        &["--q-a", "not finite"],
    );
}

#[test]
fn non_positive_joint_stiffness_is_rejected() {
    let s = scenario("hole_z");
    let mut args = vec!["inspect", s.as_str(), "--k-joint"];
    let vals = ["100"; 13];
    args.extend(vals);
    args.push("-5");
    fails_with(&cdsim(&args), &["--k-joint", "must be > 0"]);
}

#[test]
fn unknown_scenario_field_names_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let text = shipped_text().replace("[arm_a]", "[arm_a]\nstiffnes = 3");
    let p = temp_scenario(dir.path(), &text);
    fails_with(
        &cdsim(&["inspect", &p]),
        &["test.toml", "unknown field `stiffnes`"],
    );
}

#[test]
fn non_positive_stiffness_in_scenario_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let spec: toml::Table = toml::from_str(&shipped_text()).unwrap();
    let mut spec = spec;
    spec["arm_b"]["joint_stiffness"].as_array_mut().unwrap()[2] = toml::Value::Float(0.0);
    let p = temp_scenario(dir.path(), &toml::to_string(&spec).unwrap());
    fails_with(
        &cdsim(&["inspect", &p]),
        &["test.toml", "arm_b.joint_stiffness", "value 2 must be > 0"],
    );
}

#[test]
fn wrong_q_init_length_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let mut spec: toml::Table = toml::from_str(&shipped_text()).unwrap();
    spec["arm_a"]["q_init"].as_array_mut().unwrap().pop();
    let p = temp_scenario(dir.path(), &toml::to_string(&spec).unwrap());
    fails_with(
        &cdsim(&["inspect", &p]),
        &["arm_a.q_init", "expected 7 values, got 6"],
    );
}

#[test]
fn missing_urdf_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let text = shipped_text().replace("kuka_lwr4.urdf", "nope.urdf");
    let p = temp_scenario(dir.path(), &text);
    fails_with(&cdsim(&["inspect", &p]), &["nope.urdf", "cannot read URDF"]);
}

#[test]
fn malformed_urdf_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let p = temp_scenario(dir.path(), &shipped_text());
    std::fs::write(
        dir.path().join("urdf/kuka_lwr4.urdf"),
        "<robot name='x'><link",
    )
    .unwrap();
    fails_with(
        &cdsim(&["inspect", &p]),
        &["kuka_lwr4.urdf", "cannot read URDF"],
    );
}

#[test]
fn missing_flange_link_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = shipped_text().replace("flange_link = \"lwr_flange\"", "flange_link = \"tcp\"");
    let p = temp_scenario(dir.path(), &text);
    fails_with(&cdsim(&["inspect", &p]), &["link `tcp` not found"]);
}

#[test]
fn singular_configuration_is_a_clear_error() {
    // Both arms stretched straight up: the relative Jacobian loses rank.
    let s = scenario("hole_z");
    let zeros = ["0"; 7];
    let mut args = vec!["inspect", s.as_str(), "--q-a"];
    args.extend(zeros);
    args.push("--q-b");
    args.extend(zeros);
    fails_with(&cdsim(&args), &["singular configuration"]);
}

#[test]
fn missing_scenario_file_is_named() {
    fails_with(
        &cdsim(&["inspect", "/nonexistent/s.toml"]),
        &["/nonexistent/s.toml", "cannot read scenario"],
    );
}
