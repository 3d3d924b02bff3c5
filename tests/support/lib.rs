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
