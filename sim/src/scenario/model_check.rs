//! Checks of a robot model that its file format cannot make: bodies the physics can integrate
//! (errors), and numbers no real 7-DoF arm has (warnings, in the summary and `cdsim inspect`),
//! each naming the link or joint. The bounds are stated here once and in docs/reference.md.

use std::collections::BTreeSet;

use cdsim_controller::SerialChain;
use nalgebra::Matrix3;

/// Effort above which a joint's limit is implausible for an arm of this class, N·m (the
/// largest of the LWR 4+, iiwa 14, Panda, xArm 7 and Gen3 is the iiwa 14's 320 N·m).
pub const MAX_PLAUSIBLE_EFFORT: f64 = 400.0;
/// The same for the three wrist joints (5–7), N·m (their largest: the LWR 4+'s 100 N·m).
pub const MAX_PLAUSIBLE_WRIST_EFFORT: f64 = 150.0;
/// Joint speed above which a velocity limit is implausible, rad/s (their fastest: the LWR 4+'s
/// 3.56 rad/s on joint 5).
pub const MAX_PLAUSIBLE_VELOCITY: f64 = std::f64::consts::TAU;

/// What the physics needs of every link that the kinematics does not check: a finite,
/// non-negative mass and inertia, and collision shapes of finite, positive size at finite origins
/// (parry asserts on a negative radius, rapier turns a NaN mass into NaN motion).
pub fn check_bodies(robot: &urdf_rs::Robot) -> Result<(), String> {
    let mut names = std::collections::BTreeSet::new();
    for link in &robot.links {
        let name = &link.name;
        if !names.insert(name.as_str()) {
            return Err(format!("link `{name}` is defined twice"));
        }
        let i = &link.inertial;
        let inertia = [
            i.inertia.ixx,
            i.inertia.ixy,
            i.inertia.ixz,
            i.inertia.iyy,
            i.inertia.iyz,
            i.inertia.izz,
        ];
        if !(i.mass.value.is_finite() && i.mass.value >= 0.0) {
            return Err(format!(
                "link `{name}`: mass {} must be finite and ≥ 0",
                i.mass.value
            ));
        }
        if inertia.iter().any(|v| !v.is_finite())
            || [i.inertia.ixx, i.inertia.iyy, i.inertia.izz]
                .iter()
                .any(|v| *v < 0.0)
        {
            return Err(format!(
                "link `{name}`: inertia {inertia:?} must be finite with diagonal ≥ 0"
            ));
        }
        let finite_origin =
            |o: &urdf_rs::Pose| o.xyz.0.iter().chain(o.rpy.0.iter()).all(|v| v.is_finite());
        if !finite_origin(&i.origin) {
            return Err(format!("link `{name}`: inertial origin is not finite"));
        }
        for (k, c) in link.collision.iter().enumerate() {
            let sizes: Vec<f64> = match &c.geometry {
                urdf_rs::Geometry::Box { size } => size.0.to_vec(),
                urdf_rs::Geometry::Cylinder { radius, length }
                | urdf_rs::Geometry::Capsule { radius, length } => vec![*radius, *length],
                urdf_rs::Geometry::Sphere { radius } => vec![*radius],
                urdf_rs::Geometry::Mesh { .. } => Vec::new(),
            };
            if sizes.iter().any(|v| !(v.is_finite() && *v > 0.0)) || !finite_origin(&c.origin) {
                return Err(format!(
                    "link `{name}`: collision {k}: sizes {sizes:?} must be finite and > 0, at a finite origin"
                ));
            }
        }
    }
    Ok(())
}

/// The inertia tensor of a link's `<inertial>`, kg·m².
fn inertia(link: &urdf_rs::Link) -> Matrix3<f64> {
    let i = &link.inertial.inertia;
    Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    )
}

