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
