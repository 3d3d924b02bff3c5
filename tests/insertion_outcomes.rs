//! Honest insertion outcomes: success only for a tip inside the hole between the mouth and the
//! bottom with the peg aligned, and a jam when the depth stalls while pushing — in the summary and
//! as events (the recording logs the same events).

use cdsim::interface::events::{ALIGNED_WITHIN_RAD, EventKind, InsertionEvents};
use cdsim::interface::observer::Tick;
use cdsim::interface::observer::TickOutput;
use cdsim::interface::plant::Sample;
use cdsim::run::Run;
use cdsim::scenario::PegTip;
use cdsim::scenario::scene::TipState;
use cdsim_controller::controller::Mode;

#[test]
fn success_needs_the_tip_between_mouth_and_bottom_and_the_peg_aligned() {
    let s = cdsim_suite::load("hole_z");
    let run = Run::new(&s, None).unwrap();
    let e = InsertionEvents::new(&s, &run.trajectory, run.dt());
    let depth = s.spec().hole.depth;
    let tip = |depth, lateral, tilt| TipState {
        depth,
        lateral,
        tilt,
    };
    assert!(e.is_complete(&tip(0.96 * depth, 0.0, 0.0)));
    assert!(!e.is_complete(&tip(0.90 * depth, 0.0, 0.0)), "too shallow");
    assert!(
        !e.is_complete(&tip(depth + 0.01, 0.0, 0.0)),
        "below the bottom"
    );
    assert!(
        !e.is_complete(&tip(0.96 * depth, 0.02, 0.0)),
        "beside the hole"
    );
    assert!(
        !e.is_complete(&tip(0.96 * depth, 0.0, 2.0 * ALIGNED_WITHIN_RAD)),
        "tilted"
    );
}

#[test]
fn a_flat_peg_landing_beside_an_unchamfered_hole_jams_and_says_so() {
    // 1.5 mm of hole-position error, no chamfer: the flat tip lands on the block's top face and
    // stays there, pressed by the springs, while the trajectory asks for 40 mm more.
    use cdsim_suite::array;
    let s = cdsim_suite::edit(
        &cdsim_suite::load("hole_z"),
        &[
            ("peg.tip", cdsim_suite::value(PegTip::Flat)),
            ("hole.chamfer", 0.0.into()),
            ("task.misalignment_offset", array(&[0.0; 2])),
            ("task.misalignment_tilt", array(&[0.0; 2])),
            ("task.hole_position_error", array(&[0.0015, 0.0])),
            ("task.duration", 7.0.into()),
        ],
    );
    let mut jams = Vec::new();
    let mut events = |tick: &Tick, _: &TickOutput, _: &Sample| -> cdsim::Result<()> {
        jams.extend(
            tick.events
                .iter()
                .filter(|e| matches!(e.kind, EventKind::Jam { .. }))
                .map(|e| e.t),
        );
        Ok(())
    };
    let summary = cdsim_suite::run_physics(&s, Mode::Fixed, &mut events);
    let p = summary.physics.as_ref().unwrap();
    assert!(
        !p.success,
        "reported success at depth {:.2} mm",
        1e3 * p.max_insertion_depth_m
    );
    assert!(
        p.jammed,
        "no jam: depth {:.2} mm",
        1e3 * p.max_insertion_depth_m
    );
    let depth = p.jam_depth_m.unwrap();
    assert!(
        depth.abs() < 1e-3,
        "jammed at {:.2} mm, not on the top face",
        1e3 * depth
    );
    assert_eq!(
        jams,
        vec![p.jam_time_s.unwrap()],
        "one jam event, the summary's"
    );
}
