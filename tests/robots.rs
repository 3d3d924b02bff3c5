//! Robots from published URDFs (example-robot-data 6.0.0's Panda and xArm7 under
//! assets/robots/): mesh collisions in the physics, the rules for links off the chain, a dual-arm
//! URDF, `cdsim place`, the model checks, and the errors that name what to change.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use cdsim::Scenario;
use cdsim::interface::plant::ContactReading;
use cdsim::physics::world::CellWorld;
use cdsim::scenario::CollisionMode;
use cdsim::scenario::meshes;
use cdsim::studies::place::{self, PlaceOptions};
use cdsim_controller::interface::{Controller, JointCommand, Measurement};
use cdsim_controller::{ArmVector, CellVector, dual_arm};

fn vendored() -> PathBuf {
    cdsim_suite::assets().join("robots/example-robot-data")
}

fn panda_urdf() -> PathBuf {
    vendored().join("robots/panda_description/urdf/panda.urdf")
}

/// `panda_hole_z` with its URDF replaced by `urdf_text` (written to `dir`), packages absolute.
fn panda_with_urdf(dir: &Path, urdf_text: &str) -> cdsim::Result<Scenario> {
    let urdf = dir.join("robot.urdf");
    std::fs::write(&urdf, urdf_text).unwrap();
    let text = std::fs::read_to_string(cdsim_suite::assets().join("scenarios/panda_hole_z.toml"))
        .unwrap()
        .replace(
            "../robots/example-robot-data/robots/panda_description/urdf/panda.urdf",
            &urdf.display().to_string(),
        )
        .replace(
            "\"../robots/example-robot-data\"",
            &format!("{:?}", vendored().display().to_string()),
        );
    let file = dir.join("cell.toml");
    std::fs::write(&file, text).unwrap();
    Scenario::load(&file)
}

#[test]
fn a_missing_collision_mesh_fails_at_load_naming_the_link_and_where_it_looked() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(panda_urdf())
        .unwrap()
        .replace("collision/link3.stl", "collision/link3_gone.stl");
    let e = panda_with_urdf(dir.path(), &text).unwrap_err().to_string();
    assert!(
        e.contains("link `panda_link3`")
            && e.contains("package://example-robot-data/robots/panda_description/meshes/collision/link3_gone.stl")
            && e.contains(&vendored().join("robots/panda_description/meshes/collision/link3_gone.stl").display().to_string()),
        "{e}"
    );
    // An unnamed package says how to name it.
    let file = dir.path().join("cell.toml");
    let cell = std::fs::read_to_string(&file).unwrap();
    let cell = cell
        .lines()
        .filter(|l| !l.starts_with("packages"))
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&file, cell).unwrap();
    std::fs::write(
        dir.path().join("robot.urdf"),
        std::fs::read_to_string(panda_urdf()).unwrap(),
    )
    .unwrap();
    let e = Scenario::load(&file).unwrap_err().to_string();
    if std::env::var_os("ROS_PACKAGE_PATH").is_none() {
        assert!(e.contains("[cell] packages"), "{e}");
    }
}

#[test]
fn an_unreadable_mesh_fails_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.stl");
    std::fs::write(&bad, "solid nothing\nthis is not an stl\n").unwrap();
    let text = std::fs::read_to_string(panda_urdf()).unwrap().replace(
        "package://example-robot-data/robots/panda_description/meshes/collision/link5.stl",
        &format!("file://{}", bad.display()),
    );
    let e = panda_with_urdf(dir.path(), &text).unwrap_err().to_string();
    assert!(
        e.contains("link `panda_link5`") && e.contains("bad.stl"),
        "{e}"
    );
}

/// A 2 cm cube's corners (±0.01 m) and its 12 triangles (0-based).
fn cube() -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let corners = (0..8)
        .map(|v| std::array::from_fn(|b| if v >> b & 1 == 1 { 0.01 } else { -0.01 }))
        .collect();
    let faces = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    (corners, faces)
}

/// `panda_hole_z` with link 5's collision replaced by the cube in `file` (written beside the
/// URDF, named relative to it) at `scale`: the hull's largest coordinate on each axis.
fn cube_hull(file: &str, text: &str, scale: &str) -> [f32; 3] {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("meshes")).unwrap();
    std::fs::write(dir.path().join("meshes").join(file), text).unwrap();
    let urdf = std::fs::read_to_string(panda_urdf()).unwrap().replace(
        r#"<mesh filename="package://example-robot-data/robots/panda_description/meshes/collision/link5.stl" />"#,
        &format!(r#"<mesh filename="meshes/{file}" scale="{scale}"/>"#),
    );
    let s = panda_with_urdf(dir.path(), &urdf).unwrap_or_else(|e| panic!("{e}"));
    let mesh = &s.arms[0].meshes[&("panda_link5".to_owned(), 0)];
    assert_eq!(mesh.file, dir.path().join("meshes").join(file));
    let p = &mesh.pieces[0].points;
    std::array::from_fn(|k| p.iter().map(|v| v[k]).fold(f32::NEG_INFINITY, f32::max))
}

