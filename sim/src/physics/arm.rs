//! One arm of the cell as a rapier multibody, from its model ([`ArmModel`]) through
//! rapier3d-urdf: the base → flange subtree with every joint off the chain frozen, primitive
//! colliders from rapier3d-urdf, mesh colliders as the model's convex pieces. The links outside
//! the arms are fixed bodies ([`load_fixture`]).

use std::path::Path;

use cdsim_controller::ARM_DOF;
use nalgebra::Isometry3;
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::units::Units;
use crate::error::{Error, Result};
use crate::scenario::meshes::{CollisionMesh, piece_shape};
use crate::scenario::robot::ArmModel;

/// Rapier handles of one arm.
#[derive(Clone, Debug)]
pub struct ArmHandles {
    /// Index of the arm's multibody.
    pub multibody: MultibodyIndex,
    /// Multibody link id of the child link of each revolute joint (controller order).
    pub links: [usize; ARM_DOF],
    /// Generalised-coordinate index of each revolute joint.
    pub dofs: [usize; ARM_DOF],
    /// Every rigid body of the arm, with its URDF link name.
    pub bodies: Vec<(String, RigidBodyHandle)>,
    /// The flange body.
    pub flange: RigidBodyHandle,
}

fn urdf_error(path: &Path, message: String) -> Error {
    Error::World {
        path: path.to_owned(),
        message: format!("cannot load URDF for the physics: {message}"),
    }
}

/// `robot` with its inertias in the world's units (rapier3d-urdf's `scale` scales lengths
/// only) and without its meshes (the model's convex pieces replace them).
fn in_units(robot: &urdf_rs::Robot, units: &Units) -> urdf_rs::Robot {
    let mut robot = robot.clone();
    for link in &mut robot.links {
        link.visual.clear();
        link.collision
            .retain(|c| !matches!(c.geometry, urdf_rs::Geometry::Mesh { .. }));
        let i = &mut link.inertial.inertia;
        for v in [
            &mut i.ixx, &mut i.ixy, &mut i.ixz, &mut i.iyy, &mut i.iyz, &mut i.izz,
        ] {
            *v = units.inertia(*v);
        }
    }
    robot
}

/// The mesh colliders of `link` (the model's convex pieces, massless: the URDF's inertial is
/// the link's mass) on `body`.
fn attach_meshes(
    world: &mut PhysicsWorld,
    units: &Units,
    model: &ArmModel,
    link: &urdf_rs::Link,
    body: RigidBodyHandle,
) {
    for (i, c) in link.collision.iter().enumerate() {
        let Some(mesh) = model.meshes.get(&(link.name.clone(), i)) else {
            continue;
        };
        let origin = crate::scenario::robot::origin(&c.origin);
        for collider in mesh_colliders(mesh, units, &origin) {
            world
                .colliders
                .insert_with_parent(collider, body, &mut world.bodies);
        }
    }
}

/// The colliders of one mesh at `origin` in its link's frame.
fn mesh_colliders(mesh: &CollisionMesh, units: &Units, origin: &Isometry3<f64>) -> Vec<Collider> {
    mesh.pieces
        .iter()
        .filter_map(|p| piece_shape(p, units.per_metre))
        .map(|shape| {
            ColliderBuilder::new(shape)
                .density(0.0)
                .position(units.pose(origin))
                .build()
        })
        .collect()
}

/// Inserts the URDF link `link` of `model` as a fixed body at `t_world_link`, with its
/// colliders; `None` when it has no collision shape (a frame, an empty `world` link).
pub fn load_fixture(
    world: &mut PhysicsWorld,
    units: &Units,
    model: &ArmModel,
    link: &str,
    t_world_link: &Isometry3<f64>,
) -> Option<RigidBodyHandle> {
    let l = model.link(link)?;
    if l.collision.is_empty() {
        return None;
    }
    let alone = urdf_rs::Robot {
        name: link.to_owned(),
        links: vec![l.clone()],
        joints: Vec::new(),
        materials: Vec::new(),
    };
    let options = UrdfLoaderOptions {
        make_roots_fixed: true,
        shift: units.pose(t_world_link),
        scale: units.length(1.0),
        squeeze_empty_fixed_links: false,
        ..Default::default()
    };
    let loaded = UrdfRobot::from_robot(&in_units(&alone, units), options, Path::new("."));
    let handles = loaded.insert_using_impulse_joints(
        &mut world.bodies,
        &mut world.colliders,
        &mut world.impulse_joints,
    );
    let body = handles.links.first()?.body;
    attach_meshes(world, units, model, l, body);
    Some(body)
}

