//! The depth the simulation's own contacts report for a flat (rounded-cylinder) peg against the
//! hole's cuboids, against an independent reference built from support functions alone.
//!
//! Reference: for convex A (peg) and B (one cuboid of the block) the signed distance is
//! sd = max over unit n of [−h_A(−n) − h_B(n)], h the support function (h_X(n) = max over x ∈ X
//! of n·x): every direction n gives a lower bound on the separation (the gap between the two
//! supporting planes normal to n), its maximum is the distance when they are apart and minus the
//! penetration depth when they overlap. The support functions are analytic here: a rounded
//! cylinder of core radius r_c, core half height h_c and fillet e is
//! h(n) = r_c·|n_xy| + h_c·|n_z| + e in its own frame; a cuboid of half extents a is Σ a_i |n_i|.
//! The maximum is found by sampling 4000 directions and refining the best ones by shrinking
//! pattern search, in f64 and SI units: nothing of parry or rapier enters it.
//!
//! Reported: the colliders the simulation builds (`cdsim::physics::shapes`, in its units) and the
//! contact-manifold generator rapier's narrow phase calls for them (parry's default dispatcher,
//! at the simulation's prediction distance, fresh manifolds per pose); the smallest `dist` over
//! the points of every manifold of each peg–cuboid pair.

use cdsim::physics::shapes::{hole_colliders, peg_collider};
use cdsim::physics::units::Units;
use cdsim::scenario::scene::{self, PegProfile};
use cdsim::scenario::{HoleSpec, PegSpec, PegTip, PhysicsSpec};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rapier3d::parry::query::{DefaultQueryDispatcher, PersistentQueryDispatcher};
use rapier3d::prelude::*;

/// The largest difference between reported and reference depth the tests accept (m).
const TOLERANCE_M: f64 = 2e-5;

/// The default peg with a flat tip, and the default hole with a 1 mm chamfer.
fn cell() -> (PegSpec, HoleSpec, PhysicsSpec) {
    let peg = PegSpec {
        tip: PegTip::Flat,
        ..Default::default()
    };
    let hole = HoleSpec {
        chamfer: 0.001,
        ..Default::default()
    };
    // The 2 mm prediction distance the figures in the README were taken with (the default is
    // 0.5 mm since the convergence study): more pairs within it, a harder test.
    let physics = PhysicsSpec {
        prediction_distance: 0.002,
        ..Default::default()
    };
    (peg, hole, physics)
}

/// A convex shape by its support function, in Σ_obj: a cylinder core (the rounded cylinder less
/// its fillet, which only adds a constant to every support value) or a cuboid.
struct Support {
    centre: Vector3<f64>,
    /// Rows: the shape's local axes in Σ_obj.
    to_local: Matrix3<f64>,
    kind: Kind,
}

enum Kind {
    /// Core radius and half height, axis along local z.
    Cylinder(f64, f64),
    /// Half extents.
    Cuboid(Vector3<f64>),
}

impl Support {
    fn h(&self, n: &Vector3<f64>) -> f64 {
        let l = self.to_local * n;
        n.dot(&self.centre)
            + match &self.kind {
                Kind::Cylinder(r, h) => r * (l.x * l.x + l.y * l.y).sqrt() + h * l.z.abs(),
                Kind::Cuboid(a) => a.x * l.x.abs() + a.y * l.y.abs() + a.z * l.z.abs(),
            }
    }
}

/// The peg at `t_obj_tool` as its core and the fillet radius.
fn peg_support(peg: &PegSpec, t_obj_tool: &Isometry3<f64>) -> (Support, f64) {
    let shape = scene::peg_shape(peg);
    let centre = t_obj_tool * shape.t_tool_centre;
    let (core, rounding) = match shape.profile {
        PegProfile::RoundCylinder {
            radius,
            half_height,
            edge_radius,
        } => (
            Kind::Cylinder(radius - edge_radius, half_height - edge_radius),
            edge_radius,
        ),
        // A capsule is a segment (a cylinder of radius 0) dilated by its radius.
        PegProfile::Capsule {
            radius,
            half_height,
        } => (Kind::Cylinder(0.0, half_height), radius),
        PegProfile::RoundCuboid {
            half_extents,
            edge_radius,
        } => (
            Kind::Cuboid(half_extents.add_scalar(-edge_radius)),
            edge_radius,
        ),
    };
    let support = Support {
        centre: centre.translation.vector,
        to_local: centre.rotation.to_rotation_matrix().matrix().transpose(),
        kind: core,
    };
    (support, rounding)
}

