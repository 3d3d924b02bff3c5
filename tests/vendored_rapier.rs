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
