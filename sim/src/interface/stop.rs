//! How a run ended: [`Stop`] is the one record of it. The summary's `error` and `interrupted`
//! keys, the CLI's exit code and Python's exceptions are all derived from it.

use std::fmt;

use serde::{Deserialize, Serialize};

pub use crate::error::{Divergence, Signal};

/// Why a run ended. Times are the simulated time of the tick it ended at (s).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Stop {
    /// Every tick ran.
    #[default]
    Completed,
    /// A signal stopped it at the end of the tick at `t`.
    Interrupted { t: f64, signal: Signal },
    /// The caller ended it before its last tick (Python's `Sim.close()`, a `Running` closed early).
    Closed { t: f64 },
    /// The simulation diverged (NaN, a joint faster than `physics.max_joint_speed`).
    Diverged { t: f64, cause: Divergence },
    /// Something the loop drives failed: `during` says what.
    Failed {
        t: f64,
        during: Stage,
        cause: String,
    },
}

/// The part of the loop that failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// The controller's tick, or the check of its command.
    Controller,
    /// The plant's step.
    Plant,
    /// An observer: a metric, the recorder, the cost limit.
    Observer,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Controller => "controller",
            Stage::Plant => "plant",
            Stage::Observer => "observer",
        }
    }
}

impl Stop {
    /// Whether the run ran to its end.
    pub fn completed(&self) -> bool {
        matches!(self, Stop::Completed)
    }

    /// The signal that stopped the run, if one did.
    pub fn signal(&self) -> Option<Signal> {
        match self {
            Stop::Interrupted { signal, .. } => Some(*signal),
            _ => None,
        }
    }

    /// The summary's `error` key: what stopped the run early, as a sentence (`None` if it
    /// completed).
    pub fn error(&self) -> Option<String> {
        (!self.completed()).then(|| self.to_string())
    }
}

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Stop::Completed => write!(f, "completed"),
            Stop::Interrupted { t, signal } => {
                write!(f, "at t = {t:.4} s: interrupted by {}", signal.name())
            }
            Stop::Closed { t } => write!(f, "at t = {t:.4} s: closed by the caller"),
            Stop::Diverged { t, cause } => {
                write!(f, "plant at t = {t:.4} s: the simulation diverged: {cause}")
            }
            Stop::Failed { t, during, cause } => {
                write!(f, "{} at t = {t:.4} s: {cause}", during.name())
            }
        }
    }
}

/// The summary's three keys of how a run ended: `error` and `interrupted`, derived from `stop`
/// for readers of the earlier format, and `stop` itself. Used as `#[serde(flatten, with)]`.
pub(crate) mod summary_keys {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::interface::stop::Stop;

    #[derive(Serialize)]
    struct Keys<'a> {
        error: Option<String>,
        interrupted: bool,
        stop: &'a Stop,
    }

    #[derive(Deserialize)]
    struct Read {
        #[serde(default)]
        stop: Stop,
    }

    pub fn serialize<S: Serializer>(stop: &Stop, s: S) -> Result<S::Ok, S::Error> {
        Keys {
            error: stop.error(),
            interrupted: stop.signal().is_some(),
            stop,
        }
        .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Stop, D::Error> {
        Read::deserialize(d).map(|r| r.stop)
    }
}

#[cfg(test)]
mod tests {
    use crate::interface::stop::*;

    #[test]
    fn the_derived_keys_follow_the_stop() {
        #[derive(Serialize, Deserialize)]
        struct S {
            #[serde(flatten, with = "summary_keys")]
            stop: Stop,
        }
        let closed = S {
            stop: Stop::Closed { t: 0.25 },
        };
        let v = serde_json::to_value(&closed).unwrap();
        assert_eq!(v["stop"]["kind"], "closed");
        assert_eq!(v["interrupted"], false);
        assert_eq!(v["error"], "at t = 0.2500 s: closed by the caller");
        let back: S = serde_json::from_value(v).unwrap();
        assert_eq!(back.stop, Stop::Closed { t: 0.25 });
        let int = S {
            stop: Stop::Interrupted {
                t: 1.0,
                signal: Signal::Term,
            },
        };
        let v = serde_json::to_value(&int).unwrap();
        assert_eq!(v["interrupted"], true);
        let done = serde_json::to_value(S {
            stop: Stop::Completed,
        })
        .unwrap();
        assert!(done["error"].is_null() && done["interrupted"] == false);
        // A divergence is typed in the JSON too, and its sentence says the same.
        let fast = S {
            stop: Stop::Diverged {
                t: 1.5,
                cause: Divergence::TooFast {
                    joint: 10,
                    speed: 25.0,
                    limit: 20.0,
                },
            },
        };
        let v = serde_json::to_value(&fast).unwrap();
        assert_eq!(v["stop"]["kind"], "diverged");
        assert_eq!(v["stop"]["cause"]["what"], "too_fast");
        assert_eq!(v["stop"]["cause"]["joint"], 10);
        assert_eq!(
            v["error"],
            "plant at t = 1.5000 s: the simulation diverged: joint 10 moves at 25.0 rad/s (limit 20.0)"
        );
        let back: S = serde_json::from_value(v).unwrap();
        assert_eq!(back.stop, fast.stop);
    }
}
