//! The run's metrics, accumulated tick by tick as observers: the controller's
//! ([`control`]), the insertion and contact forces ([`insertion`], plants with contact sensing),
//! and the subset that contact-force regression baselines pin ([`regression`]).

pub mod control;
pub mod insertion;
pub mod naturalness;
pub mod regression;
