//! # cdsim
//!
//! The physics testbed around [`cdsim_controller`]: scenario files, the rapier dual-arm world, the
//! peg-in-hole scene, sensors, the Rerun recorder and the `cdsim` command line. Conventions (units,
//! frame names, twist row order) are those of [`cdsim_controller`].

pub mod inspect;
pub mod scenario;

pub use scenario::{Scenario, ScenarioError};
