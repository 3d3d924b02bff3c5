//! Two-point contact, jamming and wedging of the simulated peg against Whitney's quasi-static
//! theory (D. E. Whitney, "Quasi-static assembly of compliantly supported rigid parts", ASME J.
//! Dyn. Sys. Meas. Control 104, 1982), on the contact rig (`cdsim::physics::rig`): the scenario's
//! flat-ended peg free in its block's hole, the wrench applied at the tip exactly known.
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
//! passes through the one-point corner (ε, m) = (1/μ, −1) with slope −(1 + λ)μ. The tests take
//! A and B where the simulation's contacts are (the tip's 0.5 mm fillet moves A up the wall).
//!
//! # Wedging
//!
//! Whitney's wedging condition: in two-point contact at l < μd the line AB lies inside both
//! friction cones (its angle to the wall normals, atan(l/d), is below atan μ), so the two contact
//! forces can balance each other along AB whatever the applied push: once squeezed, the peg holds
//! without any moment, and pushing harder does not free it. At l > μd they cannot, and a pure push
//! slides it in. Since the contacts resolve a penetration rather than store elastic energy, the
//! test squeezes the peg with a moment and then removes the moment while pushing.

use cdsim::Scenario;
use cdsim::physics::rig::ContactRig;
use cdsim::spec::PegTip;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

const H: f64 = 1.0 / 4000.0;

const WATCH: f64 = 0.2;
const RAMP: f64 = 0.1;

/// hole_z's peg (flat tip) and block, with a sharp mouth, friction `mu` and diametral clearance
/// `clearance`.
fn scenario(mu: f64, clearance: f64) -> Scenario {
    let mut s = cdsim_suite::load("hole_z");
    s.spec.peg.tip = PegTip::Flat;
    s.spec.hole.chamfer = 0.0;
    s.spec.hole.clearance = clearance;
    s.spec.physics.friction = mu;
    s
}

