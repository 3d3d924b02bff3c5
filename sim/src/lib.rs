//! # cdsim
//!
//! The physics testbed around [`cdsim_controller`]: scenario files, the closed loop, the rapier
//! dual-arm world, sensors, the Rerun recorder and the `cdsim` command line. Conventions (units,
//! frame names, twist row order `[linear; angular]`) are those of [`cdsim_controller`].
//!
//! One tick's data path, each step in its folder:
//!
//! | step | module |
//! |---|---|
//! | scenario file → checked tables, URDF read once, the peg and hole | [`scenario`] |
//! | the controller and its references | [`run::paper`] (the paper's), [`scenario::trajectory`] |
//! | measurement → controller → command → plant → [`interface::Sample`] | [`run::closed_loop`], [`interface::plant`] ([`run::kinematic`], [`physics`]) |
//! | insertion events, once | [`interface::events`] |
//! | observers: metrics, recorder, progress | [`interface::observer`], [`metrics`], [`record`], [`run::progress`] |
//! | summary, and how the run ended | [`metrics::summary`], [`interface::stop`] |
//!
//! [`run::RunJob`] is the one way to run a scenario; [`studies`] holds what is built on runs.
//!
//! ## Floors
//!
//! The modules below are declared bottom floor first, and that order is the rule: a folder
//! uses only folders declared before it (`sim/tests/architecture.rs` reads this list and checks
//! every `crate::` path against it). The contracts ([`interface`]) sit below what implements
//! them ([`physics`]) and what observes through them ([`metrics`], [`record`]); [`run`] composes
//! those into a run, [`studies`] build on runs, [`cli`] is the command line.

// The floors, bottom first (see above). Each floor is its own group so that `cargo fmt` keeps
// their order; `sim/tests/architecture.rs` reads it.
// Errors and the JSON form of matrices: used by every floor.
pub mod error;
pub mod json_matrix;

// The scenario file, checked, and what it describes.
pub mod scenario;

// The contracts of a run.
pub mod interface;

// What implements the plant.
pub mod physics;

// What observes a run, and the summary.
pub mod metrics;

// The recorder.
pub mod record;

// The composition root.
pub mod run;

// What is built on runs.
pub mod studies;

// The command line.
pub mod cli;

pub use error::{Error, Result};
pub use scenario::Scenario;