/// OBJ and DAE meshes by paths relative to the URDF, with `<mesh scale>`, become the scaled hull
/// (STL is what the shipped robots use).
#[test]
fn obj_and_dae_meshes_by_relative_path_are_scaled() {
    let (corners, faces) = cube();
    let mut obj = String::new();
    for c in &corners {
        obj += &format!("v {} {} {}\n", c[0], c[1], c[2]);
    }
    for f in &faces {
        obj += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    let hi = cube_hull("cube.obj", &obj, "2 3 4");
    for (k, half) in [0.02, 0.03, 0.04].into_iter().enumerate() {
        assert!((hi[k] - half).abs() < 1e-6, "obj, axis {k}: {}", hi[k]);
    }
    let positions: Vec<String> = corners.iter().flatten().map(|v| v.to_string()).collect();
    let indices: Vec<String> = faces.iter().flatten().map(|v| v.to_string()).collect();
    let dae = format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="cube" name="cube">
      <mesh>
        <source id="cube-pos">
          <float_array id="cube-pos-array" count="24">{}</float_array>
          <technique_common>
            <accessor source="#cube-pos-array" count="8" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="cube-vtx"><input semantic="POSITION" source="#cube-pos"/></vertices>
        <triangles count="12">
          <input semantic="VERTEX" source="#cube-vtx" offset="0"/>
          <p>{}</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene"><node id="cube-node"><instance_geometry url="#cube"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"##,
        positions.join(" "),
        indices.join(" ")
    );
    let hi = cube_hull("cube.dae", &dae, "1 1 2");
    for (k, half) in [0.01, 0.01, 0.02].into_iter().enumerate() {
        assert!((hi[k] - half).abs() < 1e-6, "dae, axis {k}: {}", hi[k]);
    }
}

/// The pieces cover the mesh: the hull's bounding box is the mesh's (read here by mesh-loader
/// directly), a decomposition of the concave hand has several pieces inside it, and the disk
/// cache returns the very pieces it stored.
#[test]
fn hulls_cover_their_mesh_and_the_cache_returns_them() {
    let hand = vendored().join("robots/panda_description/meshes/collision/hand.stl");
    let scene = rapier3d_meshloader::mesh_loader::Loader::default()
        .load(&hand)
        .unwrap();
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for m in &scene.meshes {
        for v in &m.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
    }
    let cache = tempfile::tempdir().unwrap();
    let (hull, cached) =
        meshes::convex_pieces(&hand, [1.0; 3], CollisionMode::Hull, Some(cache.path())).unwrap();
    assert!(!cached);
    assert_eq!(hull.len(), 1);
    for k in 0..3 {
        let (l, h) = hull[0]
            .points
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
                (l.min(p[k]), h.max(p[k]))
            });
        assert!(
            (l - lo[k]).abs() < 1e-6 && (h - hi[k]).abs() < 1e-6,
            "axis {k}"
        );
    }
    let (again, cached) =
        meshes::convex_pieces(&hand, [1.0; 3], CollisionMode::Hull, Some(cache.path())).unwrap();
    assert!(cached);
    assert_eq!(again, hull);
    // `<mesh scale>` is part of the key and of the pieces.
    let (scaled, cached) =
        meshes::convex_pieces(&hand, [2.0; 3], CollisionMode::Hull, Some(cache.path())).unwrap();
    assert!(!cached);
    assert!((scaled[0].points[0][2] - 2.0 * hull[0].points[0][2]).abs() < 1e-6);
    let (parts, _) =
        meshes::convex_pieces(&hand, [1.0; 3], CollisionMode::Decomposition, None).unwrap();
    assert!(parts.len() > 1, "{} pieces", parts.len());
    for p in &parts {
        for v in &p.points {
            assert!((0..3).all(|k| v[k] >= lo[k] - 1e-3 && v[k] <= hi[k] + 1e-3));
        }
    }
}