/// The plausibility of the links that move (below the first chain joint) and of the chain's
/// limits: the warnings, or the error where a run would be meaningless (an inertia no body
/// has).
pub fn plausibility<'a>(
    robot: &urdf_rs::Robot,
    chain: &'a SerialChain,
    subtree: &BTreeSet<String>,
) -> Result<Vec<String>, String> {
    let rigid_with_base: BTreeSet<&str> = chain
        .links
        .iter()
        .filter(|l| l.after_joint.is_none())
        .map(|l| l.name.as_str())
        .collect();
    let moving: Vec<&urdf_rs::Link> = robot
        .links
        .iter()
        .filter(|l| subtree.contains(&l.name) && !rigid_with_base.contains(l.name.as_str()))
        .collect();
    let mut warnings = Vec::new();
    for link in &moving {
        let m = link.inertial.mass.value;
        let eig = inertia(link).symmetric_eigenvalues();
        let (a, b, c) = (eig[0], eig[1], eig[2]);
        let tol = 1e-6 * (a.abs() + b.abs() + c.abs()) + 1e-12;
        if a < -tol || b < -tol || c < -tol || a + b < c - tol || b + c < a - tol || a + c < b - tol
        {
            return Err(format!(
                "link `{}`: inertia with principal moments ({a:.3e}, {b:.3e}, {c:.3e}) kg·m² violates the triangle inequality: no body has it",
                link.name
            ));
        }
        if m == 0.0 && !link.collision.is_empty() {
            warnings.push(format!(
                "link `{}` moves and has a collision shape but zero mass",
                link.name
            ));
        }
    }
    // The same tensor on every moving link with mass: a placeholder, not a measured model.
    let massive: Vec<&&urdf_rs::Link> = moving
        .iter()
        .filter(|l| l.inertial.mass.value > 0.0)
        .collect();
    if massive.len() >= 3 && massive.iter().all(|l| inertia(l) == inertia(massive[0])) {
        let i = inertia(massive[0]);
        warnings.push(format!(
            "all {} moving links have the inertia [{:.3e} {:.3e} {:.3e}; {:.3e} {:.3e}; {:.3e}] kg·m² (`{}`…`{}`): a placeholder, so the simulated dynamics are not the robot's",
            massive.len(),
            i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)],
            massive[0].name,
            massive[massive.len() - 1].name
        ));
    }
    // One warning per finding, naming every joint it holds for (pybullet_data's iiwa: the same
    // 10 rad/s on all seven).
    let mut limits: Vec<(String, Vec<&str>)> = Vec::new();
    let mut note = |what: String, joint: &'a str| match limits.iter_mut().find(|(w, _)| *w == what)
    {
        Some((_, joints)) => joints.push(joint),
        None => limits.push((what, vec![joint])),
    };
    for (k, j) in chain.joints.iter().enumerate() {
        let (bound, which) = if k >= 4 {
            (MAX_PLAUSIBLE_WRIST_EFFORT, "a wrist joint (5–7)")
        } else {
            (MAX_PLAUSIBLE_EFFORT, "a joint")
        };
        if j.limits.effort > bound {
            note(
                format!(
                    "effort limit {} N·m is beyond the plausible {bound} N·m for {which} of a 7-DoF arm",
                    j.limits.effort
                ),
                &j.name,
            );
        }
        if j.limits.effort <= 0.0 {
            note(
                format!(
                    "effort limit {} N·m: the URDF gives no torque bound",
                    j.limits.effort
                ),
                &j.name,
            );
        }
        if j.limits.velocity > MAX_PLAUSIBLE_VELOCITY {
            note(
                format!(
                    "velocity limit {} rad/s is beyond the plausible {:.2} rad/s",
                    j.limits.velocity, MAX_PLAUSIBLE_VELOCITY
                ),
                &j.name,
            );
        }
    }
    for (what, joints) in limits {
        let names: Vec<String> = joints.iter().map(|j| format!("`{j}`")).collect();
        let noun = if names.len() == 1 { "joint" } else { "joints" };
        warnings.push(format!("{noun} {}: {what}", names.join(", ")));
    }
    Ok(warnings)
}
