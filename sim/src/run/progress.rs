//! The progress bar of `cdsim run`: simulated time and real-time factor, every 100 ticks.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use crate::error::Result;
use crate::interface::observer::{Observer, Tick, TickOutput};
use crate::interface::plant::Sample;

/// A progress bar over a run of `steps` ticks (on stderr; hidden when it is not a terminal).
pub struct Progress {
    bar: ProgressBar,
    started: Instant,
}

impl Progress {
    pub fn new(steps: u64) -> Self {
        let bar = ProgressBar::new(steps);
        if let Ok(style) = ProgressStyle::with_template("{bar:40} {msg}") {
            bar.set_style(style);
        }
        Self {
            bar,
            started: Instant::now(),
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Observer for Progress {
    fn observe(&mut self, tick: &Tick<'_>, _: &TickOutput, _: &Sample) -> Result<()> {
        if tick.step.is_multiple_of(100) {
            self.bar.set_position(tick.step);
            let wall = self.started.elapsed().as_secs_f64().max(1e-9);
            self.bar.set_message(format!(
                "t = {:.2} s, {:.2}× real time",
                tick.t,
                tick.t / wall
            ));
        }
        Ok(())
    }
}
