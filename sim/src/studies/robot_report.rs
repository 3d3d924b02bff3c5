//! What `cdsim inspect` says of each arm's robot model: the file, the chain, the joints held
//! rigid, the colliders the physics builds (a mesh's convex pieces and their vertices), the
//! fixed links, and what the model checks found.

use std::fmt;

use serde::Serialize;

use crate::scenario::loaded::Scenario;

/// One arm's model as the cell uses it.
#[derive(Debug, Serialize)]
pub struct RobotReport {
    pub arm: &'static str,
    pub urdf: String,
    pub base_link: String,
    pub flange_link: String,
    /// The chain's 7 revolute joints, base first.
    pub joints: Vec<String>,
    /// Joints off the chain and the values they are held at (rad or m).
    pub held_joints: std::collections::BTreeMap<String, f64>,
    /// `hull` or `decomposition`.
    pub collision: String,
    /// Links of the arm's multibody, and how many of them carry a collider.
    pub links: usize,
    pub links_with_colliders: usize,
    /// Primitive colliders (box, cylinder, sphere, capsule).
    pub primitives: usize,
    /// Collision meshes, their convex pieces and the pieces' vertices.
    pub meshes: usize,
    pub mesh_pieces: usize,
    pub mesh_vertices: usize,
    /// Meshes whose pieces came from the disk cache.
    pub meshes_cached: usize,
    /// Links of this model fixed in the world (outside both arms), with colliders.
    pub fixed_links: Vec<String>,
    pub warnings: Vec<String>,
}

impl RobotReport {
    /// Both arms' reports.
    pub fn of(scenario: &Scenario) -> Vec<Self> {
        ["A", "B"]
            .into_iter()
            .enumerate()
            .map(|(i, arm)| {
                let m = &scenario.arms[i];
                let in_arm = |l: &&urdf_rs::Link| m.subtree.contains(&l.name);
                let links: Vec<&urdf_rs::Link> = m.robot.links.iter().filter(in_arm).collect();
                let meshes: Vec<_> = m
                    .meshes
                    .iter()
                    .filter(|((l, _), _)| m.subtree.contains(l))
                    .map(|(_, v)| v)
                    .collect();
                let primitives = links
                    .iter()
                    .flat_map(|l| &l.collision)
                    .filter(|c| !matches!(c.geometry, urdf_rs::Geometry::Mesh { .. }))
                    .count();
                RobotReport {
                    arm,
                    urdf: m.urdf_path.display().to_string(),
                    base_link: m.chain.base_link.clone(),
                    flange_link: m.chain.tip_link.clone(),
                    joints: m.chain.joints.iter().map(|j| j.name.clone()).collect(),
                    held_joints: m
                        .held
                        .iter()
                        .filter(|(j, _)| {
                            m.robot
                                .joints
                                .iter()
                                .any(|u| &u.name == *j && m.subtree.contains(&u.child.link))
                        })
                        .map(|(k, v)| (k.clone(), *v))
                        .collect(),
                    collision: format!("{:?}", m.collision).to_lowercase(),
                    links: links.len(),
                    links_with_colliders: links.iter().filter(|l| !l.collision.is_empty()).count(),
                    primitives,
                    meshes: meshes.len(),
                    mesh_pieces: meshes.iter().map(|c| c.pieces.len()).sum(),
                    mesh_vertices: meshes.iter().map(|c| c.vertex_count()).sum(),
                    meshes_cached: meshes.iter().filter(|c| c.cached).count(),
                    fixed_links: scenario
                        .fixtures
                        .iter()
                        .filter(|f| f.model == i)
                        .filter(|f| m.link(&f.link).is_some_and(|l| !l.collision.is_empty()))
                        .map(|f| f.link.clone())
                        .collect(),
                    warnings: m.warnings.clone(),
                }
            })
            .collect()
    }
}

impl fmt::Display for RobotReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "arm {}: {} ({} → {}): joints {}",
            self.arm,
            self.urdf,
            self.base_link,
            self.flange_link,
            self.joints.join(", ")
        )?;
        writeln!(
            f,
            "  {} links, {} with colliders: {} primitives, {} meshes as {} ({} convex pieces, {} vertices; {} from the cache)",
            self.links,
            self.links_with_colliders,
            self.primitives,
            self.meshes,
            self.collision,
            self.mesh_pieces,
            self.mesh_vertices,
            self.meshes_cached
        )?;
        if !self.held_joints.is_empty() {
            let held: Vec<String> = self
                .held_joints
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            writeln!(f, "  held rigid: {}", held.join(", "))?;
        }
        if !self.fixed_links.is_empty() {
            writeln!(f, "  fixed links: {}", self.fixed_links.join(", "))?;
        }
        for w in &self.warnings {
            writeln!(f, "  warning: {w}")?;
        }
        Ok(())
    }
}
