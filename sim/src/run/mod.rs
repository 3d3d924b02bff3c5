//! One run of a scenario: the closed loop ([`closed_loop`]) over a plant ([`plant`]:
//! [`kinematic`] or the physics), a controller (chosen by kind from a [`controllers::Registry`]; [`paper`] is the paper's) and observers
//! ([`observer`]: the metrics, the recorder, [`progress`], [`interrupt`]); the insertion
//! [`events`]; the [`summary`]; and [`runner`], the one entry
//! every command runs a scenario through, with its [`cost`] limit.

pub mod closed_loop;
pub mod controllers;
pub mod cost;
pub mod events;
pub mod interrupt;
pub mod kinematic;
pub mod observer;
pub mod paper;
pub mod plant;
pub mod progress;
pub mod runner;
pub mod summary;

pub use closed_loop::Run;
pub use controllers::{Registration, Registry};
pub use observer::{Observer, Tick};
pub use paper::PaperController;
pub use plant::{Plant, Sample};
pub use runner::{PlantKind, RunJob};
pub use summary::{Stop, Summary};