/// Arm B leans into arm A: with the hulls its links stop against arm A's (contact forces
/// between named links); with the meshes dropped, as the cell did before it had mesh
/// colliders, it swings through to its rest angle.
#[test]
fn a_mesh_arm_collides_with_the_other_arm() {
    let s = cdsim_suite::load("panda_hole_z");
    let upright = [0.0, 0.0, 0.0, -0.0698, 0.0, 0.0, 0.0];
    let s = cdsim_suite::edit(
        &s,
        &[
            ("arm_b.base.xyz", cdsim_suite::array(&[0.45, 0.0, 0.0])),
            ("arm_a.q_init", cdsim_suite::array(&upright)),
            ("arm_b.q_init", cdsim_suite::array(&upright)),
            // The run starts at q_init (the misaligned start is solved from the approach pose).
            ("task.misalignment_offset", cdsim_suite::array(&[0.0, 0.0])),
            ("task.misalignment_tilt", cdsim_suite::array(&[0.0, 0.0])),
        ],
    );
    let q0 = s.q_init();
    let mut lean = q0;
    lean[7 + 1] = 1.2;
    let swing = |s: &Scenario| {
        let mut w = CellWorld::new(s, &s.cell(), &q0).unwrap();
        w.check_start_collisions().unwrap();
        let mut reading = ContactReading::default();
        let mut touched = Vec::new();
        for _ in 0..1500 {
            w.set_impedance(&lean, &CellVector::repeat(300.0));
            w.advance(1e-3, &mut reading).unwrap();
            for c in &reading.collisions {
                touched.push((c.between.clone(), c.force_n));
            }
        }
        (w.joint_angles()[7 + 1], touched)
    };
    let (q2, touched) = swing(&s);
    let arms = touched.iter().filter(|(b, f)| {
        *f > 0.5
            && b.iter().any(|n| n.starts_with("arm A's `panda_link"))
            && b.iter().any(|n| n.starts_with("arm B's `panda_link"))
    });
    assert!(arms.count() > 0, "{touched:?}");
    assert!(q2 < 1.0, "arm B reached {q2} rad through arm A");
    let mut hollow = s.clone();
    for arm in &mut hollow.arms {
        Arc::make_mut(arm).meshes.clear();
    }
    let (q2, _) = swing(&hollow);
    assert!(q2 > 1.15, "without meshes arm B stops at {q2} rad");

    // The same lean commanded by a controller in a whole run: the summary names the pair.
    struct Lean(CellVector);
    impl Controller for Lean {
        fn name(&self) -> &str {
            "lean"
        }
        fn tick(&mut self, _: &Measurement) -> cdsim_controller::Result<JointCommand> {
            Ok(JointCommand::hold(self.0, CellVector::repeat(300.0)))
        }
    }
    let short = cdsim_suite::edit(&s, &[("task.duration", 1.5.into())]);
    let summary = cdsim::run::RunJob::default()
        .controller(Lean(lean))
        .execute(&short)
        .unwrap();
    let c = &summary.physics.unwrap().collisions;
    assert!(
        c.iter().any(|c| c.peak_force_n > 0.5
            && c.between
                .iter()
                .any(|n| n.starts_with("arm A's `panda_link"))
            && c.between
                .iter()
                .any(|n| n.starts_with("arm B's `panda_link"))),
        "{c:?}"
    );
}

#[test]
fn two_arms_of_one_dual_arm_urdf_build_a_cell() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/dual_panda.toml");
    let s = Scenario::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let mut fixed: Vec<&str> = s.fixtures.iter().map(|f| f.link.as_str()).collect();
    fixed.sort();
    assert_eq!(fixed, ["head", "torso"]);
    // The head sits on its revolute joint at `fixed_joints.head_pan` = 0.5 rad, above the torso
    // midway between the bases.
    let head = s.fixtures.iter().find(|f| f.link == "head").unwrap();
    assert!(
        (head.t_world_link.translation.vector - nalgebra::Vector3::new(0.55, 0.0, 0.25)).norm()
            < 1e-9
    );
    assert!((head.t_world_link.rotation.angle() - 0.5).abs() < 1e-9);
    // The fingers' mimic joint follows its leader.
    assert_eq!(s.arms[0].held["left_panda_finger_joint2"], 0.03);
    let summary = cdsim::run::RunJob::default()
        .execute(&cdsim_suite::edit(&s, &[("task.duration", 0.2.into())]))
        .unwrap();
    assert!(summary.stop.completed(), "{:?}", summary.stop);
    let mut w = CellWorld::new(&s, &s.cell(), &s.q_init()).unwrap();
    assert_eq!(w.fixtures.len(), 2);
    w.check_start_collisions().unwrap();
    // Arm B's base where the URDF does not put it is refused with the pose it must have.
    let e = s
        .with(&[("arm_b.base.xyz", cdsim_suite::array(&[1.0, 0.0, 0.0]))])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("arm_b.base") && e.contains("xyz = [1.100000000, 0.000000000, 0.000000000]"),
        "{e}"
    );
}

