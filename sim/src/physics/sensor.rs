//! The force/torque sensor between peg and flange, and the contact list of the peg.
//!
//! Rapier's contact data per point: the normal impulse λ_n ≥ 0 (the step's total) along the
//! manifold normal n (from collider 1 to collider 2) and the friction impulse t (world) applied to
//! collider 1. So collider 1 receives −n λ_n + t and collider 2 the opposite; force = impulse / h.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::{ColliderHandle, PhysicsWorld};

use super::units::Units;
use crate::interface::plant::{ContactPoint, Wrench};

/// The wrench on the peg from everything it touches over a physics step of length `h`, about the
/// origin of `t_world_sensor`, in its frame; `points` is refilled with the contacts (world).
pub fn read(
    world: &PhysicsWorld,
    units: &Units,
    peg: ColliderHandle,
    t_world_sensor: &Isometry3<f64>,
    h: f64,
    points: &mut Vec<ContactPoint>,
) -> Wrench {
    let origin = t_world_sensor.translation.vector;
    let mut f_world = Vector3::zeros();
    let mut tau_world = Vector3::zeros();
    points.clear();
    for pair in world.narrow_phase.contact_pairs_with(peg) {
        let peg_is_first = pair.collider1 == peg;
        let c1 = &world.colliders[pair.collider1];
        let pose1 = units.pose_si(c1.position());
        for m in pair.solver_manifolds() {
            let n = Vector3::new(m.data.normal.x, m.data.normal.y, m.data.normal.z).cast::<f64>();
            // Only the points the solver used this step: the manifold may hold others whose
            // impulses are stale (carried over by contact matching from an earlier step).
            for sc in &m.data.solver_contacts {
                let Some(p) = m.points.get(sc.contact_indices()[0] as usize) else {
                    continue;
                };
                let lambda = p.data.impulse as f64;
                let t = p.data.warmstart_tangent_world;
                let t = Vector3::new(t.x, t.y, t.z).cast::<f64>();
                if lambda <= 0.0 && t.norm_squared() == 0.0 {
                    continue;
                }
                let on_first = -n * lambda + t;
                let force = units.force_si(&(if peg_is_first { on_first } else { -on_first } / h));
                let lp = p.local_p1;
                let point = (pose1 * Point3::from(units.point_si(lp))).coords;
                f_world += force;
                tau_world += (point - origin).cross(&force);
                points.push(ContactPoint {
                    point,
                    normal: if peg_is_first { -n } else { n },
                    force,
                    penetration_m: (-units.length_si(p.dist)).max(0.0),
                });
            }
        }
    }
    let r = t_world_sensor.rotation.inverse();
    Wrench {
        force: r * f_world,
        torque: r * tau_world,
        force_world: f_world,
    }
}
