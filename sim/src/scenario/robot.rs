//! One arm's robot model: its URDF read once, the base → flange chain the controller drives, and
//! the rules for everything else in the file (docs/reference.md, "Robots from URDF"):
//!
//! - the chain between `base_link` and `flange_link` is exactly 7 revolute joints (fixed ones
//!   between them are folded in);
//! - every other link below `base_link` (a hand, its fingers, a sensor) moves rigidly with its
//!   parent, its movable joints held at `flange_fixed_joints` (default 0, clamped into the
//!   limits; a `<mimic>` joint follows its leader);
//! - every link not below `base_link` (a torso, a head, the other arm of a dual-arm URDF) is a
//!   fixed body, its movable joints held at `fixed_joints` the same way;
//! - every collision mesh is a convex hull (or decomposition) of its file ([`super::meshes`]).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use cdsim_controller::SerialChain;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use urdf_rs::JointType;

use crate::error::{Error, Result};
use crate::scenario::meshes::{self, CollisionMesh, MeshResolver};
use crate::scenario::model_check;
use crate::scenario::tables::{ArmSpec, CollisionMode};

/// One arm's model, as loaded and checked.
#[derive(Clone, Debug)]
pub struct ArmModel {
    /// The URDF file.
    pub urdf_path: PathBuf,
    /// The URDF as parsed.
    pub robot: urdf_rs::Robot,
    /// The controller's chain `base_link` → `flange_link`.
    pub chain: SerialChain,
    /// `base_link` and every link below it: the arm's multibody.
    pub subtree: BTreeSet<String>,
    /// The value (rad or m) every movable joint off the chain is held at.
    pub held: BTreeMap<String, f64>,
    /// How the meshes became colliders.
    pub collision: CollisionMode,
    /// Collision meshes by link name and index of the `<collision>` element in the link.
    pub meshes: BTreeMap<(String, usize), CollisionMesh>,
    /// What the model checks found that does not stop a run (the scenario names the arm).
    pub warnings: Vec<String>,
}

/// What makes two arms' models the same: both arms of a pair of identical robots share one load.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelKey {
    urdf: PathBuf,
    base: String,
    flange: String,
    flange_fixed: BTreeMap<String, f64>,
    fixed: BTreeMap<String, f64>,
    collision: CollisionMode,
    packages: BTreeMap<String, PathBuf>,
}

impl ModelKey {
    /// The key of `arm` of a scenario at `scenario_path` whose `[cell]` is `cell`.
    pub fn of(
        scenario_path: &Path,
        cell: &crate::scenario::tables::CellSpec,
        arm: &ArmSpec,
    ) -> Self {
        let (urdf, base, flange) = arm.robot(cell);
        Self {
            urdf: resolve(scenario_path, urdf),
            base: base.to_owned(),
            flange: flange.to_owned(),
            flange_fixed: arm.flange_fixed_joints.clone(),
            fixed: arm.fixed_joints.clone(),
            collision: arm.collision,
            packages: cell
                .packages
                .iter()
                .map(|(k, v)| (k.clone(), resolve(scenario_path, v)))
                .collect(),
        }
    }
}

impl ArmModel {
    /// Loads the model `key` names; `scenario` and `field` (`arm_a`, `arm_b`) name it in errors.
    pub fn load(scenario: &Path, field: &str, key: &ModelKey) -> Result<Self> {
        let urdf = key.urdf.clone();
        let model_error = |message: String| Error::Model {
            path: scenario.to_owned(),
            urdf: urdf.clone(),
            message,
        };
        let urdf_error = |cause| Error::Urdf {
            path: scenario.to_owned(),
            cause,
        };
        let robot = std::fs::read_to_string(&urdf)
            .map_err(|e| e.to_string())
            .and_then(|t| urdf_rs::read_from_string(&t).map_err(|e| e.to_string()))
            .map_err(|message| {
                urdf_error(cdsim_controller::Error::Urdf {
                    path: urdf.clone(),
                    message,
                })
            })?;
        model_check::check_bodies(&robot).map_err(&model_error)?;
        let chain =
            SerialChain::from_robot(&robot, &urdf, &key.base, &key.flange).map_err(urdf_error)?;
        let subtree = subtree(&robot, &key.base);
        let held = held_values(&robot, &chain, &subtree, key)
            .map_err(|m| model_error(format!("{field}: {m}")))?;
        let warnings = model_check::plausibility(&robot, &chain, &subtree).map_err(&model_error)?;
        let resolver = MeshResolver::new(
            urdf.parent().unwrap_or(Path::new(".")),
            key.packages.clone(),
        );
        let meshes = load_meshes(&robot, &resolver, key.collision).map_err(&model_error)?;
        Ok(Self {
            urdf_path: urdf,
            robot,
            chain,
            subtree,
            held,
            collision: key.collision,
            meshes,
            warnings,
        })
    }