#[test]
fn placeholder_inertias_and_limits_warn() {
    // What pybullet_data's models carry: the same inertia on every link, 300 N·m and 10 rad/s
    // on every joint.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(panda_urdf()).unwrap();
    let re_inertia = |t: &str| {
        let mut out = String::new();
        let mut rest = t;
        while let Some(i) = rest.find("<inertia ") {
            let end = i + rest[i..].find("/>").unwrap() + 2;
            out.push_str(&rest[..i]);
            out.push_str(r#"<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#);
            rest = &rest[end..];
        }
        out + rest
    };
    let mut t = re_inertia(&text);
    for e in ["87.0", "12.0"] {
        t = t.replace(&format!("effort=\"{e}\""), "effort=\"300\"");
    }
    for v in ["2.175", "2.61"] {
        t = t.replace(&format!("velocity=\"{v}\""), "velocity=\"10\"");
    }
    let s = panda_with_urdf(dir.path(), &t).unwrap_or_else(|e| panic!("{e}"));
    let w = s.model_warnings().join("\n");
    assert!(w.contains("placeholder"), "{w}");
    assert!(
        w.contains("joints `panda_joint5`, `panda_joint6`, `panda_joint7`: effort limit 300 N·m"),
        "{w}"
    );
    assert!(w.contains("`panda_joint7`: velocity limit 10 rad/s"), "{w}");
    assert!(w.contains("joints `panda_joint1`, `panda_joint2`"), "{w}");
    assert!(
        !w.contains("`panda_joint1`: effort"),
        "300 N·m on a shoulder is plausible: {w}"
    );
    // They reach the summary and `cdsim inspect`.
    let summary = cdsim::run::RunJob::new(cdsim::run::PlantKind::Kinematic)
        .execute(&cdsim_suite::edit(&s, &[("task.duration", 0.05.into())]))
        .unwrap();
    assert!(summary.warnings.iter().any(|x| x.contains("placeholder")));
    let report = cdsim::studies::inspect::InspectReport::of(&s, &Default::default()).unwrap();
    assert!(report.to_string().contains("placeholder"));
    // The shipped models are quiet.
    for name in ["panda_hole_z", "xarm7_hole_z", "hole_z"] {
        let w = cdsim_suite::load(name).model_warnings();
        assert!(w.is_empty(), "{name}: {w:?}");
    }
}

#[test]
fn an_inertia_no_body_has_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(panda_urdf()).unwrap().replace(
        r#"<inertia ixx="0.70337" ixy="-0.000139" ixz="0.006772" iyy="0.70661" iyz="0.019169" izz="0.009117"/>"#,
        r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.5"/>"#,
    );
    let e = panda_with_urdf(dir.path(), &text).unwrap_err().to_string();
    assert!(
        e.contains("link `panda_link1`") && e.contains("triangle inequality"),
        "{e}"
    );
}

#[test]
fn a_chain_that_is_not_seven_revolute_joints_names_what_it_found() {
    let s = cdsim_suite::load("panda_hole_z");
    let e = s
        .with(&[("cell.flange_link", "panda_link6".into())])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`panda_link0` → `panda_link6` has 6 revolute joints")
            && e.contains("`panda_joint6`"),
        "{e}"
    );
    let e = s
        .with(&[("cell.flange_link", "panda_leftfinger".into())])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("panda_finger_joint1") && e.contains("prismatic"),
        "{e}"
    );
    // A joint value outside its limits, or on the chain, is named.
    let e = s
        .with(&[("arm_a.flange_fixed_joints.panda_finger_joint1", 0.05.into())])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("arm_a: flange_fixed_joints.panda_finger_joint1: 0.05 is outside"),
        "{e}"
    );
    let e = s
        .with(&[("arm_a.flange_fixed_joints.panda_joint3", 0.0.into())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("is on the chain"), "{e}");
}

#[test]
fn place_puts_the_mouth_and_the_tip_where_the_scenario_says() {
    let s = cdsim_suite::load("xarm7_panda_hole_z");
    let p = place::place(&s, &PlaceOptions::default()).unwrap();
    let cell = s.cell();
    let q = dual_arm::join(
        &ArmVector::from_column_slice(&p.q_a),
        &ArmVector::from_column_slice(&p.q_b),
    );
    let state = cell.state(&q);
    let want = s.spec().object.world_pose();
    let d = want.inverse() * state.t_world_obj;
    assert!(d.translation.vector.norm() < 1e-7 && d.rotation.angle() < 1e-7);
    let rel = place::approach_pose(2, 0.02).inverse() * state.t_obj_tool;
    assert!(rel.translation.vector.norm() < 1e-7 && rel.rotation.angle() < 1e-7);
    // The shipped postures are what it finds.
    assert!(
        (ArmVector::from_column_slice(&p.q_a)
            - ArmVector::from_column_slice(&s.spec().arm_a.q_init))
        .amax()
            < 1e-9
    );
    // A mouth out of reach is refused with the residual.
    let far = cdsim_suite::edit(
        &s,
        &[(
            "object.world_pose.xyz",
            cdsim_suite::array(&[2.5, 0.0, 0.65]),
        )],
    );
    let e = place::place(
        &far,
        &PlaceOptions {
            starts: 20,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("unreachable") && e.contains("arm A"), "{e}");
}