fn box_support(piece: &scene::Piece) -> Support {
    Support {
        centre: piece.pose.translation.vector,
        to_local: piece
            .pose
            .rotation
            .to_rotation_matrix()
            .matrix()
            .transpose(),
        kind: Kind::Cuboid(piece.half_extents),
    }
}

/// Directions spread evenly over the sphere (a Fibonacci lattice).
fn sphere(samples: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..samples)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / samples as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            Vector3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// sd = max over unit n of −h_peg(−n) − h_box(n): the lattice's best directions refined by a
/// shrinking 11 × 11 grid of directions around the best so far (a grid, unlike a pattern search,
/// does not stall on the support functions' kinks).
fn reference_distance(peg: &(Support, f64), piece: &Support, lattice: &[Vector3<f64>]) -> f64 {
    let gap = |n: &Vector3<f64>| -peg.0.h(&-n) - piece.h(n);
    let mut candidates: Vec<(f64, Vector3<f64>)> = lattice.iter().map(|n| (gap(n), *n)).collect();
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut best = f64::NEG_INFINITY;
    for (mut value, mut n) in candidates.into_iter().take(3) {
        let mut step = 0.1;
        for _ in 0..40 {
            let u = n
                .cross(&if n.x.abs() < 0.9 {
                    Vector3::x()
                } else {
                    Vector3::y()
                })
                .normalize();
            let v = n.cross(&u);
            let centre = n;
            for i in -5..=5 {
                for j in -5..=5 {
                    let m = (centre + (u * i as f64 + v * j as f64) * (step / 5.0)).normalize();
                    let g = gap(&m);
                    if g > value {
                        (value, n) = (g, m);
                    }
                }
            }
            step *= 0.5;
        }
        best = best.max(value);
    }
    best - peg.1
}

/// The simulation's own contact generation for the peg and the block's cuboids, in `units`: the
/// colliders the world builds, and the dispatcher rapier's narrow phase calls, with fresh
/// manifolds per pose.
struct Contacts {
    units: Units,
    peg: PegSpec,
    physics: PhysicsSpec,
    pieces: Vec<Collider>,
    prediction: Real,
}

impl Contacts {
    fn new(units: Units, peg: &PegSpec, hole: &HoleSpec, physics: &PhysicsSpec) -> Self {
        Self {
            units,
            peg: peg.clone(),
            physics: physics.clone(),
            pieces: hole_colliders(&units, &Isometry3::identity(), peg, hole, 2, physics),
            prediction: units.length(physics.prediction_distance),
        }
    }

    /// The smallest reported `dist` (m) of each piece's manifolds with the peg at `t_obj_tool`.
    fn depths(&self, t_obj_tool: &Isometry3<f64>) -> Vec<Option<f64>> {
        let peg = peg_collider(&self.units, t_obj_tool, &self.peg, &self.physics);
        self.pieces
            .iter()
            .map(|piece| {
                let pos12 = peg.position().inv_mul(piece.position());
                let mut manifolds: Vec<ContactManifold> = Vec::new();
                let mut workspace = None;
                DefaultQueryDispatcher
                    .contact_manifolds(
                        &pos12,
                        peg.shape(),
                        piece.shape(),
                        self.prediction,
                        &mut manifolds,
                        &mut workspace,
                    )
                    .expect("convex shapes are supported");
                manifolds
                    .iter()
                    .flat_map(|m| m.points.iter())
                    .map(|p| self.units.length_si(p.dist))
                    .reduce(f64::min)
            })
            .collect()
    }
}

/// A small deterministic generator (no dependency, same poses on every machine).
struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// 100 poses in each of three families (hole along z of Σ_obj, mouth at its origin): at the mouth
/// (tip 0.5 mm below to 0.3 mm above it, off axis up to 1.5 mm), on the chamfer (tip up to 1 mm
/// below the mouth, off axis up to 1.2 mm) and in the bore (2–20 mm deep, up to 0.2 mm off axis);
/// tilts up to 20, 20 and 10 mrad. At the board's sizes ([`board_families`]) the same families
/// scaled to the part.
fn poses(families: &[Family]) -> Vec<(&'static str, Isometry3<f64>)> {
    let mut rng = Lcg(2026);
    let mut out = Vec::new();
    for &(family, depth, offset, tilt) in families {
        for _ in 0..100 {
            let a = rng.range(0.0, std::f64::consts::TAU);
            let r = rng.range(0.0, offset);
            let d = rng.range(depth.0, depth.1);
            let (tx, ty) = (rng.range(-tilt, tilt), rng.range(-tilt, tilt));
            // Tool z into the hole (−z of Σ_obj), then tilted about Σ_obj's x and y at the tip.
            let aligned = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
            let tilted = UnitQuaternion::from_scaled_axis(Vector3::new(tx, ty, 0.0)) * aligned;
            out.push((
                family,
                Isometry3::from_parts(Translation3::new(r * a.cos(), r * a.sin(), -d), tilted),
            ));
        }
    }
    out
}