    /// The base link, the first moving link and every link rigid with either: what sits
    /// against the URDF's fixed links by design.
    pub fn proximal_links(&self) -> BTreeSet<String> {
        let later: BTreeSet<&str> = self.chain.joints[1..]
            .iter()
            .map(|j| j.name.as_str())
            .collect();
        let mut out = BTreeSet::from([self.chain.base_link.clone()]);
        let mut todo = vec![self.chain.base_link.clone()];
        while let Some(l) = todo.pop() {
            for j in self.robot.joints.iter().filter(|j| j.parent.link == l) {
                if !later.contains(j.name.as_str()) && out.insert(j.child.link.clone()) {
                    todo.push(j.child.link.clone());
                }
            }
        }
        out
    }

    /// Every link below `base_link` with the chain link it hangs on (index into
    /// `chain.links`) and its pose in that link's frame (identity for a chain link).
    pub fn hangs(&self) -> Vec<(String, usize, Isometry3<f64>)> {
        let poses = self.link_poses();
        let parent: std::collections::HashMap<&str, &str> = self
            .robot
            .joints
            .iter()
            .map(|j| (j.child.link.as_str(), j.parent.link.as_str()))
            .collect();
        let mut out = Vec::new();
        for link in self
            .robot
            .links
            .iter()
            .filter(|l| self.subtree.contains(&l.name))
        {
            let mut at = link.name.as_str();
            let hang = loop {
                if let Some(i) = self.chain.links.iter().position(|c| c.name == at) {
                    break Some(i);
                }
                match parent.get(at) {
                    Some(p) => at = p,
                    None => break None,
                }
            };
            if let Some(i) = hang {
                let rel = poses[&self.chain.links[i].name].inverse() * poses[&link.name];
                out.push((link.name.clone(), i, rel));
            }
        }
        out
    }

    /// The URDF's link `name`.
    pub fn link(&self, name: &str) -> Option<&urdf_rs::Link> {
        self.robot.links.iter().find(|l| l.name == name)
    }

    /// `T_root_link` of every link at the held joint values (the chain at zero), from the URDF's
    /// root link.
    pub fn link_poses(&self) -> BTreeMap<String, Isometry3<f64>> {
        let mut poses = BTreeMap::new();
        let children: std::collections::HashSet<&str> = self
            .robot
            .joints
            .iter()
            .map(|j| j.child.link.as_str())
            .collect();
        let mut todo: Vec<(String, Isometry3<f64>)> = self
            .robot
            .links
            .iter()
            .filter(|l| !children.contains(l.name.as_str()))
            .map(|l| (l.name.clone(), Isometry3::identity()))
            .collect();
        while let Some((link, t)) = todo.pop() {
            for j in self.robot.joints.iter().filter(|j| j.parent.link == link) {
                let value = self.held.get(&j.name).copied().unwrap_or(0.0);
                todo.push((j.child.link.clone(), t * joint_transform(j, value)));
            }
            poses.insert(link, t);
        }
        poses
    }

    /// The URDF's joints below `base_link` as the physics builds them: the chain's as they
    /// are, every other one fixed at its held value (its origin moved by its motion).
    pub fn frozen_subtree(&self) -> urdf_rs::Robot {
        let chain: BTreeSet<&str> = self.chain.joints.iter().map(|j| j.name.as_str()).collect();
        let mut robot = self.robot.clone();
        robot.links.retain(|l| self.subtree.contains(&l.name));
        robot.joints.retain(|j| {
            self.subtree.contains(&j.child.link) && self.subtree.contains(&j.parent.link)
        });
        for j in &mut robot.joints {
            if chain.contains(j.name.as_str()) || j.joint_type == JointType::Fixed {
                continue;
            }
            let value = self.held.get(&j.name).copied().unwrap_or(0.0);
            j.origin = to_pose(&joint_transform(j, value));
            j.joint_type = JointType::Fixed;
            j.mimic = None;
        }
        robot
    }
}

/// `base` and every link below it.
fn subtree(robot: &urdf_rs::Robot, base: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::from([base.to_owned()]);
    let mut todo = vec![base.to_owned()];
    while let Some(l) = todo.pop() {
        for j in robot.joints.iter().filter(|j| j.parent.link == l) {
            if out.insert(j.child.link.clone()) {
                todo.push(j.child.link.clone());
            }
        }
    }
    out
}

