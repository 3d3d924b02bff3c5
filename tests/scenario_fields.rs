//! Every field of a scenario file has an effect, and this test shows which: each field is changed
//! alone in `hole_z` and something it should move must move — the `inspect` report, the summary
//! of a whole kinematic run, the model the physics integrates ([`CellWorld::describe`]) or a short
//! physics run. The list of fields is read from the scenario type itself (serialised with its
//! optional fields as nulls), so a new field without an entry here fails the test.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use cdsim::Scenario;
use cdsim::interface::plant::ContactReading;
use cdsim::physics::PhysicsPlant;
use cdsim::run::Run;
use cdsim::run::{PlantKind, RunJob};
use cdsim::studies::inspect::{InspectReport, Overrides};
use serde_json::Value;

/// What a field is expected to move.
#[derive(Clone, Copy, Debug)]
enum Probe {
    /// `cdsim inspect --json` at the start (kinematics, K_J, K_c, run cost).
    Report,
    /// The summary of a whole kinematic run (timing left out).
    Kinematic,
    /// The physics model after one control tick.
    World,
    /// The summary of a 0.1 s physics run.
    Physics,
}

/// One field's change: dotted path, the new value (TOML), the probe, and settings applied to both
/// the unchanged and the changed scenario (where the field only acts in their presence).
struct Change {
    field: &'static str,
    value: &'static str,
    probe: Probe,
    context: &'static [(&'static str, &'static str)],
}

const fn change(field: &'static str, value: &'static str, probe: Probe) -> Change {
    Change {
        field,
        value,
        probe,
        context: &[],
    }
}

/// A rectangular 12 × 8 mm peg (the context of its section's fields).
const RECTANGULAR: &[(&str, &str)] = &[
    ("peg.shape", "\"rectangular\""),
    ("peg.width", "0.012"),
    ("peg.height", "0.008"),
];

/// A copy of the arm URDF with `lwr_link_3` twice as heavy (for `cell.urdf`).
const HEAVIER_URDF: &str = "<heavier urdf>";

/// The vendored Panda's URDF and its package folder (absolute paths, written at run time).
const PANDA_URDF: &str = "<panda urdf>";
const VENDORED: &str = "<vendored packages>";

/// hole_z's cell made of two Pandas (the settings of assets/scenarios/panda_hole_z.toml): the
/// context of the fields that only act on a robot with meshes and a hand.
const PANDA: &[(&str, &str)] = &[
    ("cell.urdf", PANDA_URDF),
    ("cell.base_link", "\"panda_link0\""),
    ("cell.flange_link", "\"panda_link8\""),
    ("cell.packages", VENDORED),
    (
        "arm_a.q_init",
        "[-0.5698441809, -0.7827777539, 0.5360524352, -2.3212539677, 2.1484595431, 2.9507043956, 1.3581803997]",
    ),
    (
        "arm_b.q_init",
        "[-0.6694591521, -0.7939550726, 0.5985726293, -2.3113928921, 2.1392293859, 2.8984122734, 1.4115818650]",
    ),
    ("object.flange_to_object.xyz", "[0.0, 0.0, 0.15]"),
    ("tool.flange_to_tool.xyz", "[0.0, 0.0, 0.18]"),
];

const fn on_panda(field: &'static str, value: &'static str, probe: Probe) -> Change {
    Change {
        field,
        value,
        probe,
        context: PANDA,
    }
}

