//! One check at load for every command: a scenario `cdsim run` refuses before its first tick is
//! refused the same way, before anything runs or is written, by every command that takes one.

use std::path::Path;

mod common;
use common::{assets, cdsim, fails_with};

/// hole_z with one defect `edit` makes, written beside a copy of the URDF; and a sweep over it.
fn bad_files(dir: &Path, edit: impl FnOnce(&mut toml::Table)) -> (String, String) {
    let text = std::fs::read_to_string(assets().join("scenarios/hole_z.toml")).unwrap();
    let mut spec: toml::Table = toml::from_str(&text).unwrap();
    edit(&mut spec);
    let scenario = common::write_scenario(dir, "bad.toml", &toml::to_string(&spec).unwrap());
    let sweep = dir.join("sweep.toml");
    std::fs::write(
        &sweep,
        "base = \"scenarios/bad.toml\"\n[grid]\n\"physics.friction\" = [0.2, 0.6]\n",
    )
    .unwrap();
    (scenario, sweep.display().to_string())
}

/// The scenario's `[controller]` table (made if the file has none).
fn controller(spec: &mut toml::Table) -> &mut toml::Table {
    spec.entry("controller")
        .or_insert(toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .unwrap()
}

/// Every command on `scenario` (and the sweep on it) fails naming `needles`, writes nothing.
fn every_command_refuses(dir: &Path, scenario: &str, sweep: &str, needles: &[&str]) {
    let out = |name: &str| dir.join(name).display().to_string();
    let (report, sweep_out, junit) = (out("report"), out("sweep_out"), out("check.xml"));
    let commands: Vec<Vec<&str>> = vec![
        vec!["run", scenario, "--no-record"],
        vec!["inspect", scenario],
        vec!["place", scenario],
        vec!["report", scenario, "--out", &report],
        vec!["probe-stiffness", scenario],
        vec!["converge", scenario, "--substeps", "1"],
        vec!["optimise-posture", scenario, "--budget", "10"],
        vec!["bless", scenario],
        vec!["check", scenario, "--junit", &junit],
        vec!["compare", scenario],
        vec!["sweep", sweep, "--out", &sweep_out],
    ];
    for args in &commands {
        let o = cdsim(args);
        fails_with(&o, needles);
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            !stdout.contains('|'),
            "{}: printed a table: {stdout}",
            args[0]
        );
    }
    // Nothing was written: no report, no sweep folder, no baseline beside the scenario.
    assert!(!dir.join("report").exists() && !dir.join("sweep_out").exists());
    assert!(!dir.join("baselines/bad.json").exists());
}

#[test]
fn an_unknown_controller_kind_is_refused_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, sweep) = bad_files(dir.path(), |s| {
        controller(s).insert("kind".into(), "nope".into());
    });
    every_command_refuses(
        dir.path(),
        &scenario,
        &sweep,
        &["bad.toml", "controller.kind", "`nope`", "spiral_search"],
    );
}

#[test]
fn a_bad_table_of_a_known_kind_is_refused_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, sweep) = bad_files(dir.path(), |s| {
        let c = controller(s);
        c.insert("kind".into(), "spiral_search".into());
        let mut t = toml::Table::new();
        t.insert("pitch".into(), toml::Value::Float(-1.0));
        c.insert("spiral_search".into(), toml::Value::Table(t));
    });
    every_command_refuses(
        dir.path(),
        &scenario,
        &sweep,
        &["bad.toml", "controller.spiral_search"],
    );
}
