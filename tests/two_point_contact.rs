//! Two-point contact, jamming and wedging of the simulated peg against Whitney's quasi-static
//! theory (D. E. Whitney, "Quasi-static assembly of compliantly supported rigid parts", ASME J.
//! Dyn. Sys. Meas. Control 104, 1982), in the cell: the arm holds the peg compliantly, as in
//! Whitney's setting, and the load it applies at the tip is what the F/T sensor reads (at rest or
//! sliding slowly the arm applies minus the contacts' wrench; the sensor's moment is moved from
//! the peg's base to the tip).
//!
//! # Jamming (derived here in the rig's frame, small tilt)
//!
//! The hole (radius R) runs along −z from its mouth at z = 0; the peg (radius r, diameter d) is
//! tilted in the x–z plane with its tip corner A on the wall at x = +R and its side on the mouth
//! edge B at x = −R, B a length l up the peg from the tip (the insertion depth of two-point
//! contact: d cos θ + l sin θ = D). Applied at the tip centre O: a lateral force F_x (towards A),
//! an axial push F_z (−z) and a moment M about O that presses the peg's side onto B. The walls
//! push back with normals N₁ (at A, −x) and N₂ (at B, +x) and, while the peg slides in, friction
//! μN₁, μN₂ along +z. With A and B at (x_A, z_A), (x_B, z_B) from O (sharp corners: (r, 0) and
//! (−r, l)):
//!
//! * x: F_x − N₁ + N₂ = 0, so N₁ = F_x + N₂;
//! * moment about O: M + (μx_A + z_A)N₁ + (μx_B − z_B)N₂ = 0, so
//!   N₂ = (M + (μx_A + z_A)F_x) / (z_B − z_A − μ(x_A + x_B)) — sharp corners: (M + μrF_x)/l;
//! * z: the push overcomes friction, and the peg slides in, only if F_z > μ(N₁ + N₂).
//!
//! So it jams when μ(F_x + 2N₂) ≥ F_z. With ε = F_x/F_z, m = M/(rF_z) and λ = l/(μd) (sharp
//! corners) this is m ≥ λ − (1 + λ)με: Whitney's two-point line of the jamming diagram, which
//! passes through the one-point corner (ε, m) = (1/μ, −1) with slope −(1 + λ)μ. While the peg
//! slides in two-point contact, friction is saturated at both points and the load lies *on* the
//! line; a load beyond it is held (jammed); a load short of it cannot last quasi-statically (the
//! peg would accelerate), so a slow insertion shows points on the line and beyond it. Here ε is
//! taken towards A (the lateral force's magnitude), the side that favours jamming, and l is the
//! tip's depth (the fillet moves A up by 0.85 mm: the line is the sharp-corner one).
//!
//! # Wedging
//!
//! Whitney's wedging condition: in two-point contact at l < μd the line AB lies inside both
//! friction cones (its angle to the wall normals, atan(l/d), is below atan μ), so the two contact
//! forces can balance each other along AB whatever the applied push: once squeezed, the peg holds
//! without the moment that jamming needs. At l > μd they cannot: a stalled peg there always
//! carries a load on or beyond the line.

use cdsim::Scenario;
use cdsim::interface::observer::Tick;
use cdsim::interface::observer::TickOutput;
use cdsim::interface::plant::Sample;
use cdsim::scenario::PegTip;
use cdsim_controller::controller::Mode;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

const H: f64 = 1.0 / 4000.0;

/// hole_z's peg (flat tip) and block, with a sharp mouth, friction `mu` and diametral clearance
/// `clearance`.
fn scenario(mu: f64, clearance: f64) -> Scenario {
    scenario_in("hole_z", mu, Some(clearance))
}

