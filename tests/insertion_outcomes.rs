//! Honest insertion outcomes: success only for a tip inside the hole between the mouth and the
//! bottom with the peg aligned, and a jam when the depth stalls while pushing — in the summary and
//! as events (the recording logs the same events).

use cdsim::events::{ALIGNED_WITHIN_RAD, EventKind, InsertionEvents};
use cdsim::observer::Tick;
use cdsim::plant::Sample;
use cdsim::plants::{self, PlantKind};
use cdsim::run::Run;
use cdsim::scene::TipState;
use cdsim::spec::PegTip;
use cdsim_controller::controller::{ControlOutput, Mode};

#[test]
fn success_needs_the_tip_between_mouth_and_bottom_and_the_peg_aligned() {
    let s = cdsim_suite::load("hole_z");
    let run = Run::new(&s, None).unwrap();
    let e = InsertionEvents::new(&s, &run.trajectory, run.dt());
    let depth = s.spec.hole.depth;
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
    let mut s = cdsim_suite::load("hole_z");
    s.spec.peg.tip = PegTip::Flat;
    s.spec.hole.chamfer = 0.0;
    s.spec.task.misalignment_offset = [0.0; 2];
    s.spec.task.misalignment_tilt = [0.0; 2];
    s.spec.task.hole_position_error = [0.0015, 0.0];
    s.spec.task.duration = 7.0;
    let mut run = Run::new(&s, Some(Mode::Fixed)).unwrap();
    let mut plant = plants::build(PlantKind::Physics, &run).unwrap();
    let mut jams = Vec::new();
    let mut events = |tick: &Tick, _: &ControlOutput, _: &Sample| -> cdsim::Result<()> {
        jams.extend(
            tick.events
                .iter()
                .filter(|e| matches!(e.kind, EventKind::Jam { .. }))
                .map(|e| e.t),
        );
        Ok(())
    };
    let summary = run.execute(plant.as_mut(), &mut [&mut events]);
    let p = summary.physics.as_ref().unwrap();
    assert!(summary.error.is_none(), "{:?}", summary.error);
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
