//! Construction of a serial chain (base link → tip link) from a URDF.
//!
//! Fixed joints are folded into the origin of the next revolute joint, so the chain is exactly
//! seven revolute joints plus a constant tip offset. Every link on the path keeps its name and its
//! offset from the last revolute joint before it, for forward kinematics of every link.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use urdf_rs::{JointType, Robot};

use crate::{ARM_DOF, Error, Result};

/// Limits of one joint, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad).
    pub lower: f64,
    /// Upper position limit (rad).
    pub upper: f64,
    /// Velocity limit (rad/s).
    pub velocity: f64,
    /// Torque limit (N·m).
    pub effort: f64,
}

/// One revolute joint of the chain.
#[derive(Clone, Debug)]
pub struct RevoluteJoint {
    /// URDF joint name.
    pub name: String,
    /// Pose of this joint's frame (at q = 0) in the frame of the previous revolute joint (or the
    /// base link for the first joint), fixed joints in between folded in.
    pub origin: Isometry3<f64>,
    /// Rotation axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Position, velocity and effort limits.
    pub limits: JointLimits,
}

/// A named link on the chain and where it sits.
#[derive(Clone, Debug)]
pub struct ChainLink {
    /// URDF link name.
    pub name: String,
    /// Index of the last revolute joint before this link (`None`: rigid with the base link).
    pub after_joint: Option<usize>,
    /// Pose of the link frame in that joint's frame (or the base link frame).
    pub offset: Isometry3<f64>,
}

/// A 7-DoF serial chain read from a URDF.
#[derive(Clone, Debug)]
pub struct SerialChain {
    /// Where the chain came from (file path, or a label for in-memory URDF).
    pub source: PathBuf,
    /// Name of the base link.
    pub base_link: String,
    /// Name of the tip (flange) link.
    pub tip_link: String,
    /// The seven revolute joints, base to tip.
    pub joints: Vec<RevoluteJoint>,
    /// Every link on the path, base first, tip last.
    pub links: Vec<ChainLink>,
}

impl SerialChain {
    /// Reads `path` and extracts the chain `base_link` → `tip_link`.
    pub fn from_urdf_file(path: impl AsRef<Path>, base_link: &str, tip_link: &str) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Urdf {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        Self::from_urdf_str(&text, path, base_link, tip_link)
    }

