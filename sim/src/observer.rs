//! What sees each tick: the metrics, the recorder and the progress bar are [`Observer`]s of
//! `(tick, controller output, sample)`.
//!
//! **Time convention.** Tick `step` starts at `t_control = step·dt`: the controller reads the
//! sample of that instant and computes its output; the plant then advances by `dt` and returns
//! the sample of `t = t_control + dt`, the state after the step. `Tick::t` is that time, and
//! events, poses, forces and depths are of it; the controller's own diagnostics (e_K, K_c, task
//! errors) describe the state at `t_control`, which is when the summary's time series places them.

use cdsim_controller::controller::ControlOutput;

use crate::error::Error;
use crate::events::Event;
use crate::plant::Sample;
use crate::scene::TipState;

/// One tick as the observers see it.
#[derive(Clone, Copy, Debug)]
pub struct Tick<'a> {
    /// Index of the tick (0-based).
    pub step: u64,
    /// Time of the state the controller read (s).
    pub t_control: f64,
    /// Time of the sample: the state after the step (s).
    pub t: f64,
    /// Where the peg tip is relative to the hole in the sample.
    pub tip: TipState,
    /// The insertion events of this sample (usually none).
    pub events: &'a [Event],
}

/// Something that sees every tick of a run.
pub trait Observer {
    /// One tick; an error stops the run, and the summary reports it.
    fn observe(
        &mut self,
        tick: &Tick<'_>,
        out: &ControlOutput,
        sample: &Sample,
    ) -> Result<(), Error>;
}

impl<F> Observer for F
where
    F: FnMut(&Tick<'_>, &ControlOutput, &Sample) -> Result<(), Error>,
{
    fn observe(
        &mut self,
        tick: &Tick<'_>,
        out: &ControlOutput,
        sample: &Sample,
    ) -> Result<(), Error> {
        self(tick, out, sample)
    }
}
