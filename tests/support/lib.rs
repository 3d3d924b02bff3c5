//! Shared helpers for the cross-crate integration tests in `tests/` and the benches in `benches/`.

/// The README, whose Rust examples run as doctests.
#[doc = include_str!("../../README.md")]
pub mod readme {}

use std::path::PathBuf;

use cdsim::Scenario;

/// The shipped scenarios and the index of their hole axis in Σ_obj.
pub const SHIPPED: [(&str, usize); 3] = [("hole_x", 0), ("hole_y", 1), ("hole_z", 2)];

/// The repository's `assets/` folder.
pub fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets")
}

/// Loads a shipped scenario by name (`hole_x`, …); panics with the error, for tests.
pub fn load(name: &str) -> Scenario {
    let path = assets().join("scenarios").join(format!("{name}.toml"));
    Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// `s` with `edits` (dotted paths of the scenario file and their values), as
/// [`Scenario::with`]; panics with the error, for tests.
pub fn edit(s: &Scenario, edits: &[(&str, toml::Value)]) -> Scenario {
    s.with(edits).unwrap_or_else(|e| panic!("{e}"))
}

/// A TOML array of floats.
pub fn array(values: &[f64]) -> toml::Value {
    toml::Value::Array(values.iter().map(|v| toml::Value::Float(*v)).collect())
}

/// Any scenario value (an enum such as `PegTip`, a number) as TOML.
pub fn value(v: impl serde::Serialize) -> toml::Value {
    toml::Value::try_from(v).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `s` in the physics with the paper's controller in `mode`, every tick shown to
/// `observe`; panics if the run did not complete.
pub fn run_physics(
    s: &Scenario,
    mode: cdsim_controller::controller::Mode,
    observe: &mut (dyn cdsim::run::Observer + Send),
) -> cdsim::run::Summary {
    let summary = cdsim::run::RunJob::default()
        .mode(mode)
        .observer(observe)
        .execute(s)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(summary.stop.completed(), "{:?}", summary.stop);
    summary
}

/// Dotted paths of the leaves of a JSON value (objects only; arrays and values are leaves).
pub fn leaves(v: &serde_json::Value, prefix: &str, out: &mut std::collections::BTreeSet<String>) {
    match v {
        // An empty table (`packages = {}`) is a field of its own.
        serde_json::Value::Object(m) if m.is_empty() && !prefix.is_empty() => {
            out.insert(prefix.to_owned());
        }
        serde_json::Value::Object(m) => {
            for (k, v) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(v, &p, out);
            }
        }
        _ => {
            out.insert(prefix.to_owned());
        }
    }
}
