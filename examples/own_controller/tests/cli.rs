//! The example's binary runs `run`, `sweep`, `bless` and `check` on its own controller, and
//! refuses what is not one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn here() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn own(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_own-controller"))
        .args(args)
        .output()
        .expect("own-controller runs")
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `hold.toml` as `dir/scenarios/<file>` with `edit` applied to its text (the URDF by absolute
/// path), so that its baseline goes to `dir/baselines`.
fn scenario(dir: &Path, file: &str, edit: impl Fn(String) -> String) -> String {
    let urdf = here().join("../../assets/urdf/kuka_lwr4.urdf");
    let text = std::fs::read_to_string(here().join("hold.toml"))
        .unwrap()
        .replace("../../assets/urdf/kuka_lwr4.urdf", urdf.to_str().unwrap());
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    let p = dir.join("scenarios").join(file);
    std::fs::write(&p, edit(text)).unwrap();
    p.display().to_string()
}

#[test]
fn run_sweep_bless_and_check_run_the_own_controller() {
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("hold.json");
    let hold = here().join("hold.toml");
    ok(&own(&[
        "run",
        hold.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
        "--no-record",
    ]));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["controller"], "hold");
    assert!(
        s["mode"].is_null() && s["e_K_final"].as_f64().unwrap() > 0.0,
        "{s}"
    );

    let out = dir.path().join("sweep");
    let sweep = here().join("hold_sweep.toml");
    ok(&own(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let lines = std::fs::read_to_string(out.join("summaries.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 4);
    assert!(lines.lines().all(|l| l.contains("\"controller\":\"hold\"")));

    let p = scenario(dir.path(), "hold.toml", |t| t);
    ok(&own(&["bless", &p]));
    ok(&own(&["check", &p]));
    // Half the stiffness is another e_K: the check fails.
    std::fs::write(
        &p,
        std::fs::read_to_string(&p)
            .unwrap()
            .replace("stiffness = 300.0", "stiffness = 150.0"),
    )
    .unwrap();
    // Refused as another scenario than the one blessed, naming the field …
    let out = own(&["check", &p]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("stiffness") && stderr.contains("--allow-changed-scenario"),
        "{stderr}"
    );
    // … and checked anyway when asked: a regression.
    let out = own(&["check", &p, "--allow-changed-scenario"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("FAIL"));
}

#[test]
fn an_unknown_kind_and_a_wrong_parameter_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario(dir.path(), "unknown.toml", |t| {
        t.replace("kind = \"hold\"", "kind = \"hodl\"")
    });
    let out = own(&["run", &p, "--no-record"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    for needle in ["unknown.toml", "controller.kind", "hodl", "`hold`", "`cds`"] {
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
    let p = scenario(dir.path(), "typo.toml", |t| {
        t.replace("stiffness = 300.0", "stifness = 300.0")
    });
    let out = own(&["run", &p, "--no-record"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && !err.contains("panicked"));
    for needle in ["typo.toml", "controller.hold", "stifness"] {
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
}
