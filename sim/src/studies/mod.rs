//! What is built on many runs or on the cell's model: [`inspect`] (the cell at a posture),
//! [`baseline`] (bless, check), [`compare`] (the paper's claim as a table), [`converge`] (the physics' resolution), [`probe`]
//! (Eq. 3 measured in the physics), [`optimise`] (the offline posture optimum), [`place`] (start
//! postures by inverse kinematics), [`sweep`] and its [`plot`]s.

pub mod baseline;
pub mod compare;
pub mod converge;
pub mod figure;
pub mod inspect;
pub mod optimise;
pub mod place;
pub mod plot;
pub mod probe;
pub mod report;
pub mod robot_report;
pub mod sweep;
