//! The force/torque sensor between peg and flange, and the contact list of the peg.
//!
//! Rapier's contact data per point: the normal impulse λ_n ≥ 0 (the step's total) along the
//! manifold normal n (from collider 1 to collider 2) and the friction impulse t (world) applied to
//! collider 1. So collider 1 receives −n λ_n + t and collider 2 the opposite; force = impulse / h.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};

use super::from_pose;
use super::world::CellWorld;

/// The F/T sensor's reading: the wrench `[f; τ]` (N, N·m) on the peg from what it touches,
/// about the sensor origin, in the sensor frame; plus the same force in the world. The peg's own
/// weight and inertia are not in it (as after the usual tool-load compensation).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    /// The force in the world frame.
    pub force_world: Vector3<f64>,
}

/// One contact point on the peg.
#[derive(Clone, Copy, Debug)]
pub struct ContactSample {
    /// Contact point in the world (m).
    pub point: Vector3<f64>,
    /// Unit normal in the world, pointing from the hole into the peg.
    pub normal: Vector3<f64>,
    /// Force on the peg (N, world), friction included.
    pub force: Vector3<f64>,
}

/// Pose of the sensor's measuring face in the world: the peg's base, axes of Σ_T.
pub fn sensor_pose(world: &CellWorld) -> Isometry3<f64> {
    world.flange_pose(1) * world.t_flange_tool * Translation3::new(0.0, 0.0, -world.peg_spec.length)
}

/// The wrench on the peg from everything it touches, about the sensor origin, in the sensor
/// frame, over a physics step of length `h`; and the contacts themselves (world frame).
pub fn peg_contacts(world: &CellWorld, h: f64) -> (Wrench, Vec<ContactSample>) {
    let sensor = sensor_pose(world);
    let origin = sensor.translation.vector;
    let mut f_world = Vector3::zeros();
    let mut tau_world = Vector3::zeros();
    let mut samples = Vec::new();
    for pair in world.world.narrow_phase.contact_pairs_with(world.peg) {
        let peg_is_first = pair.collider1 == world.peg;
        let c1 = &world.world.colliders[pair.collider1];
        let pose1 = from_pose(c1.position());
        for m in pair.solver_manifolds() {
            let n = Vector3::new(m.data.normal.x, m.data.normal.y, m.data.normal.z).cast::<f64>();
            for p in &m.points {
                let lambda = p.data.impulse as f64;
                let t = p.data.warmstart_tangent_world;
                let t = Vector3::new(t.x, t.y, t.z).cast::<f64>();
                if lambda <= 0.0 && t.norm_squared() == 0.0 {
                    continue;
                }
                let on_first = -n * lambda + t;
                let force = if peg_is_first { on_first } else { -on_first } / h;
                let lp = p.local_p1;
                let point = (pose1 * Point3::new(lp.x as f64, lp.y as f64, lp.z as f64)).coords;
                f_world += force;
                tau_world += (point - origin).cross(&force);
                samples.push(ContactSample {
                    point,
                    normal: if peg_is_first { -n } else { n },
                    force,
                });
            }
        }
    }
    let r = sensor.rotation.inverse();
    (
        Wrench {
            force: r * f_world,
            torque: r * tau_world,
            force_world: f_world,
        },
        samples,
    )
}
