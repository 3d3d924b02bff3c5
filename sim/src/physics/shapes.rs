//! The peg's and the block's colliders, as the simulation builds them (used by the world and by
//! the contact-geometry tests, which must see the same shapes).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::prelude::{ActiveHooks, Collider, ColliderBuilder};

use super::groups::Role;
use super::units::Units;
use crate::scenario::scene::{self, PegProfile};
use crate::scenario::{HoleSpec, PegSpec, PhysicsSpec};

/// The peg's collider, placed by `t_owner_tool` (Σ_T in the frame of the body that carries it).
pub fn peg_collider(
    units: &Units,
    t_owner_tool: &Isometry3<f64>,
    peg: &PegSpec,
    physics: &PhysicsSpec,
) -> Collider {
    let shape = scene::peg_shape(peg);
    let centre = t_owner_tool * shape.t_tool_centre;
    let builder = match shape.profile {
        PegProfile::Capsule {
            radius,
            half_height,
        } => ColliderBuilder::capsule_z(units.length(half_height), units.length(radius))
            .position(units.pose(&centre)),
        PegProfile::RoundCylinder {
            radius,
            half_height,
            edge_radius,
        } => {
            // parry's cylinders run along y: turn y onto the peg's z.
            let y_to_z =
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
            ColliderBuilder::round_cylinder(
                units.length(half_height - edge_radius),
                units.length(radius - edge_radius),
                units.length(edge_radius),
            )
            .position(units.pose(&(centre * y_to_z)))
        }
        PegProfile::RoundCuboid {
            half_extents: h,
            edge_radius,
        } => ColliderBuilder::round_cuboid(
            units.length(h.x - edge_radius),
            units.length(h.y - edge_radius),
            units.length(h.z - edge_radius),
            units.length(edge_radius),
        )
        .position(units.pose(&centre)),
    };
    builder
        .density(units.density(peg.density))
        .friction(physics.friction as _)
        .collision_groups(Role::Peg.groups())
        .active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS | ActiveHooks::MODIFY_SOLVER_CONTACTS)
        .build()
}

/// The block's colliders (cuboids), placed by `t_owner_obj` (Σ_obj in the frame of the body that
/// carries it).
pub fn hole_colliders(
    units: &Units,
    t_owner_obj: &Isometry3<f64>,
    peg: &PegSpec,
    hole: &HoleSpec,
    axis: usize,
    physics: &PhysicsSpec,
) -> Vec<Collider> {
    scene::hole_pieces(peg, hole, axis)
        .into_iter()
        .map(|piece| {
            let h = piece.half_extents;
            ColliderBuilder::cuboid(units.length(h.x), units.length(h.y), units.length(h.z))
                .position(units.pose(&(t_owner_obj * piece.pose)))
                .density(units.density(hole.density))
                .friction(physics.friction as _)
                .collision_groups(Role::Block.groups())
                .active_hooks(
                    ActiveHooks::FILTER_CONTACT_PAIRS | ActiveHooks::MODIFY_SOLVER_CONTACTS,
                )
                .build()
        })
        .collect()
}
