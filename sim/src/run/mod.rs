//! The composition root of a run: [`runner`] builds a plant ([`kinematic`] or the physics), a
//! controller (chosen by kind from a [`controllers::Registry`]; [`paper`] is the paper's), the
//! recorder and the observers ([`progress`], [`interrupt`], the [`cost`] limit) from a scenario,
//! and [`closed_loop`] runs them tick by tick, the controller reading the plant through the
//! scenario's [`sensors`] and its commands going to the plant through the [`link`]. The contracts they meet in are in
//! [`crate::interface`]; the summary is [`crate::metrics::summary`]. [`lockstep`] is the pool
//! that steps a batch of runs together (Python's `VecEnv` and `SimBatch`).

pub mod closed_loop;
pub mod controllers;
pub mod cost;
pub mod interrupt;
pub mod kinematic;
pub mod link;
pub mod lockstep;
pub mod paper;
pub mod progress;
pub mod runner;
pub mod sensors;

pub use crate::interface::{Observer, Plant, PlantKind, Sample, Stop, Tick};
pub use crate::metrics::Summary;
pub use closed_loop::Run;
pub use controllers::{Registration, Registry};
pub use paper::PaperController;
pub use runner::{RunJob, Running};