/// The value of every movable joint off the chain: given, a `<mimic>` leader's, or 0 clamped
/// into its limits. A named joint that is not there, on the chain, in the other table or
/// outside its limits is an error.
fn held_values(
    robot: &urdf_rs::Robot,
    chain: &SerialChain,
    subtree: &BTreeSet<String>,
    key: &ModelKey,
) -> std::result::Result<BTreeMap<String, f64>, String> {
    let on_chain: BTreeSet<&str> = chain.joints.iter().map(|j| j.name.as_str()).collect();
    let movable = |j: &urdf_rs::Joint| {
        !matches!(j.joint_type, JointType::Fixed) && !on_chain.contains(j.name.as_str())
    };
    for (table, names, inside) in [
        ("flange_fixed_joints", &key.flange_fixed, true),
        ("fixed_joints", &key.fixed, false),
    ] {
        for (name, value) in names {
            let Some(j) = robot.joints.iter().find(|j| &j.name == name) else {
                return Err(format!("{table}.{name}: the URDF has no joint `{name}`"));
            };
            if on_chain.contains(name.as_str()) {
                return Err(format!(
                    "{table}.{name}: `{name}` is on the chain; set it in q_init"
                ));
            }
            if !movable(j) {
                return Err(format!("{table}.{name}: `{name}` is a fixed joint"));
            }
            if subtree.contains(&j.child.link) != inside {
                let other = if inside {
                    "fixed_joints (it is outside the base → flange subtree)"
                } else {
                    "flange_fixed_joints (it moves with the arm)"
                };
                return Err(format!("{table}.{name}: `{name}` belongs in {other}"));
            }
            let l = &j.limit;
            let bounded = matches!(j.joint_type, JointType::Revolute | JointType::Prismatic);
            if !value.is_finite()
                || (bounded && (*value < l.lower - 1e-9 || *value > l.upper + 1e-9))
            {
                return Err(format!(
                    "{table}.{name}: {value} is outside the joint's limits [{}, {}]",
                    l.lower, l.upper
                ));
            }
        }
    }
    let mut held = BTreeMap::new();
    for j in robot.joints.iter().filter(|j| movable(j)) {
        let given = key.flange_fixed.get(&j.name).or(key.fixed.get(&j.name));
        let v = given.copied().unwrap_or_else(|| {
            if matches!(j.joint_type, JointType::Revolute | JointType::Prismatic) {
                0.0_f64.clamp(j.limit.lower.min(j.limit.upper), j.limit.upper)
            } else {
                0.0
            }
        });
        held.insert(j.name.clone(), v);
    }
    // A mimic joint not named follows its leader.
    for j in robot.joints.iter().filter(|j| movable(j)) {
        let named = key.flange_fixed.contains_key(&j.name) || key.fixed.contains_key(&j.name);
        if let (false, Some(m)) = (named, &j.mimic)
            && let Some(lead) = held.get(&m.joint).copied()
        {
            let v = lead * m.multiplier.unwrap_or(1.0) + m.offset.unwrap_or(0.0);
            held.insert(j.name.clone(), v);
        }
    }
    Ok(held)
}

/// A URDF `<origin>` as an isometry (rpy: R = Rz·Ry·Rx).
pub fn origin(o: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = o.xyz.0;
    let [r, p, yaw] = o.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

/// The transform a joint makes at `value`: its origin, then its motion.
pub fn joint_transform(j: &urdf_rs::Joint, value: f64) -> Isometry3<f64> {
    let origin = origin(&j.origin);
    let axis = Vector3::from(j.axis.xyz.0);
    let motion = match j.joint_type {
        JointType::Revolute | JointType::Continuous if axis.norm() > 0.0 => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), value),
        ),
        JointType::Prismatic if axis.norm() > 0.0 => Isometry3::from_parts(
            Translation3::from(axis.normalize() * value),
            UnitQuaternion::identity(),
        ),
        _ => Isometry3::identity(),
    };
    origin * motion
}

/// An isometry as a URDF `<origin>`.
fn to_pose(t: &Isometry3<f64>) -> urdf_rs::Pose {
    let (r, p, y) = t.rotation.euler_angles();
    let v = t.translation.vector;
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3([v.x, v.y, v.z]),
        rpy: urdf_rs::Vec3([r, p, y]),
    }
}

/// Every `<collision>` mesh of the URDF as convex pieces.
fn load_meshes(
    robot: &urdf_rs::Robot,
    resolver: &MeshResolver,
    mode: CollisionMode,
) -> std::result::Result<BTreeMap<(String, usize), CollisionMesh>, String> {
    let cache = meshes::cache_dir();
    let mut out = BTreeMap::new();
    for link in &robot.links {
        for (i, c) in link.collision.iter().enumerate() {
            let urdf_rs::Geometry::Mesh { filename, scale } = &c.geometry else {
                continue;
            };
            let at = format!("link `{}`: collision {i}: mesh `{filename}`", link.name);
            let file = resolver.resolve(filename).map_err(|looked| {
                let looked: Vec<String> = looked.iter().map(|p| p.display().to_string()).collect();
                let hint = if filename.starts_with("package://") && looked.is_empty() {
                    " (name the package in [cell] packages = { NAME = \"folder\" }, or set ROS_PACKAGE_PATH)"
                } else {
                    ""
                };
                format!(
                    "{at}: not found; looked in: [{}]{hint}",
                    looked.join(", ")
                )
            })?;
            let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
            if scale.iter().any(|s| !(s.is_finite() && *s != 0.0)) {
                return Err(format!("{at}: scale {scale:?} must be finite and non-zero"));
            }
            let (pieces, cached) = meshes::convex_pieces(&file, scale, mode, cache.as_deref())
                .map_err(|m| format!("{at} ({}): {m}", file.display()))?;
            out.insert(
                (link.name.clone(), i),
                CollisionMesh {
                    uri: filename.clone(),
                    file,
                    pieces,
                    cached,
                },
            );
        }
    }
    Ok(out)
}

/// A path given in a scenario, relative to the scenario file.
pub fn resolve(scenario: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_owned()
    } else {
        scenario.parent().unwrap_or(Path::new(".")).join(p)
    }
}
