//! The run's metrics, accumulated tick by tick as observers: the controller's
//! ([`control`]), the posture's ([`naturalness`]), the insertion and contact forces
//! ([`insertion`], plants with contact sensing), the subset that contact-force regression
//! baselines pin ([`regression`]), and the [`summary`] they make together at the run's end.

pub mod control;
pub mod insertion;
pub mod naturalness;
pub mod regression;
pub mod summary;

pub use summary::Summary;
