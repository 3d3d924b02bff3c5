//! What a run is made of, before it runs: the scenario file's tables ([`tables`]), their checks
//! ([`check`]), the loaded scenario with its URDF ([`loaded`]) and the peg and hole as shapes in
//! the scenario's frames ([`scene`]), the task's relative trajectory ([`trajectory`]), and what the
//! paper reports of its experiments ([`paper`]).

pub mod check;
pub mod loaded;
pub mod paper;
pub mod scene;
pub mod tables;
pub mod trajectory;

pub use loaded::Scenario;
pub use scene::{Hole, TipState};
pub use tables::*;
pub use trajectory::InsertionTrajectory;