/// Inserts one arm of `model` into `world`: base fixed at `t_world_base`, joints at `q0`, no
/// gravity (exact compensation), rapier's default joint damping replaced by the impedance's.
pub fn load_arm(
    world: &mut PhysicsWorld,
    units: &Units,
    model: &ArmModel,
    t_world_base: &Isometry3<f64>,
    q0: &[f64],
) -> Result<ArmHandles> {
    let urdf_path = model.urdf_path.as_path();
    let cell_chain = &model.chain;
    let robot = &model.frozen_subtree();
    let options = UrdfLoaderOptions {
        make_roots_fixed: true,
        shift: units.pose(t_world_base),
        scale: units.length(1.0),
        squeeze_empty_fixed_links: false,
        // The controller moves the springs' rest angles every tick: an arm must never sleep.
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        ..Default::default()
    };
    let loaded = UrdfRobot::from_robot(
        &in_units(robot, units),
        options,
        urdf_path.parent().unwrap_or(Path::new(".")),
    );
    let handles = loaded.insert_using_multibody_joints(
        &mut world.bodies,
        &mut world.colliders,
        &mut world.multibody_joints,
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );
    let bodies: Vec<(String, RigidBodyHandle)> = robot
        .links
        .iter()
        .zip(&handles.links)
        .map(|(l, h)| (l.name.clone(), h.body))
        .collect();
    for (link, (_, body)) in robot.links.iter().zip(&bodies) {
        attach_meshes(world, units, model, link, *body);
    }
    let body_of = |link: &str| {
        bodies
            .iter()
            .find(|(n, _)| n == link)
            .map(|(_, h)| *h)
            .ok_or_else(|| urdf_error(urdf_path, format!("link `{link}` has no rigid body")))
    };
    let flange = body_of(&cell_chain.tip_link)?;
    // Exact gravity compensation: no arm body feels gravity.
    for (_, h) in &bodies {
        world.bodies[*h].set_gravity_scale(0.0, true);
    }
    let link_id = |world: &PhysicsWorld, body: RigidBodyHandle| {
        world.multibody_joints.rigid_body_link(body).copied()
    };
    let Some(root) = link_id(world, flange) else {
        return Err(urdf_error(
            urdf_path,
            "the flange is not part of a multibody".into(),
        ));
    };
    let mut links = [0; ARM_DOF];
    for (i, joint) in cell_chain.joints.iter().enumerate() {
        let child = robot
            .joints
            .iter()
            .find(|j| j.name == joint.name)
            .map(|j| j.child.link.clone())
            .unwrap_or_default();
        let id = link_id(world, body_of(&child)?).ok_or_else(|| {
            urdf_error(
                urdf_path,
                format!("joint `{}` is not a multibody joint", joint.name),
            )
        })?;
        links[i] = id.id;
    }
    let dofs = place_at(world, root.multibody, &links, q0);
    Ok(ArmHandles {
        multibody: root.multibody,
        links,
        dofs,
        bodies,
        flange,
    })
}

/// Sets the arm's joints `links` to `q0` (after the first forward kinematics has collapsed the
/// fixed root's free DoFs) with rapier's default damping removed (the impedance sets it every
/// tick); the generalised-coordinate index of each joint.
fn place_at(
    world: &mut PhysicsWorld,
    multibody: MultibodyIndex,
    links: &[usize; ARM_DOF],
    q0: &[f64],
) -> [usize; ARM_DOF] {
    let (bodies_set, mbs) = (&mut world.bodies, &mut world.multibody_joints);
    let mb = mbs
        .get_multibody_mut(multibody)
        .expect("the multibody of a link exists");
    mb.forward_kinematics(bodies_set, true);
    let dofs: [usize; ARM_DOF] = std::array::from_fn(|i| {
        mb.link(links[i])
            .expect("link id from rapier")
            .assembly_id()
    });
    let mut disp = vec![0.0; mb.ndofs()];
    for i in 0..ARM_DOF {
        disp[dofs[i]] = q0[i] as Real;
    }
    mb.apply_displacements(&disp);
    mb.forward_kinematics(bodies_set, true);
    mb.update_rigid_bodies(bodies_set, true);
    mb.damping_mut().fill(0.0);
    dofs
}
