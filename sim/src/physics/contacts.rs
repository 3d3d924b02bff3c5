//! Which contacts of the cell go to the solver: those that can carry load in the coming step.
//!
//! rapier hands the solver every manifold point within the prediction distance (0.5 mm here,
//! what the convergence study needs so that a fast approach is caught). Pressed into the hole's
//! bottom that was 226 solver contacts on 65 manifolds (the peg's side within 0.5 mm of all 32
//! wall segments and the chamfer slabs' lower edges), one of which carried load, and 97 pairs
//! in the narrow phase, the peg beside every block piece (292 with rapier's default broad-phase
//! skin, 40 mm in the cell's millimetres: arm B's wrist and flange beside 96 pieces each; the cell
//! sets 1 mm, [`super::world::BROAD_PHASE_SKIN`]). A speculative contact at
//! separation d > 0 acts only once the bodies close faster than d/h, and each one costs the
//! multibody solver a generic constraint (an M⁻¹Jᵀ solve per row). [`LoadPathContacts`] keeps
//! a solver contact only when it is at most `floor + safety · h · |v_rel|` apart, |v_rel| the
//! relative speed of the two bodies at that point (an upper bound of the closing speed), and
//! skips the narrow phase of a pair whose shapes are provably farther apart than that for any
//! of their points. What it drops stays inert unless the gap closes faster than `safety` times
//! the bodies' present speed plus `floor / h` within one step; the next step sees it again.
//! `physics.active_contact_distance` is `floor`; at the prediction distance nothing is dropped
//! (rapier's own rule, bit-identical), and `cdsim converge` shows what the default changes.

use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::{
    Collider, ColliderHandle, ColliderSet, ContactModificationContext, PairFilterContext,
    PhysicsHooks, Real, RigidBodyHandle, RigidBodySet, Shape, ShapeType, SolverFlags,
};

/// The multiple of the step's relative travel within which a contact is kept (beyond `floor`):
/// a closing speed may double within one step before a dropped contact would have acted.
pub const SAFETY: Real = 2.0;

/// The physics hook that keeps out of the solver, and out of the narrow phase, the contacts
/// that cannot carry load in the coming step. [`Self::prepare`] before every step.
#[derive(Clone, Debug)]
pub struct LoadPathContacts {
    /// Separation (world units) within which a contact is always kept.
    floor: Real,
    /// rapier's prediction distance (world units): no contact is farther apart.
    prediction: Real,
    /// The step (s) the solver takes next.
    dt: Real,
    /// Per body (by handle index): a radius about its centre of mass that holds its colliders.
    radius: Vec<Real>,
    /// Per body: an upper bound of the speed of any point of its colliders, at the step's start.
    speed: Vec<Real>,
    /// Per collider (by handle index): its extent, the pose it was taken at and the step it was
    /// taken in ([`Self::step`]), for the colliders of the pairs the narrow phase holds at the
    /// step's start: a collider beside many others is described once a step, not once a pair,
    /// and one beside none (the arms in free space) not at all.
    extents: Vec<(u64, Option<(Pose, Extent)>)>,
    /// The steps [`Self::prepare`] has seen.
    step: u64,
}

impl LoadPathContacts {
    /// The hook for the bodies and colliders as they are now (a collider added later counts as
    /// a point at its body's centre of mass until [`Self::new`] runs again).
    pub fn new(
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
        floor: Real,
        prediction: Real,
    ) -> Self {
        let mut radius: Vec<Real> = Vec::new();
        let mut slots = 0;
        for (h, c) in colliders.iter() {
            slots = slots.max(h.0.into_raw_parts().0 as usize + 1);
            let Some(parent) = c.parent() else { continue };
            let i = parent.0.into_raw_parts().0 as usize;
            if radius.len() <= i {
                radius.resize(i + 1, 0.0);
            }
            let sphere = c.shape().compute_bounding_sphere(c.position());
            let com = bodies[parent].center_of_mass();
            radius[i] = radius[i].max((sphere.center - com).length() + sphere.radius);
        }
        Self {
            floor,
            prediction,
            dt: 0.0,
            speed: vec![0.0; radius.len()],
            radius,
            extents: vec![(0, None); slots],
            step: 0,
        }
    }

