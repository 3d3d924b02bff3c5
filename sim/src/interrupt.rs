//! Stopping a run cleanly on SIGINT or SIGTERM (Ctrl-C, a CI timeout): the handler only sets a
//! flag; the [`Interrupt`] observer turns it into an error at the next tick, so the loop ends
//! there, the summary (`interrupted: true`, the metrics so far) is written and the recording is
//! closed with an event saying where and why it stopped.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use cdsim_controller::controller::ControlOutput;
use signal_hook::consts::{SIGINT, SIGTERM};

use crate::error::{Error, Result};
use crate::observer::{Observer, Tick};
use crate::plant::Sample;

/// Watches for SIGINT and SIGTERM once installed.
#[derive(Clone, Debug)]
pub struct Interrupt {
    signal: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Installs the handlers (for the life of the process).
    pub fn install() -> Result<Self> {
        let signal = Arc::new(AtomicUsize::new(0));
        for sig in [SIGINT, SIGTERM] {
            signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize).map_err(
                |cause| Error::Io {
                    path: "<signals>".into(),
                    what: "cannot install the SIGINT/SIGTERM handlers",
                    cause,
                },
            )?;
        }
        Ok(Self { signal })
    }

    /// The signal received so far, if any.
    pub fn received(&self) -> Option<i32> {
        match self.signal.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

/// The name of a signal this module handles.
pub fn signal_name(signal: i32) -> &'static str {
    match signal {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

impl Observer for Interrupt {
    fn observe(&mut self, _: &Tick<'_>, _: &ControlOutput, _: &Sample) -> Result<()> {
        match self.received() {
            Some(signal) => Err(Error::Interrupted {
                signal: signal_name(signal),
            }),
            None => Ok(()),
        }
    }
}