    /// Parses URDF text; `source` names it in errors.
    pub fn from_urdf_str(
        text: &str,
        source: impl AsRef<Path>,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self> {
        let source = source.as_ref();
        let robot = urdf_rs::read_from_string(text).map_err(|e| Error::Urdf {
            path: source.to_owned(),
            message: e.to_string(),
        })?;
        Self::from_robot(&robot, source, base_link, tip_link)
    }

    /// Extracts the chain from a parsed URDF.
    pub fn from_robot(
        robot: &Robot,
        source: impl AsRef<Path>,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self> {
        let source = source.as_ref().to_owned();
        for link in [base_link, tip_link] {
            if !robot.links.iter().any(|l| l.name == link) {
                return Err(missing_link(robot, &source, link));
            }
        }
        let path = joint_path(robot, &source, base_link, tip_link)?;

        let mut joints = Vec::with_capacity(ARM_DOF);
        let mut links = vec![ChainLink {
            name: base_link.to_owned(),
            after_joint: None,
            offset: Isometry3::identity(),
        }];
        // Accumulated fixed transform since the last revolute joint frame.
        let mut pending = Isometry3::identity();
        for joint in path {
            let bad = |message: String| Error::BadJoint {
                path: source.clone(),
                joint: joint.name.clone(),
                message,
            };
            let origin = pose_to_isometry(&joint.origin).map_err(bad)?;
            match joint.joint_type {
                JointType::Fixed => {
                    pending *= origin;
                }
                JointType::Revolute | JointType::Continuous => {
                    let (axis, limits) = revolute_axis_and_limits(joint).map_err(bad)?;
                    joints.push(RevoluteJoint {
                        name: joint.name.clone(),
                        origin: pending * origin,
                        axis: Unit::new_normalize(axis),
                        limits,
                    });
                    pending = Isometry3::identity();
                }
                ref other => {
                    return Err(Error::UnsupportedJoint {
                        path: source,
                        joint: joint.name.clone(),
                        what: format!(
                            "is of type {}, on the chain `{base_link}` → `{tip_link}`",
                            format!("{other:?}").to_lowercase()
                        ),
                    });
                }
            }
            let after_joint = joints.len().checked_sub(1);
            links.push(ChainLink {
                name: joint.child.link.clone(),
                after_joint,
                offset: pending,
            });
        }
        if joints.len() != ARM_DOF {
            return Err(Error::DofCount {
                path: source,
                chain: format!("`{base_link}` → `{tip_link}`"),
                found: joints.len(),
                expected: ARM_DOF,
                joints: if joints.is_empty() {
                    "none".into()
                } else {
                    joints
                        .iter()
                        .map(|j| format!("`{}`", j.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                },
            });
        }
        Ok(Self {
            source,
            base_link: base_link.to_owned(),
            tip_link: tip_link.to_owned(),
            joints,
            links,
        })
    }

    /// Pose of the tip link in the frame of the last revolute joint.
    pub fn tip_offset(&self) -> &Isometry3<f64> {
        &self
            .links
            .last()
            .expect("a chain has at least its base link")
            .offset
    }

    /// Position limits as two arrays (lower, upper), rad.
    pub fn position_limits(&self) -> ([f64; ARM_DOF], [f64; ARM_DOF]) {
        let mut lower = [0.0; ARM_DOF];
        let mut upper = [0.0; ARM_DOF];
        for (i, j) in self.joints.iter().enumerate() {
            lower[i] = j.limits.lower;
            upper[i] = j.limits.upper;
        }
        (lower, upper)
    }

    /// Effort (torque) limits, N·m.
    pub fn effort_limits(&self) -> [f64; ARM_DOF] {
        std::array::from_fn(|i| self.joints[i].limits.effort)
    }

    /// Velocity limits, rad/s.
    pub fn velocity_limits(&self) -> [f64; ARM_DOF] {
        std::array::from_fn(|i| self.joints[i].limits.velocity)
    }
}

/// `link` is not in `robot`: the error, with the links whose names contain it (or start like
/// it), which is what a user meant.
fn missing_link(robot: &Robot, source: &Path, link: &str) -> Error {
    let stem = link.split('_').next().unwrap_or(link);
    let named = |keep: &dyn Fn(&str) -> bool| -> Vec<String> {
        robot
            .links
            .iter()
            .filter(|l| keep(&l.name))
            .take(8)
            .map(|l| format!("`{}`", l.name))
            .collect()
    };
    let mut like = named(&|n| n.contains(link));
    if like.is_empty() {
        like = named(&|n| n.starts_with(stem));
    }
    Error::MissingLink {
        path: source.to_owned(),
        link: link.to_owned(),
        similar: if like.is_empty() {
            String::new()
        } else {
            format!("; links named like it: {}", like.join(", "))
        },
    }
}

/// URDF `<origin xyz rpy>` → isometry (rpy: roll about x, then pitch about y, then yaw about z,
/// all about fixed axes, i.e. R = Rz(yaw)·Ry(pitch)·Rx(roll)).
fn pose_to_isometry(pose: &urdf_rs::Pose) -> Result<Isometry3<f64>, String> {
    let [x, y, z] = pose.xyz.0;
    let [r, p, yaw] = pose.rpy.0;
    if ![x, y, z, r, p, yaw].iter().all(|v| v.is_finite()) {
        return Err(format!(
            "origin xyz {:?} rpy {:?} is not finite",
            pose.xyz.0, pose.rpy.0
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    ))
}

/// The joints from `base_link` to `tip_link`, base first: the tip's parent joint, its parent
/// link's, and so on up.
fn joint_path<'r>(
    robot: &'r Robot,
    source: &Path,
    base_link: &str,
    tip_link: &str,
) -> Result<Vec<&'r urdf_rs::Joint>> {
    let no_chain = || Error::NoChain {
        path: source.to_owned(),
        base: base_link.to_owned(),
        tip: tip_link.to_owned(),
    };
    let parent_joint: HashMap<&str, &urdf_rs::Joint> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    let mut path = Vec::new();
    let mut link = tip_link;
    while link != base_link {
        let joint = parent_joint.get(link).ok_or_else(no_chain)?;
        path.push(*joint);
        link = joint.parent.link.as_str();
        if path.len() > robot.joints.len() {
            return Err(no_chain());
        }
    }
    path.reverse();
    Ok(path)
}

/// A revolute or continuous joint's axis and limits, refused when the axis is no direction or
/// the limits are no interval with a positive finite velocity.
fn revolute_axis_and_limits(
    joint: &urdf_rs::Joint,
) -> std::result::Result<(Vector3<f64>, JointLimits), String> {
    let axis = Vector3::from(joint.axis.xyz.0);
    if !axis.iter().all(|v| v.is_finite()) || axis.norm() < 1e-9 {
        return Err(format!("axis {axis:?} is not a direction"));
    }
    let limits = if joint.joint_type == JointType::Continuous {
        JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: joint.limit.velocity,
            effort: joint.limit.effort,
        }
    } else {
        JointLimits {
            lower: joint.limit.lower,
            upper: joint.limit.upper,
            velocity: joint.limit.velocity,
            effort: joint.limit.effort,
        }
    };
    if limits.lower.is_nan() || limits.upper.is_nan() || limits.lower > limits.upper {
        return Err(format!(
            "position limits [{}, {}] are not an interval",
            limits.lower, limits.upper
        ));
    }
    let l = &joint.limit;
    if joint.joint_type == JointType::Revolute
        && [l.lower, l.upper, l.effort, l.velocity] == [0.0; 4]
    {
        return Err(
            "has no <limit>: a revolute joint needs lower, upper, effort and velocity".into(),
        );
    }
    if !(limits.velocity > 0.0 && limits.velocity.is_finite()) {
        return Err(format!(
            "velocity limit {} must be finite and > 0",
            limits.velocity
        ));
    }
    Ok((axis, limits))
}