    /// Takes the bodies' velocities at the start of a step of `dt` seconds, and the extents of
    /// the colliders of `pairs` (the narrow phase's pairs, the last step's broad phase's).
    pub fn prepare(
        &mut self,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
        pairs: impl Iterator<Item = (ColliderHandle, ColliderHandle)>,
        dt: Real,
    ) {
        self.dt = dt;
        for (h, rb) in bodies.iter() {
            let i = h.0.into_raw_parts().0 as usize;
            if let (Some(s), Some(r)) = (self.speed.get_mut(i), self.radius.get(i)) {
                *s = rb.linvel().length() + rb.angvel().length() * r;
            }
        }
        self.step += 1;
        for (h1, h2) in pairs {
            for h in [h1, h2] {
                let Some(slot) = self.extents.get_mut(h.0.into_raw_parts().0 as usize) else {
                    continue;
                };
                if slot.0 != self.step {
                    let c = &colliders[h];
                    let pose = *c.position();
                    *slot = (self.step, Extent::of(c.shape(), &pose).map(|e| (pose, e)));
                }
            }
        }
    }

    /// A collider's extent: the one [`Self::prepare`] took if it took one this step and the
    /// collider has not moved since, else taken now (a pair new in this step).
    fn extent(&self, handle: ColliderHandle, collider: &Collider) -> Option<Extent> {
        let cached = self.extents.get(handle.0.into_raw_parts().0 as usize);
        match cached {
            Some((step, Some((pose, e)))) if *step == self.step && pose == collider.position() => {
                Some(*e)
            }
            _ => Extent::of(collider.shape(), collider.position()),
        }
    }

    /// The settings, for the world's fingerprint.
    pub fn describe(&self) -> String {
        format!(
            "contacts kept within {} + {SAFETY}·h·|v| (prediction {}), body radii {:?}",
            self.floor, self.prediction, self.radius
        )
    }

    /// How far apart a contact may be and still be kept, the bodies closing at up to `speed`.
    fn reach(&self, speed: Real) -> Real {
        self.floor + SAFETY * self.dt * speed
    }

    /// An upper bound of the relative speed of any two points of two bodies' colliders.
    fn pair_speed(&self, b1: Option<RigidBodyHandle>, b2: Option<RigidBodyHandle>) -> Real {
        let s = |b: Option<RigidBodyHandle>| {
            b.and_then(|h| self.speed.get(h.0.into_raw_parts().0 as usize))
                .copied()
                .unwrap_or(Real::INFINITY)
        };
        s(b1) + s(b2)
    }
}

/// A convex shape's extent along a unit direction, for the pair filter's separating axes.
#[derive(Clone, Copy, Debug)]
enum Extent {
    /// A ball, a cylinder, a rounded cylinder or a capsule: an axis segment (centre, unit axis, half length), a
    /// radius swept around it (0 for the capsule) and a ball on top.
    Swept {
        centre: Vector,
        axis: Vector,
        half: Real,
        radius: Real,
        ball: Real,
    },
    /// A box: centre, unit axes and half extents.
    Box {
        centre: Vector,
        axes: [Vector; 3],
        half: Vector,
    },
}

impl Extent {
    fn of(shape: &dyn Shape, pose: &Pose) -> Option<Self> {
        let swept = |axis, half, radius, ball| Extent::Swept {
            centre: pose.translation,
            axis,
            half,
            radius,
            ball,
        };
        // One virtual call for the type; each arm's cast is then a check.
        Some(match shape.shape_type() {
            ShapeType::Cuboid => {
                let r = pose.rotation;
                Extent::Box {
                    centre: pose.translation,
                    axes: [r * Vector::X, r * Vector::Y, r * Vector::Z],
                    half: shape.as_cuboid()?.half_extents,
                }
            }
            ShapeType::RoundCuboid => {
                // The cuboid the rounded one is inscribed in: a bound, as the gaps must be.
                let rc = shape.as_round_cuboid()?;
                let r = pose.rotation;
                Extent::Box {
                    centre: pose.translation,
                    axes: [r * Vector::X, r * Vector::Y, r * Vector::Z],
                    half: rc.inner_shape.half_extents + Vector::splat(rc.border_radius),
                }
            }
            ShapeType::RoundCylinder => {
                let rc = shape.as_round_cylinder()?;
                let c = &rc.inner_shape;
                swept(
                    pose.rotation * Vector::Y,
                    c.half_height,
                    c.radius,
                    rc.border_radius,
                )
            }
            ShapeType::Cylinder => {
                let c = shape.as_cylinder()?;
                swept(pose.rotation * Vector::Y, c.half_height, c.radius, 0.0)
            }
            ShapeType::Ball => swept(Vector::Z, 0.0, 0.0, shape.as_ball()?.radius),
            ShapeType::Capsule => {
                let c = shape.as_capsule()?;
                let (a, b) = (
                    pose.transform_point(c.segment.a),
                    pose.transform_point(c.segment.b),
                );
                Extent::Swept {
                    centre: 0.5 * (a + b),
                    axis: (b - a).normalize_or_zero(),
                    half: 0.5 * (b - a).length(),
                    radius: 0.0,
                    ball: c.radius,
                }
            }
            _ => return None,
        })
    }

