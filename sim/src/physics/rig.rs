//! A contact rig: the scenario's peg as a free rigid body in its block's hole, driven by a wrench
//! applied at the tip, with the same shapes, units, friction and contact settings as the cell.
//! It isolates the contact mechanics from the arms. Built for Whitney's two-point check, it does
//! not serve it: rapier does not hold this light free body on a wall under a sustained load (it
//! sinks in; `tests/two_point_contact.rs` pins it), so that check runs in the cell.
//!
//! Frames: Σ_hole is the rig's world frame — the hole opens towards +z at its origin (the mouth)
//! and runs along −z; the block is fixed. Σ_T is the peg's tip frame as in the cell: origin at the
//! centre of the tip face, z_T pointing out of the tip (into the hole), the peg along −z_T.

use nalgebra::{Isometry3, Vector3};
use rapier3d::prelude::{
    ColliderHandle, GenericJointBuilder, JointAxesMask, PhysicsWorld, Real, RigidBodyBuilder,
    RigidBodyHandle,
};

use super::sensor;
use super::shapes::{hole_colliders, peg_collider};
use super::units::Units;
use super::world::empty_world;
use crate::plant::ContactPoint;
use crate::scenario::Scenario;

/// The rig: a fixed block and a free peg.
pub struct ContactRig {
    world: PhysicsWorld,
    units: Units,
    body: RigidBodyHandle,
    peg: ColliderHandle,
    points: Vec<ContactPoint>,
}

impl ContactRig {
    /// The block of `scenario` at Σ_hole (hole along z, whatever the scenario's axis) and its peg
    /// at rest with its tip frame at `t_hole_tip`; no gravity (the cell compensates it).
    pub fn new(scenario: &Scenario, t_hole_tip: &Isometry3<f64>) -> Self {
        let s = &scenario.spec;
        let units = Units {
            per_metre: s.physics.length_unit,
        };
        let mut world = empty_world(&s.physics, &units);
        world.gravity = units.gravity(0.0);
        let block = world.bodies.insert(RigidBodyBuilder::fixed());
        for c in hole_colliders(
            &units,
            &Isometry3::identity(),
            &s.peg,
            &s.hole,
            2,
            &s.physics,
        ) {
            world
                .colliders
                .insert_with_parent(c, block, &mut world.bodies);
        }
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(units.pose(t_hole_tip))
                .can_sleep(false),
        );
        // The peg is the one link of a multibody on a joint free in all six axes, rooted at the
        // block: its contacts then take rapier's multibody (generic) path, the path of the arms'
        // peg in the cell. (As a plain free rigid body it behaves the same way on the wall: see
        // tests/two_point_contact.rs.)
        let free = GenericJointBuilder::new(JointAxesMask::empty())
            .local_frame1(units.pose(t_hole_tip))
            .build();
        let joint = world
            .multibody_joints
            .insert(block, body, free, true)
            .expect("a free joint between two bodies");
        let mb = world
            .multibody_joints
            .get_mut(joint)
            .map(|(mb, _)| mb)
            .expect("the peg's multibody");
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        let peg = world.colliders.insert_with_parent(
            peg_collider(&units, &Isometry3::identity(), &s.peg, &s.physics),
            body,
            &mut world.bodies,
        );
        Self {
            world,
            units,
            body,
            peg,
            points: Vec::new(),
        }
    }

    /// Advances by `h` with `force` and `moment` (N, N·m, in Σ_hole) applied at the tip (the origin
    /// of Σ_T); refreshes [`Self::contacts`].
    pub fn step(&mut self, h: f64, force: &Vector3<f64>, moment: &Vector3<f64>) {
        let tip = self.tip_pose();
        let rb = &mut self.world.bodies[self.body];
        rb.reset_forces(true);
        rb.add_force_at_point(
            self.units.force(force),
            self.units.point(&tip.translation.vector),
            true,
        );
        rb.add_torque(self.units.torque(moment), true);
        self.world.integration_parameters.dt = h as Real;
        self.world.step();
        let tip = self.tip_pose();
        sensor::read(
            &self.world,
            &self.units,
            self.peg,
            &Isometry3::translation(tip.translation.x, tip.translation.y, tip.translation.z),
            h,
            &mut self.points,
        );
    }

    /// The deepest penetration among the solver's contacts of the last step, m (0 if none).
    pub fn max_penetration(&self) -> f64 {
        let mut deepest: f64 = 0.0;
        for pair in self.world.narrow_phase.contact_pairs_with(self.peg) {
            for m in pair.solver_manifolds() {
                for sc in &m.data.solver_contacts {
                    deepest = deepest.max(-self.units.length_si(sc.dist));
                }
            }
        }
        deepest
    }

    /// `T_hole_tip` now.
    pub fn tip_pose(&self) -> Isometry3<f64> {
        self.units.pose_si(self.world.bodies[self.body].position())
    }

    /// The contacts of the last step (Σ_hole).
    pub fn contacts(&self) -> &[ContactPoint] {
        &self.points
    }
}
