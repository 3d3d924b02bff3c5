//! The NIST task board's parts by name (`[part] nist`): what a name fills, what a field beside it
//! overrides, how an edit of the name re-fills, and what the summary says; and a rectangular
//! peg's roll, started off and turned back by the stroke.

use cdsim::metrics::summary::PartSummary;
use cdsim::run::{PlantKind, RunJob};
use cdsim::scenario::Section;

#[test]
fn a_named_part_fills_peg_and_hole_and_a_field_beside_it_wins_and_is_named() {
    let s = cdsim_suite::load("nist/round_8_z");
    let (peg, hole) = (&s.spec().peg, &s.spec().hole);
    assert_eq!((peg.shape, peg.diameter), (Section::Round, 0.007986));
    assert!(
        (hole.clearance - 0.000114).abs() < 1e-12,
        "{}",
        hole.clearance
    );
    assert!((hole.chamfer - 0.00081).abs() < 1e-12, "{}", hole.chamfer);
    assert!(s.spec().part.overridden.is_empty());

    // A sweep's edit of the name fills the other part's figures.
    let ket = cdsim_suite::edit(&s, &[("part.nist", "ket_12".into())]);
    let peg = &ket.spec().peg;
    assert_eq!(
        (peg.shape, peg.width, peg.height),
        (Section::Rectangular, 0.012, 0.008)
    );
    assert!((ket.spec().hole.clearance - 0.000217).abs() < 1e-12);

    // A field beside the name wins, is listed, and stays through a typed edit and a new name.
    let wider = cdsim_suite::edit(&s, &[("hole.clearance", 0.0003.into())]);
    assert_eq!(wider.spec().hole.clearance, 0.0003);
    assert_eq!(wider.spec().part.overridden, ["hole.clearance"]);
    let typed = wider.edited(|t| t.physics.friction = 0.3).unwrap();
    assert_eq!(typed.spec().part.overridden, ["hole.clearance"]);
    let renamed = cdsim_suite::edit(&typed, &[("part.nist", "round_16".into())]);
    assert_eq!(renamed.spec().hole.clearance, 0.0003);
    assert_eq!(renamed.spec().peg.diameter, 0.015983);

    let summary = RunJob::new(PlantKind::Kinematic).execute(&wider).unwrap();
    assert_eq!(
        summary.part,
        Some(PartSummary {
            nist: "round_8".into(),
            overridden: vec!["hole.clearance".into()],
        })
    );
    let plain = RunJob::new(PlantKind::Kinematic)
        .execute(&cdsim_suite::load("hole_z"))
        .unwrap();
    assert_eq!(plain.part, None);
}

#[test]
fn the_contact_softness_follows_the_clearance_unless_given() {
    let hz = |name: &str| {
        let s = cdsim_suite::load(name);
        s.spec().physics.contact_frequency(&s.spec().hole)
    };
    // The shipped 0.4 mm part keeps its 240 Hz; the board's 0.114 mm one is √(0.2 / 0.057) × it.
    assert_eq!(hz("hole_z"), 240.0);
    let round_8 = hz("nist/round_8_z");
    assert!(
        (round_8 - 240.0 * (0.2f64 / 0.057).sqrt()).abs() < 1e-9,
        "{round_8}"
    );
    assert_eq!(hz("nist/round_16_z"), 240.0);
    let given = cdsim_suite::edit(
        &cdsim_suite::load("nist/round_8_z"),
        &[("physics.contact_frequency_hz", 300.0.into())],
    );
    assert_eq!(
        given.spec().physics.contact_frequency(&given.spec().hole),
        300.0
    );
}

/// KET 12 started 30 mrad rolled about the hole axis: it starts that far off its hole's sides,
/// the stroke turns it back, and it ends inserted and square (the roll a fraction of what the
/// clearance allows, 0.217 mm over 12 mm: 18 mrad).
#[test]
fn a_rolled_ket_pin_is_turned_square_by_the_stroke_and_inserts() {
    let s = cdsim_suite::edit(
        &cdsim_suite::load("nist/ket_12_z"),
        &[("task.misalignment_roll", 0.03.into())],
    );
    let cell = s.cell();
    let q0 = s.start_configuration(&cell).unwrap();
    let start = cell.state(&q0).t_obj_tool;
    let roll = cdsim::scenario::scene::roll(&start, 2);
    assert!((roll - 0.03).abs() < 1e-6, "start roll {roll}");
    let target = s.trajectory(&start);
    let end = target.sample(target.t_end()).pose;
    assert!(cdsim::scenario::scene::roll(&end, 2).abs() < 1e-9);

    let summary = RunJob::new(PlantKind::Physics).execute(&s).unwrap();
    let p = summary.physics.unwrap();
    let left = p.roll_error_final_rad.unwrap();
    eprintln!(
        "rolled 30 mrad: success {}, final roll {:.2} mrad",
        p.success,
        1e3 * left
    );
    assert!(p.success);
    assert!(left.abs() < 0.005, "final roll {left}");
    // Refused: a start turned beyond a misalignment, with the field to fix.
    let turned = cdsim_suite::edit(
        &cdsim_suite::load("nist/ket_12_z"),
        &[(
            "tool.flange_to_tool.rpy",
            cdsim_suite::array(&[0.0, 0.0, 0.5]),
        )],
    );
    let e = RunJob::new(PlantKind::Kinematic)
        .execute(&turned)
        .unwrap_err()
        .to_string();
    assert!(e.contains("tool.flange_to_tool"), "{e}");
}