    fn centre(&self) -> Vector {
        match self {
            Extent::Swept { centre, .. } | Extent::Box { centre, .. } => *centre,
        }
    }

    /// Half the width of the shape's projection on the unit direction `d`.
    fn half_width(&self, d: Vector) -> Real {
        match self {
            Extent::Swept {
                axis,
                half,
                radius,
                ball,
                ..
            } => {
                let along = d.dot(*axis);
                half * along.abs() + radius * (1.0 - along * along).max(0.0).sqrt() + ball
            }
            Extent::Box { axes, half, .. } => {
                half.x * d.dot(axes[0]).abs()
                    + half.y * d.dot(axes[1]).abs()
                    + half.z * d.dot(axes[2]).abs()
            }
        }
    }

    /// The directions worth testing against another shape: a box's face normals; a swept
    /// shape's axis.
    fn axes(&self) -> ([Vector; 3], usize) {
        match self {
            Extent::Box { axes, .. } => (*axes, 3),
            Extent::Swept { axis, .. } => ([*axis, Vector::ZERO, Vector::ZERO], 1),
        }
    }

    /// A radius about [`Self::centre`] that holds the whole shape.
    fn bounding_radius(&self) -> Real {
        match self {
            Extent::Swept {
                half, radius, ball, ..
            } => (half * half + radius * radius).sqrt() + ball,
            Extent::Box { half, .. } => half.length(),
        }
    }
}

/// Whether two convex shapes are more than `limit` apart: first by their bounding spheres, then
/// by separating axes, the gap between their projections on a few candidate directions (each
/// one's face normals and axis, and those normals made perpendicular to a swept shape's axis,
/// the direction its side faces) being a lower bound of their distance; these make it tight
/// for a cylinder beside a box.
fn separated(a: &Extent, b: &Extent, limit: Real) -> bool {
    let offset = b.centre() - a.centre();
    if offset.length() - a.bounding_radius() - b.bounding_radius() > limit {
        return true;
    }
    let gap = |d: Vector| offset.dot(d).abs() - a.half_width(d) - b.half_width(d);
    for (shape, other) in [(a, b), (b, a)] {
        let (axes, n) = shape.axes();
        for d in &axes[..n] {
            if gap(*d) > limit {
                return true;
            }
            if let Extent::Swept { axis, .. } = other {
                let side = *d - *axis * d.dot(*axis);
                let len = side.length();
                if len > 1e-3 && gap(side / len) > limit {
                    return true;
                }
            }
        }
    }
    false
}

impl PhysicsHooks for LoadPathContacts {
    /// Skips the narrow phase of a pair whose shapes are farther apart than
    /// [`Self::modify_solver_contacts`] would keep any of their contacts at the bodies' largest
    /// relative speed. Pairs of other shapes than boxes, balls, cylinders and capsules pass.
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        let limit = self.reach(self.pair_speed(context.rigid_body1, context.rigid_body2));
        if limit >= self.prediction {
            return Some(SolverFlags::default());
        }
        let (h1, h2) = (context.collider1, context.collider2);
        let (Some(a), Some(b)) = (
            self.extent(h1, &context.colliders[h1]),
            self.extent(h2, &context.colliders[h2]),
        ) else {
            return Some(SolverFlags::default());
        };
        (!separated(&a, &b, limit)).then(SolverFlags::default)
    }

    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let (b1, b2) = (context.rigid_body1, context.rigid_body2);
        let bodies = context.bodies;
        let Some(manifold) = context.rigid_mut() else {
            return;
        };
        manifold.solver_contacts.retain(|c| {
            if c.dist <= self.floor {
                return true;
            }
            let p = 0.5 * (c.anchor1 + c.anchor2);
            let v = |b: Option<RigidBodyHandle>| {
                b.map(|h| bodies[h].velocity_at_point(p))
                    .unwrap_or_default()
            };
            c.dist <= self.reach((v(b2) - v(b1)).length())
        });
    }
}