use Probe::*;
const CHANGES: &[Change] = &[
    change("name", "\"renamed\"", Kinematic),
    change("description", "\"another text\"", Kinematic),
    change("cell.urdf", HEAVIER_URDF, World),
    // No other base or flange link gives a 7-joint chain with another pose (the flange sits on
    // link 7 without offset): the effect is that the scenario is refused.
    change("cell.base_link", "\"lwr_link_1\"", Report),
    change("cell.flange_link", "\"lwr_link_6\"", Report),
    // A folder without the meshes: the scenario is refused, naming the mesh.
    on_panda(
        "cell.packages",
        "{ example-robot-data = \"/nonexistent\" }",
        Report,
    ),
    change("arm_a.urdf", HEAVIER_URDF, World),
    change("arm_a.base_link", "\"lwr_link_1\"", Report),
    change("arm_a.flange_link", "\"lwr_link_6\"", Report),
    on_panda(
        "arm_a.flange_fixed_joints",
        "{ panda_finger_joint1 = 0.02 }",
        World,
    ),
    // The Panda file has no joint outside the arm: a name is refused (the dual-arm test
    // shows a value's effect).
    on_panda("arm_a.fixed_joints", "{ head_pan = 0.5 }", Report),
    on_panda("arm_a.collision", "\"decomposition\"", World),
    change("arm_b.urdf", HEAVIER_URDF, World),
    change("arm_b.base_link", "\"lwr_link_1\"", Report),
    change("arm_b.flange_link", "\"lwr_link_6\"", Report),
    on_panda(
        "arm_b.flange_fixed_joints",
        "{ panda_finger_joint1 = 0.02 }",
        World,
    ),
    on_panda("arm_b.fixed_joints", "{ head_pan = 0.5 }", Report),
    on_panda("arm_b.collision", "\"decomposition\"", World),
    // Where `cdsim place` puts the mouth: inspect reports how far the start is from it.
    change(
        "object.world_pose",
        "{ xyz = [0.5, 0.0, 0.65], rpy = [0.0, 1.5707963267948966, 0.0] }",
        Report,
    ),
    change("arm_a.base.xyz", "[0.0, 0.01, 0.0]", Report),
    change("arm_a.base.rpy", "[0.0, 0.0, 0.01]", Report),
    change(
        "arm_a.q_init",
        "[0.03, 0.0082040632, -0.0202938228, 1.7347209922, 0.0009539821, 0.1557223858, -0.0011089172]",
        Report,
    ),
    change(
        "arm_a.joint_stiffness",
        "[500.0, 360.0, 300.0, 240.0, 180.0, 120.0, 80.0]",
        Report,
    ),
    change("arm_b.base.xyz", "[1.1, 0.01, 0.0]", Report),
    change("arm_b.base.rpy", "[0.0, 0.0, 3.13]", Report),
    change(
        "arm_b.q_init",
        "[0.0, -0.0018028547, 0.0103704232, 1.7247491100, 0.0001060023, 0.1557555421, -0.0001234151]",
        Report,
    ),
    change(
        "arm_b.joint_stiffness",
        "[500.0, 360.0, 300.0, 240.0, 180.0, 120.0, 80.0]",
        Report,
    ),
    change("object.flange_to_object.xyz", "[0.0, 0.0, 0.061]", Report),
    change("object.flange_to_object.rpy", "[0.0, 0.0, 0.01]", Report),
    change("object.hole_axis", "\"x\"", Kinematic),
    change("tool.flange_to_tool.xyz", "[0.0, 0.0, 0.097]", Report),
    change("tool.flange_to_tool.rpy", "[0.0, 0.0, 0.01]", Report),
    change("controller.kind", "\"spiral_search\"", Kinematic),
    change("controller.mode", "\"fixed\"", Kinematic),
    change("controller.rate_hz", "500.0", Kinematic),
    change("controller.k_ps", "4.0", Kinematic),
    change("controller.task_damping", "1e-3", Kinematic),
    change("controller.stiffness_damping", "1e-2", Kinematic),
    change("controller.object_gain", "10.0", Kinematic),
    change("controller.relative_gain", "10.0", Kinematic),
    change("controller.max_joint_speed", "0.05", Kinematic),
    change("controller.limit_margin", "1.0", Kinematic),
    Change {
        field: "controller.limit_gain",
        value: "1.0",
        probe: Kinematic,
        // Joint 4 (1.73 rad) is 0.36 rad from its limit: active only with a wide margin.
        context: &[("controller.limit_margin", "1.0")],
    },
    change(
        "controller.k_scales_a",
        "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
        Kinematic,
    ),
    change(
        "controller.k_scales_b",
        "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
        Kinematic,
    ),
    change("controller.k_cms_bounds", "[390.0, 410.0]", Kinematic),
    change("controller.posture_weight", "5.0", Kinematic),
    change(
        "stiffness.translational",
        "[300.0, 1000.0, 300.0]",
        Kinematic,
    ),
    change("stiffness.rotational", "[20.0, 30.0, 30.0]", Kinematic),
    // Replaces the diagonal form (see `set`).
    change(
        "stiffness.matrix",
        "[[300.0, 50.0, 0.0, 0.0, 0.0, 0.0], [50.0, 300.0, 0.0, 0.0, 0.0, 0.0], \
         [0.0, 0.0, 1000.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 30.0, 0.0, 0.0], \
         [0.0, 0.0, 0.0, 0.0, 30.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 30.0]]",
        Kinematic,
    ),
    change("task.duration", "7.0", Kinematic),
    change("task.hold", "3.0", Kinematic),
    change("task.insertion_time", "2.5", Kinematic),
    change("task.depth", "0.039", Kinematic),
    change("task.sample_rate_hz", "25.0", Kinematic),
    change("task.misalignment_offset", "[0.0, 0.0]", Kinematic),
    change("task.misalignment_tilt", "[0.0, 0.0]", Kinematic),
    change("task.hole_position_error", "[0.0, 0.0005]", World),
    change("task.hole_orientation_error", "[0.005, 0.0]", World),
    change("physics.substeps", "2", World),
    change("physics.stabilization_iterations", "4", World),
    change("physics.damping_ratio", "1.0", World),
    change("physics.friction", "0.2", World),
    change("physics.prediction_distance", "0.001", World),
    change("physics.active_contact_distance", "0.0001", World),
    change("physics.contact_frequency_hz", "120.0", World),
    change("physics.contact_damping_ratio", "0.5", World),
    change("physics.max_joint_speed", "1e-4", Physics),
    change("physics.length_unit", "1.0", World),
    // hole_z gives diameter, clearance and chamfer itself: the shape is what the name changes.
    change("part.nist", "\"ket_12\"", World),
    Change {
        field: "peg.shape",
        value: "\"rectangular\"",
        probe: World,
        context: &[("peg.width", "0.012"), ("peg.height", "0.008")],
    },
    Change {
        field: "peg.width",
        value: "0.013",
        probe: World,
        context: RECTANGULAR,
    },
    Change {
        field: "peg.height",
        value: "0.009",
        probe: World,
        context: RECTANGULAR,
    },
    change("task.misalignment_roll", "0.02", Kinematic),
    change("peg.diameter", "0.019", World),
    change("peg.length", "0.07", World),
    change("peg.density", "2700.0", World),
    change("peg.tip", "\"round\"", World),
    Change {
        field: "peg.edge_radius",
        value: "0.001",
        probe: World,
        context: &[("peg.tip", "\"flat\"")],
    },
    change("hole.clearance", "0.0006", World),
    change("hole.depth", "0.039", World),
    change("hole.block_width", "0.07", World),
    change("hole.bottom", "0.03", World),
    change("hole.segments", "16", World),
    change("hole.chamfer", "0.0015", World),
    change("hole.density", "7850.0", World),
    // [sensors]: the summary keeps each channel's rms error, so every field shows there.
    Change {
        field: "sensors.seed",
        value: "3",
        probe: Kinematic,
        context: &[("sensors.joint_angle.noise", "1e-4")],
    },
    change("sensors.joint_angle.noise", "1e-3", Kinematic),
    change("sensors.joint_angle.bias", "1e-3", Kinematic),
    change("sensors.joint_angle.drift", "1e-3", Kinematic),
    change("sensors.joint_angle.quantum", "1e-3", Kinematic),
    change("sensors.joint_angle.cutoff_hz", "20.0", Kinematic),
    change("sensors.joint_velocity.noise", "1e-3", Kinematic),
    change("sensors.joint_velocity.bias", "1e-3", Kinematic),
    change("sensors.joint_velocity.drift", "1e-3", Kinematic),
    change("sensors.joint_velocity.quantum", "1e-3", Kinematic),
    change("sensors.joint_velocity.cutoff_hz", "20.0", Kinematic),
    change("sensors.force.noise", "1e-3", Physics),
    change("sensors.force.bias", "1e-3", Physics),
    change("sensors.force.drift", "1e-3", Physics),
    change("sensors.force.quantum", "1e-3", Physics),
    Change {
        field: "sensors.force.cutoff_hz",
        value: "20.0",
        probe: Physics,
        context: &[("sensors.force.noise", "0.1")],
    },
    change("sensors.torque.noise", "1e-3", Physics),
    change("sensors.torque.bias", "1e-3", Physics),
    change("sensors.torque.drift", "1e-3", Physics),
    change("sensors.torque.quantum", "1e-3", Physics),
    Change {
        field: "sensors.torque.cutoff_hz",
        value: "20.0",
        probe: Physics,
        context: &[("sensors.torque.noise", "0.1")],
    },
    change("sensors.external_torque.noise", "1e-3", Physics),
    change("sensors.external_torque.bias", "1e-3", Physics),
    change("sensors.external_torque.drift", "1e-3", Physics),
    change("sensors.external_torque.quantum", "1e-3", Physics),
    Change {
        field: "sensors.external_torque.cutoff_hz",
        value: "20.0",
        probe: Physics,
        context: &[("sensors.external_torque.noise", "0.1")],
    },
    // [interface]: the summary keeps the link's counts and the velocity's error.
    change("interface.control_period", "0.004", Kinematic),
    change("interface.latency", "2", Kinematic),
    change("interface.jitter", "2", Kinematic),
    change("interface.packet_loss", "0.2", Kinematic),
    Change {
        field: "interface.seed",
        value: "3",
        probe: Kinematic,
        context: &[("interface.packet_loss", "0.2")],
    },
    change("interface.velocity", "\"estimated\"", Kinematic),
    Change {
        field: "interface.velocity_cutoff_hz",
        value: "20.0",
        probe: Kinematic,
        context: &[("interface.velocity", "\"estimated\"")],
    },
    change("presets", "[\"ati_mini45\"]", Physics),
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// Sets `path` = `value` (TOML) in a scenario document.
fn set(doc: &mut toml::Table, path: &str, value: &str) {
    let value: toml::Value =
        toml::from_str::<toml::Table>(&format!("v = {value}")).unwrap()["v"].clone();
    let (tables, key) = match path.rsplit_once('.') {
        Some((t, k)) => (t.split('.').collect::<Vec<_>>(), k),
        None => (vec![], path),
    };
    let mut t = doc;
    for name in tables {
        t = t
            .entry(name)
            .or_insert_with(|| toml::Value::Table(Default::default()))
            .as_table_mut()
            .unwrap();
    }
    if path == "stiffness.matrix" {
        t.clear();
    }
    t.insert(key.to_string(), value);
}

/// `hole_z` with `settings` applied, written to `dir` (its URDF path made absolute) and loaded.
fn scenario(dir: &Path, tag: &str, settings: &[(&str, &str)]) -> cdsim::Result<Scenario> {
    let text = std::fs::read_to_string(root().join("assets/scenarios/hole_z.toml")).unwrap();
    let mut doc: toml::Table = toml::from_str(&text).unwrap();
    let urdf = root().join("assets/urdf/kuka_lwr4.urdf");
    set(
        &mut doc,
        "cell.urdf",
        &format!("{:?}", urdf.display().to_string()),
    );
    for (path, value) in settings {
        if *value == HEAVIER_URDF {
            let heavier = dir.join("heavier.urdf");
            let text = std::fs::read_to_string(&urdf).unwrap();
            let link3 = text.find("<link name=\"lwr_link_3\">").unwrap();
            let mass = link3 + text[link3..].find("<mass value=\"").unwrap() + 13;
            let end = mass + text[mass..].find('"').unwrap();
            let m: f64 = text[mass..end].parse().unwrap();
            let changed = format!("{}{}{}", &text[..mass], 2.0 * m, &text[end..]);
            std::fs::write(&heavier, changed).unwrap();
            set(
                &mut doc,
                path,
                &format!("{:?}", heavier.display().to_string()),
            );
        } else if *value == PANDA_URDF {
            let panda = root()
                .join("assets/robots/example-robot-data/robots/panda_description/urdf/panda.urdf");
            set(
                &mut doc,
                path,
                &format!("{:?}", panda.display().to_string()),
            );
        } else if *value == VENDORED {
            let dir = root().join("assets/robots/example-robot-data");
            set(
                &mut doc,
                path,
                &format!("{{ example-robot-data = {:?} }}", dir.display().to_string()),
            );
        } else {
            set(&mut doc, path, value);
        }
    }
    let file = dir.join(format!("{tag}.toml"));
    std::fs::write(&file, toml::to_string(&doc).unwrap()).unwrap();
    Scenario::load(&file)
}

/// A summary as JSON without what differs between identical runs (wall time) or names the file.
fn summary_json(s: &cdsim::metrics::summary::Summary) -> Value {
    let mut v = serde_json::to_value(s).unwrap();
    v.as_object_mut().unwrap().remove("timing");
    v
}

/// What `probe` sees of a scenario (or its error).
fn observe(probe: Probe, s: cdsim::Result<Scenario>) -> String {
    let s = match s {
        Ok(s) => s,
        Err(e) => {
            // The path differs between the two files: keep the message after it.
            let e = e.to_string();
            return format!("error: {}", e.split_once(".toml: ").map_or(&*e, |x| x.1));
        }
    };
    let outcome: cdsim::Result<String> = (|| match probe {
        Report => {
            Ok(serde_json::to_string(&InspectReport::of(&s, &Overrides::default())?).unwrap())
        }
        Kinematic | Physics => {
            let (s, kind) = if matches!(probe, Physics) {
                (
                    s.with(&[("task.duration", 0.1.into())])?,
                    PlantKind::Physics,
                )
            } else {
                (s, PlantKind::Kinematic)
            };
            Ok(summary_json(&RunJob::new(kind).execute(&s)?).to_string())
        }
        World => {
            let run = Run::new(&s, None)?;
            let mut p = PhysicsPlant::new(&s, &run.cell, &run.q0)?;
            p.world.set_impedance(&run.q0, &s.joint_stiffness());
            p.world.advance(run.dt(), &mut ContactReading::default())?;
            Ok(p.world.describe())
        }
    })();
    outcome.unwrap_or_else(|e| format!("error: {e}"))
}

#[test]
fn every_scenario_field_is_in_the_table() {
    let s = cdsim_suite::load("hole_z");
    let mut fields = BTreeSet::new();
    cdsim_suite::leaves(&serde_json::to_value(s.spec()).unwrap(), "", &mut fields);
    let listed: BTreeSet<String> = CHANGES.iter().map(|c| c.field.to_string()).collect();
    let missing: Vec<_> = fields.difference(&listed).collect();
    let unknown: Vec<_> = listed.difference(&fields).collect();
    assert!(
        missing.is_empty() && unknown.is_empty(),
        "fields without a change: {missing:?}; changes of no field: {unknown:?}"
    );
}

#[test]
fn every_scenario_field_has_an_effect() {
    let dir = tempfile::tempdir().unwrap();
    let mut none = Vec::new();
    for (i, c) in CHANGES.iter().enumerate() {
        let base = observe(
            c.probe,
            scenario(dir.path(), &format!("base{i}"), c.context),
        );
        assert!(
            !base.starts_with("error"),
            "{}: the unchanged scenario fails: {base}",
            c.field
        );
        let mut settings = c.context.to_vec();
        settings.push((c.field, c.value));
        let changed = observe(
            c.probe,
            scenario(dir.path(), &format!("changed{i}"), &settings),
        );
        if changed == base {
            none.push(format!("{} = {} ({:?})", c.field, c.value, c.probe));
        }
    }
    assert!(none.is_empty(), "fields without an effect: {none:#?}");
}

#[test]
fn the_probes_see_nothing_when_nothing_changes() {
    // The test above would pass for any field if a probe differed between identical runs.
    let dir = tempfile::tempdir().unwrap();
    for probe in [Report, Kinematic, World, Physics] {
        let a = observe(probe, scenario(dir.path(), "a", &[]));
        let b = observe(probe, scenario(dir.path(), "b", &[]));
        assert!(!a.starts_with("error"), "{probe:?}: {a}");
        assert_eq!(a, b, "{probe:?} differs between identical scenarios");
    }
}
