//! Insertion events, detected once per tick by the loop; the summary's insertion metrics and the
//! recording both take them from here, so they cannot disagree.

use std::collections::VecDeque;

use crate::interface::plant::Sample;
use crate::scenario::loaded::Scenario;
use crate::scenario::scene::{Hole, TipState};
use crate::scenario::trajectory::InsertionTrajectory;

pub use crate::scenario::COMPLETE_DEPTH_SHARE;
/// How far outside the hole radius the tip may be and still count as inside (m).
pub const INSIDE_TOLERANCE_M: f64 = 1e-3;
/// How far the peg's axis may be tilted from the hole's for a complete insertion (rad).
pub const ALIGNED_WITHIN_RAD: f64 = 0.05;
/// A jam: over this window (s) …
pub const JAM_WINDOW_S: f64 = 0.2;
/// … the tip advanced less than this (m) …
pub const JAM_PROGRESS_M: f64 = 1e-4;
/// … while the trajectory asked for it at least this much deeper (m) …
pub const JAM_LAG_M: f64 = 1e-3;
/// … and the hole pushed back along its axis with at least this force (N).
pub const JAM_FORCE_N: f64 = 0.5;

/// What happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventKind {
    /// The peg touched something for the first time (plants with contact sensing only).
    FirstContact,
    /// The tip is inside the hole at ≥ [`COMPLETE_DEPTH_SHARE`] of its depth (and not below its
    /// bottom), the peg within [`ALIGNED_WITHIN_RAD`] of the hole's axis, for the first time.
    InsertionComplete {
        /// Depth of the tip below the mouth (m).
        depth_m: f64,
    },
    /// The insertion stalled while pushing, before it was complete (see [`JAM_WINDOW_S`] and the
    /// constants after it), for the first time.
    Jam {
        /// Depth of the tip below the mouth (m).
        depth_m: f64,
        /// Whitney's wedging condition holds: stalled at a depth below μ·d (friction times the
        /// peg's diameter), where two-point contact forces can balance each other inside both
        /// friction cones and hold the peg whatever the push (tests/two_point_contact.rs).
        wedged: bool,
    },
}

/// One event at time `t` (the sample's time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
}

impl Event {
    /// The text the recording logs.
    pub fn text(&self) -> String {
        match self.kind {
            EventKind::FirstContact => "first contact between peg and hole".into(),
            EventKind::InsertionComplete { depth_m } => {
                format!("insertion complete: depth {:.2} mm", 1e3 * depth_m)
            }
            EventKind::Jam { depth_m, wedged } => format!(
                "{} at depth {:.2} mm: the tip advanced < {:.2} mm in {:.0} ms while pushing",
                if wedged {
                    "wedged (jammed below μ·d)"
                } else {
                    "jammed"
                },
                1e3 * depth_m,
                1e3 * JAM_PROGRESS_M,
                1e3 * JAM_WINDOW_S
            ),
        }
    }

    /// The recording's log level.
    pub fn level(&self) -> &'static str {
        match self.kind {
            EventKind::Jam { .. } => "WARN",
            _ => "INFO",
        }
    }
}

/// Detects the insertion events of one run.
#[derive(Clone, Debug)]
pub struct InsertionEvents {
    hole: Hole,
    /// μ·d: a jam shallower than this is a wedge.
    wedge_depth: f64,
    trajectory: InsertionTrajectory,
    /// The last depths, over [`JAM_WINDOW_S`].
    depths: VecDeque<f64>,
    window: usize,
    contact_seen: bool,
    complete_seen: bool,
    jam_seen: bool,
}

impl InsertionEvents {
    /// For the scenario's hole, the run's trajectory and control period `dt`.
    pub fn new(scenario: &Scenario, trajectory: &InsertionTrajectory, dt: f64) -> Self {
        let s = scenario.spec();
        let window = ((JAM_WINDOW_S / dt).round() as usize).max(1);
        Self {
            hole: scenario.hole(),
            wedge_depth: s.physics.friction * s.peg.across(),
            trajectory: *trajectory,
            depths: VecDeque::with_capacity(window + 1),
            window,
            contact_seen: false,
            complete_seen: false,
            jam_seen: false,
        }
    }

    /// Where the tip of `sample` is relative to the physical hole.
    pub fn tip(&self, sample: &Sample) -> TipState {
        TipState::of(
            &(sample.t_world_obj * self.hole.t_obj_hole),
            &sample.t_world_tool,
            self.hole.axis_index,
        )
    }

    /// Whether the tip is inside the hole between the completion depth and the bottom, the peg
    /// aligned with the hole.
    pub fn is_complete(&self, tip: &TipState) -> bool {
        tip.lateral < self.hole.radius + INSIDE_TOLERANCE_M
            && tip.depth >= COMPLETE_DEPTH_SHARE * self.hole.depth
            && tip.depth <= self.hole.depth + INSIDE_TOLERANCE_M
            && tip.tilt <= ALIGNED_WITHIN_RAD
    }

    /// Whether the insertion stalls while pushing: short of complete, the depth over the last
    /// window advanced less than [`JAM_PROGRESS_M`], the trajectory (at `t_control`) asks for
    /// [`JAM_LAG_M`] more, and the hole pushes back along its axis with ≥ [`JAM_FORCE_N`].
    fn is_jammed(&self, t_control: f64, sample: &Sample, tip: &TipState) -> bool {
        let Some(contact) = &sample.contact else {
            return false;
        };
        if self.depths.len() <= self.window || self.is_complete(tip) {
            return false;
        }
        let progress = tip.depth - self.depths[0];
        let target = self.trajectory.sample(t_control).pose.translation.vector;
        let commanded = -target.dot(&self.trajectory.axis);
        let push_back = self
            .hole
            .split(&contact.wrench.force_world, &sample.t_world_obj)
            .axial;
        progress < JAM_PROGRESS_M && commanded - tip.depth > JAM_LAG_M && push_back >= JAM_FORCE_N
    }

    /// Appends to `out` the events of the sample taken at `t` (the controller's time of the tick
    /// is `t_control`).
    pub fn detect(
        &mut self,
        t_control: f64,
        t: f64,
        sample: &Sample,
        tip: &TipState,
        out: &mut Vec<Event>,
    ) {
        self.depths.push_back(tip.depth);
        if self.depths.len() > self.window + 1 {
            self.depths.pop_front();
        }
        if !self.jam_seen && !self.complete_seen && self.is_jammed(t_control, sample, tip) {
            self.jam_seen = true;
            out.push(Event {
                t,
                kind: EventKind::Jam {
                    depth_m: tip.depth,
                    wedged: tip.depth < self.wedge_depth,
                },
            });
        }
        if !self.contact_seen && sample.contact.as_ref().is_some_and(|c| c.in_contact()) {
            self.contact_seen = true;
            out.push(Event {
                t,
                kind: EventKind::FirstContact,
            });
        }
        if !self.complete_seen && self.is_complete(tip) {
            self.complete_seen = true;
            out.push(Event {
                t,
                kind: EventKind::InsertionComplete { depth_m: tip.depth },
            });
        }
    }
}
