//! The contracts of a run, below everything that implements or consumes them: the [`plant`]
//! trait and its [`plant::Sample`], the [`observer`] trait and the [`observer::Tick`] it sees,
//! the insertion [`events`], and [`stop`], how a run ended. `physics/` implements the plant,
//! `metrics/` and `record/` observe; `run/` composes them.

pub mod events;
pub mod observer;
pub mod plant;
pub mod stop;

pub use observer::{Observer, Tick, TickOutput};
pub use plant::{Plant, PlantKind, Sample};
pub use stop::{Divergence, Signal, Stage, Stop};
