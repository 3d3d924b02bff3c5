//! Contact-force regression baselines: `assets/baselines/<scenario>.json`, one entry per mode, with
//! the settings that produced them and a tolerance per metric; and the commands on them:
//! [`file`] (the format), [`tolerance`] (tolerances from measured spreads), [`runs`] (how an
//! entry runs), [`result`] (what a check finds), [`bless`], [`check`] and its [`junit`] report. `cdsim compare` is [`crate::studies::compare`].
//!
//! Tolerances have a provenance (`metrics::regression`): each is `k · spread + floor`, the spread
//! measured by `cdsim bless` over runs from float-level perturbations of the start posture, and
//! stored with it; success must match exactly. The same machine reproduces every metric bit for
//! bit (determinism test); the tolerances absorb what rounding differences across machines and
//! compilers do to a chaotic contact, while a physical change (friction ×2, another clearance)
//! moves the forces well past them, and a change of 20 % in any pinned metric fails (tested).

pub mod bless;
pub mod check;
pub mod file;
pub mod junit;
pub mod result;
pub mod runs;
pub mod tolerance;

pub use bless::bless;
pub use check::{CheckOptions, check, differing_paths};
pub use file::{
    BaselineFile, Entry, FORMAT, Metric, ModeBaseline, Provenance, baseline_path, load,
};
pub use junit::junit;
pub use result::{CheckRow, ScenarioCheck, compare, table};
pub use runs::{run_entry, run_physics};
pub use tolerance::{mode_baseline, perturbed_start};