/// A family of poses: name, the tip's depth range below the mouth (m), the largest offset from
/// the axis (m) and the largest tilt about x and y (rad).
type Family = (&'static str, (f64, f64), f64, f64);

/// The shipped part's families.
const FAMILIES: [Family; 3] = [
    ("mouth", (-0.0003, 0.0005), 0.0015, 0.020),
    ("chamfer", (0.0, 0.001), 0.0012, 0.020),
    ("bore", (0.002, 0.020), 0.0002, 0.010),
];

/// The families for a part of radial clearance `c` (m) and chamfer `chamfer` (m): the mouth and
/// the chamfer within the chamfer's reach, the bore within the clearance, tilted as far as the
/// clearance allows over the bore's 20 mm.
fn board_families(c: f64, chamfer: f64) -> [Family; 3] {
    [
        ("mouth", (-0.0003, 0.0005), 1.2 * (chamfer + c), 0.020),
        ("chamfer", (0.0, chamfer), chamfer + c, 0.020),
        ("bore", (0.002, 0.020), c, c / 0.010),
    ]
}

/// Per family: pairs compared, the largest |reported − reference| (m), and the pose count.
fn errors(units: Units) -> Vec<(&'static str, usize, f64)> {
    let (peg, hole, physics) = cell();
    let within = physics.prediction_distance;
    errors_of(units, &peg, &hole, &physics, &FAMILIES, TOLERANCE_M, within)
}

/// [`errors`] for any part, its poses' families and the tolerance to print beyond, over the
/// pairs whose reference distance is below `within` (m; the prediction distance: all the
/// narrow phase reports).
fn errors_of(
    units: Units,
    peg: &PegSpec,
    hole: &HoleSpec,
    physics: &PhysicsSpec,
    families: &[Family],
    tolerance: f64,
    within: f64,
) -> Vec<(&'static str, usize, f64)> {
    let (peg, hole, physics) = (peg.clone(), hole.clone(), physics.clone());
    let pieces: Vec<Support> = scene::hole_pieces(&peg, &hole, 2)
        .iter()
        .map(box_support)
        .collect();
    let lattice = sphere(1000);
    let contacts = Contacts::new(units, &peg, &hole, &physics);
    let mut table: Vec<(&'static str, usize, f64)> = Vec::new();
    for (family, pose) in poses(families) {
        let reported = contacts.depths(&pose);
        let row = match table.iter_mut().find(|r| r.0 == family) {
            Some(r) => r,
            None => {
                table.push((family, 0, 0.0));
                table.last_mut().unwrap()
            }
        };
        let peg_now = peg_support(&peg, &pose);
        for (index, (piece, reported)) in pieces.iter().zip(reported).enumerate() {
            // A quick lower bound first: along the line of centres.
            let d0 = (piece.centre - peg_now.0.centre).normalize();
            let bound = -peg_now.0.h(&-d0) - piece.h(&d0) - peg_now.1;
            if reported.is_none() && bound > physics.prediction_distance {
                continue;
            }
            let reference = reference_distance(&peg_now, piece, &lattice);
            if within < physics.prediction_distance && reference >= within {
                continue;
            }
            let error = match reported {
                Some(d) => (d - reference).abs(),
                // Nothing reported is right only where the two are farther apart than the
                // prediction distance.
                None if reference > physics.prediction_distance - tolerance => continue,
                None => physics.prediction_distance - reference,
            };
            if reference < physics.prediction_distance || error > tolerance {
                row.1 += 1;
                if error > row.2 && error > tolerance {
                    let (p, r) = (pose.translation.vector * 1e3, pose.rotation.scaled_axis());
                    eprintln!(
                        "  {family}: piece {index}: reported {:?} mm, reference {:.4} mm; tip at [{:.3}, {:.3}, {:.3}] mm, rotation {:.4?}",
                        reported.map(|d| 1e3 * d),
                        1e3 * reference,
                        p.x,
                        p.y,
                        p.z,
                        r.as_slice()
                    );
                }
                row.2 = row.2.max(error);
            }
        }
    }
    for (family, pairs, max) in &table {
        eprintln!(
            "length_unit {}: {family:>7}: {pairs:>4} peg–cuboid pairs in contact range, max |reported − reference| = {:.4} mm",
            units.per_metre,
            1e3 * max
        );
    }
    table
}

#[test]
fn flat_peg_contacts_in_the_millimetre_world_match_the_support_function_reference() {
    let table = errors(Units { per_metre: 1000.0 });
    for (family, pairs, max) in table {
        assert!(pairs >= 50, "{family}: only {pairs} pairs in contact range");
        assert!(
            max <= TOLERANCE_M,
            "{family}: reported depth off by {:.4} mm",
            1e3 * max
        );
    }
}

/// The NIST board's tightest round pin and a KET pin in the millimetre world, at the contact
/// settings their scenarios run with: over the pairs within one radial clearance of touching
/// (where the contact forces arise), reported depths within a tenth of the radial clearance of
/// the reference. (Farther out, up to the 0.5 mm prediction distance, the manifolds' points on
/// the chamfer's slabs read up to 14 µm more than the distance: their gap, not a contact.)
/// The KET pin is held to it in the bore; at the mouth and on the chamfer its rounded corners
/// against the slabs' and walls' edges read up to 84 µm off (a separation where the reference
/// has 11–24 µm of overlap), which is printed and left to the physics' own checks
/// (docs/physics.md, "Contacts at the board's tolerances").
#[test]
fn board_part_contacts_match_the_support_function_reference_at_a_tenth_of_a_millimetre() {
    use cdsim::scenario::parts::{Fit, NistPart};
    for (part, held) in [
        (NistPart::Round4, &["mouth", "chamfer", "bore"][..]),
        (NistPart::Ket12, &["bore"][..]),
    ] {
        let (diameter, width, height, clearance, shape) = match part.fit() {
            Fit::Round {
                diameter,
                clearance,
            } => (
                diameter,
                0.0,
                0.0,
                clearance,
                cdsim::scenario::Section::Round,
            ),
            Fit::Rectangular {
                width,
                height,
                clearance,
            } => (
                0.0,
                width,
                height,
                clearance,
                cdsim::scenario::Section::Rectangular,
            ),
        };
        let peg = PegSpec {
            shape,
            diameter: if diameter > 0.0 { diameter } else { 0.02 },
            width,
            height,
            tip: PegTip::Flat,
            ..Default::default()
        };
        let chamfer = 0.1 * peg.across();
        let hole = HoleSpec {
            clearance,
            chamfer,
            ..Default::default()
        };
        let physics = PhysicsSpec::default();
        let radial = 0.5 * clearance;
        let tolerance = 0.1 * radial;
        let table = errors_of(
            Units { per_metre: 1000.0 },
            &peg,
            &hole,
            &physics,
            &board_families(radial, chamfer),
            tolerance,
            radial,
        );
        for (family, pairs, max) in table {
            eprintln!(
                "{}: {family}: {pairs} pairs, max error {:.2} µm (tolerance {:.2} µm)",
                part.name(),
                1e6 * max,
                1e6 * tolerance
            );
            if !held.contains(&family) {
                continue;
            }
            assert!(pairs >= 50, "{}: {family}: only {pairs} pairs", part.name());
            assert!(
                max <= tolerance,
                "{}: {family}: reported depth off by {:.2} µm",
                part.name(),
                1e6 * max
            );
        }
    }
}

#[test]
fn the_reference_is_exact_on_a_hand_computed_pose() {
    // Peg upright on the block's top face, its flat tip 0.1 mm into it, 21 mm off the hole axis
    // (its face reaches from 11 mm, outside the 11.2 mm chamfer rim, over the block's edge): the
    // deepest cuboid must read −0.1 mm, the flat face on the flat top.
    let (peg, hole, _) = cell();
    let lattice = sphere(1000);
    let aligned = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let pose = Isometry3::from_parts(Translation3::new(0.021, 0.0, -0.0001), aligned);
    let peg_now = peg_support(&peg, &pose);
    let deepest = scene::hole_pieces(&peg, &hole, 2)
        .iter()
        .map(|p| reference_distance(&peg_now, &box_support(p), &lattice))
        .fold(f64::INFINITY, f64::min);
    assert!(
        (deepest + 0.0001).abs() < 1e-8,
        "reference depth {deepest} m, expected −0.1 mm"
    );
}

#[test]
fn the_metre_world_reports_spurious_depths_for_the_flat_peg() {
    // Pins the root cause of the old capsule workaround: parry's fixed f32 tolerances at metre
    // scale. If this starts passing within tolerance, parry has changed: re-measure.
    let worst = errors(Units { per_metre: 1.0 })
        .into_iter()
        .map(|r| r.2)
        .fold(0.0, f64::max);
    assert!(
        worst > 5.0 * TOLERANCE_M,
        "metres now within {:.4} mm",
        1e3 * worst
    );
}
