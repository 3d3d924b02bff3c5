//! The vendored rapier is the pristine crates.io 0.36.1 plus the patch series of
//! `vendor/patches`, nothing else: the series reverted on a copy gives back every file of the
//! pristine package, by sha256 (`vendor/rapier3d-0.36.1.sha256`), and no file more.

use std::path::Path;
use std::process::Command;

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

fn files(dir: &Path, prefix: &str, out: &mut Vec<String>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let name = format!("{prefix}/{}", e.file_name().to_string_lossy());
        if e.file_type().unwrap().is_dir() {
            files(&e.path(), &name, out);
        } else {
            out.push(name);
        }
    }
}

#[test]
fn the_vendored_tree_is_the_pristine_package_plus_the_series() {
    let vendor = Path::new(env!("CARGO_MANIFEST_DIR")).join("vendor");
    let tmp = tempfile::tempdir().unwrap();
    let tree = tmp.path().join("rapier3d");
    copy_tree(&vendor.join("rapier3d"), &tree);
    let mut patches: Vec<_> = std::fs::read_dir(vendor.join("patches"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "patch"))
        .collect();
    patches.sort();
    assert!(patches.len() >= 3, "{patches:?}");
    for p in patches.iter().rev() {
        let out = Command::new("git")
            .current_dir(&tree)
            .args(["apply", "-R", "-p1", "--whitespace=nowarn"])
            .arg(p)
            .output()
            .expect("git runs");
        assert!(
            out.status.success(),
            "{} does not revert on the vendored tree: {}",
            p.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let sums = vendor.join("rapier3d-0.36.1.sha256");
    let out = Command::new("sha256sum")
        .current_dir(&tree)
        .args(["--quiet", "--strict", "-c"])
        .arg(&sums)
        .output()
        .expect("sha256sum runs");
    assert!(
        out.status.success(),
        "the reverted tree differs from the pristine package: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let mut present = Vec::new();
    files(&tree, ".", &mut present);
    let listed = std::fs::read_to_string(&sums).unwrap().lines().count();
    assert_eq!(present.len(), listed, "files beside the pristine ones");
}

/// The series keeps rapier's API: a multibody is still `Send + Sync` (its lazily built inverse
/// and LU are `OnceLock`s with `std`), which a `core::cell::OnceCell` would break.
#[test]
fn a_multibody_stays_send_and_sync() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<rapier3d::dynamics::Multibody>();
    send_sync::<rapier3d::dynamics::MultibodyJointSet>();
}

/// Patch 0011 skips `forward_kinematics` when nothing it reads changed; anything a user
/// changes through the public API still moves the links: displaced coordinates, a joint's
/// frame, and a repeated call on the same inputs returns the same poses and Jacobian.
#[test]
fn forward_kinematics_follows_every_change_of_its_inputs() {
    use rapier3d::prelude::*;
    let mut bodies = RigidBodySet::new();
    let mut multibodies = MultibodyJointSet::new();
    let root = bodies.insert(RigidBodyBuilder::fixed());
    let link = bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(1.0, 0.0, 0.0))
            .additional_mass(1.0),
    );
    let joint = RevoluteJointBuilder::new(Vector::Z).local_anchor2(Vector::new(-1.0, 0.0, 0.0));
    let handle = multibodies.insert(root, link, joint, true).unwrap();
    let (mb, id) = multibodies.get_mut(handle).unwrap();
    let pose = |mb: &Multibody| *mb.link(id).unwrap().local_to_world();

    mb.forward_kinematics(&bodies, true);
    let start = pose(mb);
    assert!((start.translation - Vector::new(1.0, 0.0, 0.0)).length() < 1e-6);

    // Displaced coordinates: the link turns by 0.5 rad about z.
    let mut disp = vec![0.0; mb.ndofs()];
    disp[0] = 0.5;
    mb.apply_displacements(&disp);
    mb.forward_kinematics(&bodies, true);
    let turned = pose(mb);
    let expected = Vector::new(0.5f32.cos(), 0.5f32.sin(), 0.0);
    assert!(
        (turned.translation - expected).length() < 1e-6,
        "{turned:?}"
    );
    let jacobian = mb.body_jacobian(id).clone();

    // The same inputs: the same poses and Jacobian, bit for bit.
    mb.forward_kinematics(&bodies, true);
    assert_eq!(pose(mb), turned);
    assert_eq!(mb.body_jacobian(id), &jacobian);

    // A joint frame changed through `link_mut`: the link moves with it.
    mb.link_mut(id)
        .unwrap()
        .joint
        .data
        .local_frame1
        .translation
        .z = 0.25;
    mb.forward_kinematics(&bodies, true);
    assert!(
        (pose(mb).translation.z - 0.25).abs() < 1e-6,
        "{:?}",
        pose(mb)
    );
}

