//! # cdsim
//!
//! The physics testbed around [`cdsim_controller`]: scenario files, the closed loop, the rapier
//! dual-arm world, sensors, the Rerun recorder and the `cdsim` command line. Conventions (units,
//! frame names, twist row order) are those of [`cdsim_controller`].

pub mod baseline;
pub mod inspect;
pub mod physics;
pub mod record;
pub mod run;
pub mod scenario;
pub mod summary;
pub mod trajectory;

pub use scenario::{Scenario, ScenarioError};
