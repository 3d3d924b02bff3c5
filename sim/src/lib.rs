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
//! | measurement → controller → command → plant → [`run::Sample`] | [`run::closed_loop`], [`run::plant`] ([`run::kinematic`], [`physics`]) |
//! | insertion events, once | [`run::events`] |
//! | observers: metrics, recorder, progress | [`run::observer`], [`metrics`], [`record`], [`run::progress`] |
//! | summary | [`run::summary`] |
//!
//! [`run::RunJob`] is the one way to run a scenario; [`studies`] holds what is built on runs.

pub mod cli;
pub mod error;
pub mod json_matrix;
pub mod metrics;
pub mod physics;
pub mod record;
pub mod run;
pub mod scenario;
pub mod studies;

pub use error::{Error, Result};
pub use scenario::Scenario;