/// `T_hole_tip` of the peg tilted θ in the x–z plane, its tip corner `gap` short of the +x wall at
/// insertion depth `l` (B on the mouth edge when `gap` is 0): θ from d cos θ + l sin θ = D − gap.
fn two_point_pose(s: &Scenario, l: f64, gap: f64) -> Isometry3<f64> {
    let d = s.spec.peg.diameter;
    let big_d = d + s.spec.hole.clearance;
    let r = 0.5 * d;
    let mut theta: f64 = 0.0;
    for _ in 0..50 {
        // Newton on d cos θ + l sin θ − (D − gap).
        let f = d * theta.cos() + l * theta.sin() - (big_d - gap);
        theta -= f / (-d * theta.sin() + l * theta.cos());
    }
    // Σ_T: z_T along the peg into the hole, x_T across towards A.
    let z = Vector3::new(theta.sin(), 0.0, -theta.cos());
    let x = Vector3::new(theta.cos(), 0.0, theta.sin());
    let y = z.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let centre = Vector3::new(
        0.5 * big_d - gap - r * theta.cos(),
        0.0,
        r * theta.sin() - l * theta.cos(),
    );
    Isometry3::from_parts(
        Translation3::from(centre),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// The applied load: lateral force towards A, axial push, moment pressing B (N, N, N·m).
#[derive(Clone, Copy, Debug)]
struct Load {
    f_x: f64,
    f_z: f64,
    m: f64,
}

impl Load {
    fn force(&self) -> Vector3<f64> {
        Vector3::new(self.f_x, 0.0, -self.f_z)
    }
    fn moment(&self) -> Vector3<f64> {
        // Pressing the upper peg towards −x (onto B) is a rotation about −y.
        Vector3::new(0.0, -self.m, 0.0)
    }
}

/// Where A and B are relative to the tip centre O (Σ_hole, x and z), from the contacts of a
/// step: force-weighted over the points below and above mid-depth of the peg's entry.
fn contact_geometry(rig: &ContactRig) -> Option<((f64, f64), (f64, f64))> {
    let o = rig.tip_pose().translation.vector;
    let (mut a, mut wa, mut b, mut wb) = (Vector3::zeros(), 0.0, Vector3::zeros(), 0.0);
    for p in rig.contacts() {
        let w = p.force.norm();
        if p.point.z < 0.5 * o.z {
            a += p.point * w;
            wa += w;
        } else {
            b += p.point * w;
            wb += w;
        }
    }
    (wa > 0.0 && wb > 0.0).then(|| {
        let (a, b) = (a / wa - o, b / wb - o);
        ((a.x, a.z), (b.x, b.z))
    })
}

/// The moment at which `load` (its F_x, F_z) sits on the jamming line, for A, B and μ.
fn jamming_moment(load: &Load, mu: f64, ((xa, za), (xb, zb)): ((f64, f64), (f64, f64))) -> f64 {
    let n2 = 0.5 * (load.f_z / mu - load.f_x);
    n2 * (zb - za - mu * (xa + xb)) - (mu * xa + za) * load.f_x
}

/// What happened to the peg.
#[derive(Debug)]
struct Outcome {
    /// Depth gained over `WATCH` once the load is whole, m.
    advance: f64,
    /// A and B when the load is whole.
    geometry: Option<((f64, f64), (f64, f64))>,
}

/// Places the peg in two-point contact at depth `l` (10 µm short of it), applies `load` over
/// `RAMP` and watches it for `WATCH`.
fn push(s: &Scenario, l: f64, load: Load) -> Outcome {
    let mut rig = ContactRig::new(s, &two_point_pose(s, l, 1e-5));
    let mut geometry = None;
    let mut z20 = 0.0;
    for i in 0..((RAMP + WATCH) / H) as usize {
        // The load grows over RAMP: quasi-static, no impact squeezing the peg in.
        let share = (i as f64 * H / RAMP).min(1.0);
        rig.step(H, &(load.force() * share), &(load.moment() * share));
        if i == (RAMP / H) as usize {
            geometry = contact_geometry(&rig);
            z20 = rig.tip_pose().translation.z;
        }
    }
    Outcome {
        advance: z20 - rig.tip_pose().translation.z,
        geometry,
    }
}

/// Proceeds: more than 1 mm in `WATCH` (0.2 s); jams: less than 0.05 mm.
fn check_side(label: &str, outcome: &Outcome, jam_predicted: bool) {
    if jam_predicted {
        assert!(
            outcome.advance < 5e-5,
            "{label}: theory says it jams, it went {:.3} mm further",
            1e3 * outcome.advance
        );
    } else {
        assert!(
            outcome.advance > 1e-3,
            "{label}: theory says it slides in, it went only {:.3} mm",
            1e3 * outcome.advance
        );
    }
}

/// The jamming line's moment for `load` at depth `l`, from the contacts the simulation makes
/// there (a load just on the jamming side holds the peg in place to measure them).
fn boundary(s: &Scenario, l: f64, load: Load) -> f64 {
    let mu = s.spec.physics.friction;
    let r = 0.5 * s.spec.peg.diameter;
    // Sharp-corner estimate first, then from the contacts under a load 30 % past it.
    let sharp = jamming_moment(&load, mu, ((r, 0.0), (-r, l)));
    let probe = push(
        s,
        l,
        Load {
            m: 1.3 * sharp,
            ..load
        },
    );
    let geometry = probe
        .geometry
        .unwrap_or_else(|| panic!("no two-point contact at l = {l} m: {probe:?}"));
    jamming_moment(&load, mu, geometry)
}

#[test]
#[ignore = "blocked (issue 10): below the line the rig's peg does not slide in; it is held by \
            contact forces of ~1.2 kN at A and B against a 10 N push (see the test below and \
            the issue note)"]
fn two_point_contact_jams_beyond_whitneys_line_and_slides_below_it() {
    let l = 0.012;
    for (mu, clearance, f_x) in [
        (0.4, 0.0004, 0.0),
        (0.4, 0.0004, 4.0),
        (0.2, 0.0004, 0.0),
        (0.4, 0.0008, 0.0),
    ] {
        let s = scenario(mu, clearance);
        let load = Load {
            f_x,
            f_z: 10.0,
            m: 0.0,
        };
        let m_star = boundary(&s, l, load);
        let r = 0.5 * s.spec.peg.diameter;
        let lambda = l / (mu * s.spec.peg.diameter);
        eprintln!(
            "μ {mu}, c {:.4}, ε {:.2}: jamming moment {m_star:.4} N·m (m* {:.3}; sharp-corner line λ − (1+λ)με = {:.3})",
            clearance / (s.spec.peg.diameter + clearance),
            f_x / load.f_z,
            m_star / (r * load.f_z),
            lambda - (1.0 + lambda) * mu * f_x / load.f_z
        );
        for share in [0.6, 0.85, 1.15, 1.5] {
            let outcome = push(
                &s,
                l,
                Load {
                    m: share * m_star,
                    ..load
                },
            );
            eprintln!("  M = {share} M*: advanced {:.3} mm", 1e3 * outcome.advance);
            check_side(
                &format!("μ {mu}, clearance {clearance}, F_x {f_x} N, M = {share} M*"),
                &outcome,
                share > 1.0,
            );
        }
    }
}

/// What blocks the test above, pinned so that a fix is noticed: the scenario's peg, free in the
/// bore 20 mm deep and pushed sideways at its tip with 10 N, should come to rest in two-point
/// contact with a penetration of micrometres (as it does pushed axially onto the bottom: 2 µm at
/// 10 N). Instead it sinks into the wall, faster the lighter it is, and is thrown out of the hole
/// when friction is off; with 1, 4 or 16 solver iterations, 1 or 8 PGS iterations, 0–4
/// stabilisation iterations, clustering on, warm start off, 30 Hz contacts, 8 segments, a chamfer,
/// in metres, as a capsule, and as a free rigid body or a multibody link alike. Contacts report
/// their depth right all along (−0.2 mm at 20 ms, −0.84 mm at 100 ms, the geometric value): it
/// is the solver that does not push back; the creep slows with the contacts' stiffness (about 7×
/// at 1000 Hz instead of 240 Hz) and with the peg's mass. In two-point contact (l = 12 mm, μ 0.4,
/// F_z = 10 N, the load ramped in over 0.1 s) at M = 0.6 M*, where the theory has the peg slide
/// in, it stays (−0.04 mm in 0.2 s; at 1000 Hz with a 100× heavier peg −0.004 mm), its contacts at
/// A and B reporting about 1.2 kN each: a squeeze that friction holds. The arms' peg in the cell
/// (kilograms of links behind it, joint springs) holds on the same walls
/// (`tests/contact_mechanics.rs`, `tests/physics.rs`).
#[test]
fn a_free_peg_pushed_sideways_in_the_bore_sinks_into_the_wall() {
    let s = scenario(0.4, 0.0004);
    let upright = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, -0.02),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    let mut rig = ContactRig::new(&s, &upright);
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
