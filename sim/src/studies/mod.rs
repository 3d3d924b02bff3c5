//! What is built on many runs or on the cell's model: [`inspect`] (the cell at a posture),
//! [`baseline`] (bless, check, compare), [`converge`] (the physics' resolution), [`probe`]
//! (Eq. 3 measured in the physics), [`optimise`] (the offline posture optimum), [`sweep`] and its
//! [`plot`]s.

pub mod baseline;
pub mod converge;
pub mod inspect;
pub mod optimise;
pub mod plot;
pub mod probe;
pub mod report;
pub mod sweep;
