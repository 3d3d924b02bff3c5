//! # cdsim
//!
//! The physics testbed around [`cdsim_controller`]: scenario files, the closed loop, the rapier
//! dual-arm world, sensors, the Rerun recorder and the `cdsim` command line. Conventions (units,
//! frame names, twist row order `[linear; angular]`) are those of [`cdsim_controller`].
//!
//! One tick's data path, each step in its module:
//!
//! | step | module |
//! |---|---|
//! | scenario file → checked tables, URDF read once | [`spec`], [`scenario`] |
//! | the controller and its references | [`run::Run::new`], [`trajectory`] |
//! | controller → plant → [`plant::Sample`] | [`run::Run::execute`], [`plant`] ([`kinematic`], [`physics`], chosen in [`plants`]) |
//! | insertion events, once | [`events`] |
//! | observers: metrics, recorder, progress | [`observer`], [`metrics`], [`record`], [`progress`] |
//! | summary | [`summary`] |

pub mod baseline;
pub mod converge;
pub mod cost;
pub mod error;
pub mod events;
pub mod inspect;
pub mod interrupt;
pub mod job;
pub mod kinematic;
pub mod metrics;
pub mod observer;
pub mod optimise;
pub mod physics;
pub mod plant;
pub mod plants;
pub mod plot;
pub mod progress;
pub mod record;
pub mod report;
pub mod run;
pub mod scenario;
pub mod scene;
pub mod spec;
pub mod summary;
pub mod sweep;
pub mod trajectory;

pub use error::{Error, Result};
pub use scenario::Scenario;
