//! Spiral search against the paper's controller where the hole is beyond what chamfer and
//! clearance capture: hole_z with the physical hole 3 mm off the planned one (the chamfer
//! plus the radial clearance capture ≈ 1.2 mm). The paper's controller lands on the block's face
//! and stalls there; the spiral search stalls, searches, drops in and inserts.

use cdsim::run::{PlantKind, RunJob};

fn run(kind: &str) -> cdsim::run::Summary {
    let s = cdsim_suite::edit(
        &cdsim_suite::load("hole_z"),
        &[
            (
                "task.hole_position_error",
                cdsim_suite::array(&[0.003, 0.0]),
            ),
            ("controller.kind", kind.into()),
        ],
    );
    let summary = RunJob::new(PlantKind::Physics).execute(&s).unwrap();
    assert!(summary.stop.completed(), "{kind}: {:?}", summary.stop);
    summary
}

#[test]
fn spiral_search_inserts_where_the_paper_s_controller_stalls_on_the_face() {
    let paper = run("cds");
    let p = paper.physics.as_ref().unwrap();
    assert!(!p.success && p.jammed, "cds: {p:?}");
    assert!(
        p.max_insertion_depth_m < 0.001,
        "cds went {} m in",
        p.max_insertion_depth_m
    );
    let spiral = run("spiral_search");
    assert_eq!(
        (spiral.controller.as_str(), spiral.mode),
        ("spiral_search", None)
    );
    let s = spiral.physics.as_ref().unwrap();
    assert!(s.success, "spiral: depth {} m", s.max_insertion_depth_m);
    // It found the hole 3 mm off: the tip ends ~3 mm from the planned axis, in the bore.
    eprintln!(
        "3 mm off: cds jammed at {:.3} s ({:.2} mm); spiral inserted at {:.3} s, peaks lateral {:.2} N axial {:.2} N",
        p.jam_time_s.unwrap(),
        1e3 * p.jam_depth_m.unwrap(),
        s.time_to_insert_s.unwrap(),
        s.peak_lateral_force_n,
        s.peak_axial_force_n
    );
}

#[test]
fn spiral_search_parameters_are_checked_by_name() {
    let s = cdsim_suite::load("hole_z");
    for (path, value, needle) in [
        (
            "controller.spiral_search.pich",
            toml::Value::Float(0.001),
            "pich",
        ),
        (
            "controller.spiral_search.pitch",
            toml::Value::Float(-0.001),
            "controller.spiral_search.pitch",
        ),
        ("controller.spiral_search.stiffness", "soft".into(), "soft"),
    ] {
        let s = cdsim_suite::edit(
            &s,
            &[("controller.kind", "spiral_search".into()), (path, value)],
        );
        let e = RunJob::new(PlantKind::Kinematic)
            .execute(&s)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("hole_z.toml") && e.contains(needle),
            "{path}: {e}"
        );
    }
    // A table of a kind nobody registered, and an unknown kind, list the registered kinds.
    for (path, value) in [
        ("controller.nope.x", toml::Value::Float(1.0)),
        ("controller.kind", "nope".into()),
    ] {
        let s = cdsim_suite::edit(&s, &[(path, value)]);
        let e = RunJob::new(PlantKind::Kinematic)
            .execute(&s)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("nope") && e.contains("`cds`") && e.contains("`spiral_search`"),
            "{e}"
        );
    }
    // The paper's own kind has no sub-table: `controller.cds.mode` would be read by nobody.
    let s = cdsim_suite::edit(&s, &[("controller.cds.mode", "fixed".into())]);
    let e = RunJob::new(PlantKind::Kinematic)
        .execute(&s)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("hole_z.toml")
            && e.contains("controller.cds.mode")
            && e.contains("(controller.mode)"),
        "{e}"
    );
}