/// [`scenario`] on the shipped scenario `base` (hole along z), its own clearance for `None`.
fn scenario_in(base: &str, mu: f64, clearance: Option<f64>) -> Scenario {
    let mut edits = vec![
        ("peg.tip", cdsim_suite::value(PegTip::Flat)),
        ("hole.chamfer", 0.0.into()),
        ("physics.friction", mu.into()),
    ];
    if let Some(c) = clearance {
        edits.push(("hole.clearance", c.into()));
    }
    cdsim_suite::edit(&cdsim_suite::load(base), &edits)
}

/// One tick in two-point contact: the load's m, Whitney's line at the tip's depth, and whether
/// the peg advanced.
#[derive(Clone, Copy, Debug)]
struct TwoPoint {
    m: f64,
    line: f64,
    sliding: bool,
}

/// Whether a run ended jammed, and its two-point ticks.
struct Insertion {
    jammed: bool,
    wedged: bool,
    jam_depth: Option<f64>,
    ticks: Vec<TwoPoint>,
}

/// The cell's insertion with the peg started `tilt` off the hole axis (no offset, no hole error,
/// sharp mouth, fixed stiffness, friction `mu`, diametral `clearance`); the theory's friction is
/// `mu_theory` (`mu` but for the test that the check can fail).
fn insert(mu: f64, mu_theory: f64, tilt: f64, clearance: f64) -> Insertion {
    insert_in(&scenario(mu, clearance), mu_theory, tilt)
}