#[cfg(test)]
mod tests {
    use crate::physics::contacts::{Extent, Pose, Real, Vector, separated};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rapier3d::math::Rotation;
    use rapier3d::parry::query;
    use rapier3d::parry::shape::{Ball, Capsule, Cuboid, Cylinder, SharedShape};

    fn random_pose(rng: &mut ChaCha8Rng, spread: Real) -> Pose {
        let mut v = || {
            Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
        };
        let t = v() * spread;
        let axis = v();
        Pose::from_parts(t, Rotation::from_scaled_axis(axis * 3.0))
    }

    fn random_shape(rng: &mut ChaCha8Rng) -> SharedShape {
        let kind = rng.random_range(0..5);
        let mut r = || rng.random_range(0.05..2.0);
        match kind {
            0 => SharedShape::new(Cuboid::new(Vector::new(r(), r(), r()))),
            1 => SharedShape::new(Ball::new(r())),
            2 => SharedShape::new(Cylinder::new(r(), r())),
            3 => SharedShape::new(Capsule::new_y(r(), r())),
            _ => SharedShape::round_cylinder(r(), r(), 0.1 * r()),
        }
    }

    /// The separating-axis test never calls two shapes apart that are within `limit` of each
    /// other (parry's exact distance): pruning a pair it calls separated loses no contact.
    #[test]
    fn separated_pairs_are_farther_apart_than_the_limit() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut culled, mut kept_far) = (0, 0);
        for _ in 0..20_000 {
            let (s1, s2) = (random_shape(&mut rng), random_shape(&mut rng));
            let (p1, p2) = (random_pose(&mut rng, 3.0), random_pose(&mut rng, 3.0));
            let limit = rng.random_range(0.0..0.5);
            let (a, b) = (
                Extent::of(&*s1, &p1).unwrap(),
                Extent::of(&*s2, &p2).unwrap(),
            );
            let d = query::distance(&p1, &*s1, &p2, &*s2).unwrap().distance;
            if separated(&a, &b, limit) {
                culled += 1;
                assert!(
                    d > limit - 1e-4,
                    "{s1:?} at {p1:?} and {s2:?} at {p2:?}: distance {d} ≤ limit {limit}"
                );
            } else if d > limit + 0.5 {
                kept_far += 1;
            }
        }
        // The bound is useful, not only sound: most far pairs are culled.
        assert!(culled > 5_000, "culled {culled}");
        assert!(
            kept_far < culled / 5,
            "kept {kept_far} pairs more than 0.5 beyond the limit"
        );
    }

    /// A cylinder beside a box, the hole's case, is culled at its true gap to within 1 %.
    #[test]
    fn a_cylinder_beside_a_wall_is_culled_at_its_gap() {
        let wall = SharedShape::new(Cuboid::new(Vector::new(1.0, 3.0, 10.0)));
        let peg = SharedShape::round_cylinder(20.0, 4.8, 0.2);
        let y_to_z = Rotation::from_scaled_axis(Vector::X * std::f32::consts::FRAC_PI_2);
        let wall_pose = Pose::from_parts(Vector::new(6.0, 0.0, 0.0), Rotation::IDENTITY);
        // The peg's side 0.3 from the wall's inner face (x = 5).
        let peg_pose = Pose::from_parts(Vector::new(-0.3, 0.0, 0.0), y_to_z);
        let (a, b) = (
            Extent::of(&*peg, &peg_pose).unwrap(),
            Extent::of(&*wall, &wall_pose).unwrap(),
        );
        assert!(separated(&a, &b, 0.297));
        assert!(!separated(&a, &b, 0.303));
    }
}
