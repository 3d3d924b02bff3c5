//! Insertion events, detected once per tick by the loop; the summary's insertion metrics and the
//! recording both take them from here, so they cannot disagree.

use crate::plant::Sample;
use crate::scenario::Scenario;
use crate::scene::{TipState, hole_radius};

/// Share of the hole depth the tip must reach for the insertion to count as complete.
pub const COMPLETE_DEPTH_SHARE: f64 = 0.95;
/// How far outside the hole radius the tip may be and still count as inside (m).
pub const INSIDE_TOLERANCE_M: f64 = 1e-3;

/// What happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventKind {
    /// The peg touched something for the first time (plants with contact sensing only).
    FirstContact,
    /// The tip is inside the hole at ≥ [`COMPLETE_DEPTH_SHARE`] of its depth, for the first time.
    InsertionComplete {
        /// Depth of the tip below the mouth (m).
        depth_m: f64,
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
        }
    }
}

/// Detects the insertion events of one run.
#[derive(Clone, Debug)]
pub struct InsertionEvents {
    axis: usize,
    t_obj_hole: nalgebra::Isometry3<f64>,
    hole_radius: f64,
    hole_depth: f64,
    contact_seen: bool,
    complete_seen: bool,
}

impl InsertionEvents {
    /// For the scenario's hole.
    pub fn new(scenario: &Scenario) -> Self {
        let s = &scenario.spec;
        Self {
            axis: s.object.hole_axis.index(),
            t_obj_hole: scenario.t_obj_hole(),
            hole_radius: hole_radius(&s.peg, &s.hole),
            hole_depth: s.hole.depth,
            contact_seen: false,
            complete_seen: false,
        }
    }

    /// Where the tip of `sample` is relative to the physical hole.
    pub fn tip(&self, sample: &Sample) -> TipState {
        TipState::of(
            &(sample.t_world_obj * self.t_obj_hole),
            &sample.t_world_tool,
            self.axis,
        )
    }

    /// Whether the tip is inside the hole at the completion depth.
    pub fn is_complete(&self, tip: &TipState) -> bool {
        tip.lateral < self.hole_radius + INSIDE_TOLERANCE_M
            && tip.depth >= COMPLETE_DEPTH_SHARE * self.hole_depth
    }

    /// Appends to `out` the events of the sample taken at `t`.
    pub fn detect(&mut self, t: f64, sample: &Sample, tip: &TipState, out: &mut Vec<Event>) {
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