/// [`insert`] in the cell `base`: tilted `tilt` about y, so in the x–z plane, where the peg is
/// `d` across (a round peg's diameter, a rectangular one's width).
fn insert_in(base: &Scenario, mu_theory: f64, tilt: f64) -> Insertion {
    use cdsim_suite::array;
    let s = cdsim_suite::edit(
        base,
        &[
            ("task.hole_position_error", array(&[0.0; 2])),
            ("task.misalignment_offset", array(&[0.0; 2])),
            ("task.misalignment_tilt", array(&[0.0, tilt])),
        ],
    );
    let (d, length) = (2.0 * s.spec().peg.half_section()[0], s.spec().peg.length);
    let mut ticks = Vec::new();
    let mut last_depth = f64::NAN;
    let mut observe = |tick: &Tick, _: &TickOutput, sample: &Sample| -> cdsim::Result<()> {
        let advance = tick.tip.depth - last_depth;
        last_depth = tick.tip.depth;
        let c = sample.contact.as_ref().unwrap();
        let obj_world = sample.t_world_obj.inverse();
        // Contact below 2 mm (A, the tip on the wall) and at the mouth (B).
        let (mut a, mut b) = (0.0, 0.0);
        for p in &c.points {
            if (obj_world * Point3::from(p.point)).z < -0.002 {
                a += p.force.norm();
            } else {
                b += p.force.norm();
            }
        }
        if a > 0.5 && b > 0.5 && tick.tip.depth > 0.003 {
            // The sensor frame has the axes of Σ_T, z along the peg to the tip, `length` behind it.
            let w = &c.wrench;
            let tau_tip = w.torque - Vector3::new(0.0, 0.0, length).cross(&w.force);
            let f_z = w.force.z.abs();
            let eps = w.force.xy().norm() / f_z;
            let lambda = tick.tip.depth / (mu_theory * d);
            ticks.push(TwoPoint {
                m: tau_tip.xy().norm() / (0.5 * d * f_z),
                line: lambda - (1.0 + lambda) * mu_theory * eps,
                // Faster than 2 mm/s.
                sliding: advance > 2e-6,
            });
        }
        Ok(())
    };
    let summary = cdsim_suite::run_physics(&s, Mode::Fixed, &mut observe);
    let p = summary.physics.unwrap();
    Insertion {
        jammed: p.jammed,
        wedged: p.wedged,
        jam_depth: p.jam_depth_m,
        ticks,
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// m / line over the sliding and the stalled two-point ticks.
fn ratios(ins: &Insertion) -> (Vec<f64>, Vec<f64>) {
    let r = |sliding: bool| -> Vec<f64> {
        ins.ticks
            .iter()
            .filter(|t| t.sliding == sliding)
            .map(|t| t.m / t.line)
            .collect()
    };
    (r(true), r(false))
}

/// The checks of one tilted insertion against Whitney's line, `what` naming it in the messages:
/// it jammed, the summary's `wedged` is Whitney's condition (a jam at l < μd, the peg `d`
/// across), the sliding two-point load sits on the line, and, unwedged, the stalled load is on or
/// beyond it. Whether it wedged.
fn check_on_whitneys_line(ins: &Insertion, mu: f64, d: f64, what: &str) -> bool {
    let (sliding, stalled) = ratios(ins);
    let wedge = ins.jam_depth.is_some_and(|l| l < mu * d);
    let beyond = stalled.iter().filter(|r| **r >= 0.9).count() as f64 / stalled.len().max(1) as f64;
    eprintln!(
        "{what}: jammed {} at {:.2} mm (μd {:.1} mm), {} sliding two-point ticks, m/line median {:.3}; {} stalled, {:.1} % at ≥ 0.9 of the line",
        ins.jammed,
        1e3 * ins.jam_depth.unwrap_or(f64::NAN),
        1e3 * mu * d,
        sliding.len(),
        median(sliding.clone()),
        stalled.len(),
        100.0 * beyond
    );
    assert!(ins.jammed, "{what}: the tilted peg does not jam");
    assert_eq!(ins.wedged, wedge, "{what}: the summary's `wedged`");
    assert!(
        sliding.len() >= 10,
        "{what}: {} sliding ticks",
        sliding.len()
    );
    let on_line = median(sliding);
    assert!(
        (on_line - 1.0).abs() < 0.15,
        "{what}: sliding, the load is at {on_line:.3} of Whitney's line"
    );
    if !wedge {
        assert!(
            beyond > 0.98,
            "{what}: jammed with l > μd, only {:.1} % of the stalled ticks are on or beyond the line",
            100.0 * beyond
        );
    }
    wedge
}

#[test]
fn in_two_point_contact_the_load_sits_on_whitneys_line_while_sliding_and_beyond_it_when_jammed() {
    let mut wedges = 0;
    // μ and the tilt (which sets the moment the arm applies) over a grid at the shipped 0.4 mm
    // clearance, and the clearance ratio (0.2 and 0.8 mm) at μ 0.4, 30 mrad.
    let mut cases = Vec::new();
    for mu in [0.2, 0.4, 0.6] {
        for tilt in [0.02, 0.03, 0.05] {
            cases.push((mu, tilt, 0.0004));
        }
    }
    cases.extend([(0.4, 0.03, 0.0002), (0.4, 0.03, 0.0008)]);
    for (mu, tilt, clearance) in cases {
        let ins = insert(mu, mu, tilt, clearance);
        let what = format!("μ {mu}, tilt {tilt}, clearance {:.1} mm", 1e3 * clearance);
        wedges += usize::from(check_on_whitneys_line(&ins, mu, 0.02, &what));
    }
    // Two stall below μd: μ 0.6 at 50 mrad (8.8 mm < 12 mm) and, at μ 0.4 and 30 mrad, the 0.2 mm
    // clearance (7.7 mm < 8 mm: a tighter hole reaches two-point contact shallower at a tilt,
    // which is how the clearance ratio enters Whitney's wedging condition).
    assert_eq!(wedges, 2);
}

/// Whitney's line at the NIST board's tolerances: the Ø 3.988 mm pin at 0.112 mm diametral
/// clearance and the 12 × 8 mm KET pin (0.217 mm, tilted across its 12 mm width), both with a
/// sharp mouth on their `nist/` scenario's contact settings, at μ 0.4 and 20 mrad.
#[test]
fn at_the_boards_tolerances_the_two_point_load_sits_on_whitneys_line() {
    let mu = 0.4;
    for base in ["nist/round_4_z", "nist/ket_12_z"] {
        let s = scenario_in(base, mu, None);
        let d = 2.0 * s.spec().peg.half_section()[0];
        check_on_whitneys_line(&insert_in(&s, mu, 0.02), mu, d, base);
    }
}

#[test]
fn with_the_friction_of_the_theory_doubled_the_check_fails() {
    // The same insertion read with μ 0.4 in the theory while the model has 0.2: the sliding load
    // is then far from the line the theory draws.
    let (sliding, _) = ratios(&insert(0.2, 0.4, 0.03, 0.0004));
    let at = median(sliding);
    eprintln!("μ 0.2 read as 0.4: the sliding load at {at:.3} of the line");
    assert!((at - 1.0).abs() > 0.15, "{at}");
}

/// Why the check runs in the cell and not on the contact rig (`rig` below, the peg free
/// under a known wrench), pinned so that a fix is noticed: the scenario's peg, free in the bore
/// 20 mm deep and pushed sideways at its tip with 10 N, should come to rest in two-point contact
/// with a penetration of micrometres (as it does pushed axially onto the bottom: 2 µm at 10 N).
/// Instead it sinks into the wall, faster the lighter it is, and is thrown out of the hole when
/// friction is off; with 1, 4 or 16 solver iterations, 1 or 8 PGS iterations, 0–4 stabilisation
/// iterations, clustering on, warm start off, 30 Hz contacts, 8 segments, a chamfer, in metres,
/// as a capsule, and as a free rigid body or a multibody link alike. Contacts report their depth
/// right all along (−0.2 mm at 20 ms, −0.84 mm at 100 ms): it is the solver that does not push
/// back; the creep slows with the contacts' stiffness (about 7× at 1000 Hz) and with the peg's
/// mass. The arm-held peg of the cell (kilograms of links behind it, joint springs) holds on the
/// same walls.
#[test]
fn a_free_peg_pushed_sideways_in_the_bore_sinks_into_the_wall() {
    let s = scenario(0.4, 0.0004);
    let upright = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, -0.02),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    let mut rig = rig::ContactRig::new(&s, &upright);
    let mut deepest: f64 = 0.0;
    for _ in 0..(0.05 / H) as usize {
        rig.step(H, &Vector3::new(10.0, 0.0, 0.0), &Vector3::zeros());
        deepest = deepest.max(rig.max_penetration());
    }
    eprintln!("deepest penetration {:.3} mm", 1e3 * deepest);
    assert!(
        deepest > 2e-4,
        "the free peg now holds on the wall ({:.4} mm): enable the Whitney test",
        1e3 * deepest
    );
}

/// A contact rig: the scenario's peg as a free rigid body in its block's hole, driven by a wrench
/// applied at the tip, with the same shapes, units, friction and contact settings as the cell.
/// It isolates the contact mechanics from the arms. Built for Whitney's two-point check, it does
/// not serve it: rapier does not hold this light free body on a wall under a sustained load (it
/// sinks in; the test above pins it), so that check runs in the cell.
///
/// Frames: Σ_hole is the rig's world frame — the hole opens towards +z at its origin (the mouth)
/// and runs along −z; the block is fixed. Σ_T is the peg's tip frame as in the cell: origin at the
/// centre of the tip face, z_T pointing out of the tip (into the hole), the peg along −z_T.
mod rig {

    use nalgebra::{Isometry3, Vector3};
    use rapier3d::prelude::{
        ColliderHandle, GenericJointBuilder, JointAxesMask, PhysicsWorld, Real, RigidBodyBuilder,
        RigidBodyHandle,
    };

    use cdsim::interface::plant::ContactPoint;
    use cdsim::physics::sensor;
    use cdsim::physics::shapes::{hole_colliders, peg_collider};
    use cdsim::physics::units::Units;
    use cdsim::physics::world::empty_world;
    use cdsim::scenario::Scenario;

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
            let s = &scenario.spec();
            let units = Units {
                per_metre: s.physics.length_unit,
            };
            let mut world = empty_world(&s.physics, s.physics.contact_frequency(&s.hole), &units);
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
    }
}