/// One step of a free five-link spatial chain (no gravity, springs, damping or contact) at
/// joint angles `q` and velocities `v`: the accelerations rapier takes, and the mass matrix M
/// it factored (`inv_augmented_mass`, which is M here), in f64.
fn free_chain_step(q: &[f32], v: &[f32], dt: f32) -> (Vec<f64>, nalgebra::DMatrix<f64>) {
    use rapier3d::parry::mass_properties::MassProperties;
    use rapier3d::prelude::*;
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    world.integration_parameters.dt = dt;
    world.integration_parameters.num_solver_iterations = 1;
    let axes = [Vector::Z, Vector::Y, Vector::X, Vector::Y, Vector::Z];
    let mut parent = world.bodies.insert(RigidBodyBuilder::fixed());
    let mut handle = None;
    for (i, axis) in axes.iter().enumerate() {
        let s = i as f32;
        // Offset centres of mass and rotated, unequal principal inertias: every term of the
        // velocity-product forces is non-zero.
        let mprops = MassProperties::with_principal_inertia_frame(
            Vector::new(0.05 + 0.01 * s, 0.12, -0.03 * s),
            1.5 + 0.3 * s,
            Vector::new(0.02 + 0.01 * s, 0.05, 0.013 + 0.004 * s),
            Rotation::from_scaled_axis(Vector::new(0.3, -0.2 * s, 0.5)),
        );
        let link = world
            .bodies
            .insert(RigidBodyBuilder::dynamic().additional_mass_properties(mprops));
        let joint = RevoluteJointBuilder::new(*axis)
            .local_anchor1(Vector::new(0.02 * s, 0.3, 0.04))
            .local_anchor2(Vector::new(0.0, -0.05, 0.01 * s));
        handle = world.multibody_joints.insert(parent, link, joint, true);
        parent = link;
    }
    let handle = handle.unwrap();
    // A first step at rest settles the multibody's structure: until then the fixed root
    // counts six free DoFs.
    world.step();
    let (mb, _) = world.multibody_joints.get_mut(handle).unwrap();
    assert_eq!(mb.ndofs(), q.len());
    mb.apply_displacements(q);
    mb.generalized_velocity_mut().copy_from_slice(v);
    world.step();
    let (mb, _) = world.multibody_joints.get(handle).unwrap();
    let acc = mb
        .generalized_acceleration()
        .iter()
        .map(|&a| a as f64)
        .collect();
    let lu = mb.inv_augmented_mass();
    let mut m = lu.l() * lu.u();
    lu.p().inv_permute_rows(&mut m);
    (acc, m.map(|x| x as f64))
}

/// The accelerations' matrix is `M + dt·K`, K the linearisation of the velocity-product
/// (Coriolis, centrifugal, gyroscopic) forces f(q̇): the semi-implicit step takes
/// a = (M + dt·K)⁻¹·f. Patch 0012 regroups K's products and 0014 corrects one of them.
/// Checked here against K = −∂f/∂q̇ by central differences, exact for f quadratic in q̇. f is
/// M·a of a step of 1 µs, where dt·K is below f32's resolution. The step of 10 ms moves a by
/// 3 %; the prediction must account for that move to within 0.1 % of it. Measured: 1e-4 of
/// it (f32's rounding) with 0014, 6.3 % of it without (rapier 0.36.1's own term).
#[test]
fn the_accelerations_matrix_linearises_the_velocity_forces() {
    use nalgebra::{DMatrix, DVector};
    let q = [0.4f32, -0.7, 1.1, 0.5, -0.9];
    let v = [1.2f32, -0.8, 1.5, 0.9, -1.3];
    let n = q.len();
    let tiny = 1e-6;
    let force = |v: &[f32]| {
        let (a, m) = free_chain_step(&q, v, tiny);
        m * DVector::from_vec(a)
    };
    let (_, m) = free_chain_step(&q, &v, tiny);
    let f = force(&v);
    let delta = 0.5f32;
    let mut k = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        let (mut up, mut down) = (v, v);
        up[j] += delta;
        down[j] -= delta;
        let column = -(force(&up) - force(&down)) / (2.0 * delta as f64);
        k.set_column(j, &column);
    }
    let dt = 0.01f32;
    let (a, _) = free_chain_step(&q, &v, dt);
    let a = DVector::from_vec(a);
    let a_explicit = m.clone().lu().solve(&f).unwrap();
    let predicted = (&m + &k * dt as f64).lu().solve(&f).unwrap();
    let moved = (&a - &a_explicit).norm();
    assert!(
        moved > 1e-2 * a_explicit.norm(),
        "the step's K moved a by only {moved} of {}",
        a_explicit.norm()
    );
    let error = (&a - &predicted).norm();
    assert!(
        error < 1e-3 * moved,
        "a = {a}, predicted {predicted}, the explicit {a_explicit}: off by {error} of the {moved} K moved it"
    );
}
