#![allow(dead_code)]
//! Helpers of the CLI tests: the shipped assets, running the binary, checking a clean failure.

use std::path::PathBuf;
use std::process::{Command, Output};

pub fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

pub fn cdsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args(args)
        .output()
        .expect("cdsim runs")
}

/// The command failed, did not panic, and its stderr names every needle.
pub fn fails_with(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure; stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks `{n}`: {stderr}");
    }
}

/// Writes `text` as `dir/scenarios/<file>` beside a copy of the shipped URDF (so the scenario's
/// `../urdf/…` resolves) and returns its path.
pub fn write_scenario(dir: &std::path::Path, file: &str, text: &str) -> String {
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    std::fs::create_dir_all(dir.join("urdf")).unwrap();
    std::fs::copy(
        assets().join("urdf/kuka_lwr4.urdf"),
        dir.join("urdf/kuka_lwr4.urdf"),
    )
    .unwrap();
    let p = dir.join("scenarios").join(file);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}
