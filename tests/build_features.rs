//! The README's two commands share one build: `cargo run --release --bin cdsim` (the `cdsim`
//! package alone, normal dependencies) must resolve every crate with the same features as
//! `cargo test --workspace --release` (all members, dev-dependencies too), or the second command
//! recompiles what differs and everything above it (a getrandom feature under rerun cost 13 min
//! on 2 cores). Checked with `cargo tree`, which resolves features as the builds do.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// Package → the feature sets it is built with (one per host/target use), per `cargo tree`.
fn features(args: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["tree", "--locked", "--prefix", "none", "-f", "{p} [{f}]"])
        .args(args)
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut map: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let line = line.trim().trim_end_matches(" (*)");
        let (Some(open), true) = (line.rfind(" ["), line.ends_with(']')) else {
            continue;
        };
        let package: Vec<&str> = line[..open].split_whitespace().take(2).collect();
        map.entry(package.join(" "))
            .or_default()
            .insert(line[open + 2..line.len() - 1].to_string());
    }
    map
}

#[test]
fn the_cli_build_and_the_test_build_resolve_the_same_features() {
    same_features_as_the_tests("cdsim", "the CLI");
}

/// `pip install ./python` builds the `cdsim-python` package alone: after the tests, it must
/// compile that crate only.
#[test]
fn the_python_build_and_the_test_build_resolve_the_same_features() {
    same_features_as_the_tests("cdsim-python", "the Python package");
}

fn same_features_as_the_tests(package: &str, what: &str) {
    let run = features(&["-p", package, "-e", "normal,build"]);
    let test = features(&["--workspace", "-e", "normal,build,dev"]);
    assert!(run.len() > 100, "cargo tree listed {} packages", run.len());
    let differ: Vec<String> = run
        .iter()
        .filter_map(|(p, f)| {
            let t = test.get(p)?;
            (t != f).then(|| format!("{p}: {what} {f:?}, tests {t:?}"))
        })
        .collect();
    assert!(
        differ.is_empty(),
        "enable these features in sim/Cargo.toml (or drop them from the dev-dependencies):\n{}",
        differ.join("\n")
    );
}
