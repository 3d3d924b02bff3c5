//! Stopping a run cleanly on SIGINT or SIGTERM (Ctrl-C, a CI timeout): the handler only sets a
//! flag; the [`Interrupt`] observer turns it into an error at the next tick, so the loop ends
//! there, the summary (`interrupted: true`, the metrics so far) is written and the recording is
//! closed with an event saying where and why it stopped.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use signal_hook::consts::{SIGINT, SIGTERM};

use crate::error::{Error, Result, Signal};
use crate::interface::observer::{Observer, Tick, TickOutput};
use crate::interface::plant::Sample;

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

    /// A watch without handlers, raised by [`Self::raise`] (an embedding that handles signals
    /// itself: the Python package turns a `KeyboardInterrupt` into this).
    pub fn manual() -> Self {
        Self {
            signal: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Stops the runs watching this at their next tick, as if `signal` had been received.
    pub fn raise(&self, signal: Signal) {
        let number = match signal {
            Signal::Int => SIGINT,
            Signal::Term => SIGTERM,
        };
        self.signal.store(number as usize, Ordering::SeqCst);
    }

    /// The signal received so far, if any.
    pub fn received(&self) -> Option<i32> {
        match self.signal.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

/// The signal of a number this module handles (SIGTERM for any other).
pub fn signal_of(signal: i32) -> Signal {
    match signal {
        SIGINT => Signal::Int,
        _ => Signal::Term,
    }
}

impl Observer for Interrupt {
    fn observe(&mut self, _: &Tick<'_>, _: &TickOutput, _: &Sample) -> Result<()> {
        match self.received() {
            Some(signal) => Err(Error::Interrupted {
                signal: signal_of(signal),
            }),
            None => Ok(()),
        }
    }
}
