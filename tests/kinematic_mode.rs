//! The closed loop without physics (the kinematic plant): CDS+CMS beats CMS alone and the paper's 27–30 %, while
//! the object stays put and the relative pose holds.

use cdsim::metrics::summary::Summary;
use cdsim::run::{PlantKind, RunJob};
use cdsim_controller::controller::Mode;

fn run(name: &str, mode: Mode) -> Summary {
    let s = RunJob::new(PlantKind::Kinematic)
        .mode(mode)
        .execute(&cdsim_suite::load(name))
        .unwrap();
    assert!(s.stop.completed(), "{name}: {:?}", s.stop);
    s
}

#[test]
fn cds_cms_beats_cms_only_and_the_paper_on_every_shipped_scenario() {
    for (name, _) in cdsim_suite::SHIPPED {
        let cms = run(name, Mode::CmsOnly);
        let cds = run(name, Mode::CdsCms);
        assert!(
            cds.e_k_final < 0.27,
            "{name}: e_K final {:.3}",
            cds.e_k_final
        );
        assert!(
            cds.e_k_final < cms.e_k_final,
            "{name}: cds {:.3} vs cms {:.3}",
            cds.e_k_final,
            cms.e_k_final
        );
        assert!(cds.e_k_final < cds.e_k_initial, "{name}: e_K did not fall");
        // First and second tasks hold while the posture changes.
        assert!(
            cds.object_position_drift_m < 1e-4,
            "{name}: drift {:.2e} m",
            cds.object_position_drift_m
        );
        assert!(
            cds.relative_pose_error_hold_m < 1e-4,
            "{name}: {:.2e} m",
            cds.relative_pose_error_hold_m
        );
        assert!(
            cds.relative_pose_error_hold_rad < 1e-3,
            "{name}: {:.2e} rad",
            cds.relative_pose_error_hold_rad
        );
        // CDS really moved the posture (the paper's Fig. 4 B → C).
        assert!(
            cds.max_joint_excursion_rad > 0.2,
            "{name}: posture barely moved"
        );
    }
}

#[test]
fn fixed_mode_keeps_the_joint_stiffness() {
    let name = "hole_z";
    let s = run(name, Mode::Fixed);
    let k0 = cdsim_suite::load(name).joint_stiffness();
    for (a, b) in s.k_joint_final.iter().zip(k0.iter()) {
        assert_eq!(a, b);
    }
    // K_c moves only with the posture: it is Eq. 3 at the final posture with the start's K_J.
    let scenario = cdsim_suite::load(name);
    let cell = scenario.cell();
    let q: Vec<f64> = s.q_a_final.iter().chain(&s.q_b_final).copied().collect();
    let state = cell.state(&cdsim_controller::CellVector::from_column_slice(&q));
    let k_c = cdsim_controller::stiffness::cartesian_stiffness(&state.j_rel, &k0, None).unwrap();
    for i in 0..6 {
        for j in 0..6 {
            assert!((s.k_c_final[i][j] - k_c[(i, j)]).abs() < 1e-9 * k_c.amax());
        }
    }
}

#[test]
fn same_scenario_gives_the_same_summary() {
    let a = run("hole_y", Mode::CdsCms);
    let b = run("hole_y", Mode::CdsCms);
    let strip = |s: &Summary| {
        let mut v = serde_json::to_value(s).unwrap();
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    assert_eq!(strip(&a), strip(&b));
}

/// A plant the caller built ([`RunJob::with_plant`]) runs under the same loop: the built-in
/// kinematic plant, handed over as an external one, gives the kinematic run's numbers bit for
/// bit; an external kind without its plant is refused by name.
#[test]
fn a_caller_s_plant_runs_under_the_same_loop() {
    use cdsim::error::Error;
    use cdsim::run::kinematic::KinematicPlant;
    use cdsim::run::{Plant, Sample};
    use cdsim_controller::interface::JointCommand;

    struct Theirs(KinematicPlant);
    impl Plant for Theirs {
        fn kind(&self) -> PlantKind {
            PlantKind::External
        }
        fn sample(&self) -> &Sample {
            self.0.sample()
        }
        fn advance(&mut self, cmd: &JointCommand, dt: f64) -> Result<&Sample, Error> {
            self.0.advance(cmd, dt)
        }
    }

    let s = cdsim_suite::load("hole_z");
    let cell = s.cell();
    let q0 = s.start_configuration(&cell).unwrap();
    let theirs = RunJob::new(PlantKind::Kinematic)
        .with_plant(Box::new(Theirs(KinematicPlant::new(cell, q0))))
        .execute(&s)
        .unwrap();
    let ours = run("hole_z", Mode::CdsCms);
    assert_eq!(theirs.plant, PlantKind::External);
    assert_eq!(theirs.steps, ours.steps);
    assert_eq!(theirs.e_k_final.to_bits(), ours.e_k_final.to_bits());
    assert_eq!(theirs.q_b_final, ours.q_b_final);

    let refused = RunJob::new(PlantKind::External).execute(&s).unwrap_err();
    assert!(refused.to_string().contains("with_plant"), "{refused}");
}
