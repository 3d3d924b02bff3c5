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
