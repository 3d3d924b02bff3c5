//! Contact mechanics of the simulated insertion against theory.
//!
//! Sliding friction (Coulomb): while the peg slides along the bore, each contact point's
//! friction force opposes the sliding and has the magnitude μ·N of that point's normal force, so
//! over the slide the axial force the wall exerts through friction is μ·ΣN, ΣN the sum of the
//! normal forces' magnitudes (one point pressed on one side of the bore, or two on opposite sides
//! in two-point contact: the normal loads add, whatever their directions). The load here is set
//! by the springs: the physical hole is 1 mm off the axis the controller follows
//! (`task.hole_position_error`), the chamfer guides the peg in, and the arms' lateral stiffness
//! presses it on the wall for the rest of the stroke.

use cdsim::Scenario;
use cdsim::interface::observer::TickOutput;
use cdsim::interface::observer::{Observer, Tick};
use cdsim::interface::plant::Sample;
use cdsim::scenario::PegTip;
use cdsim_controller::controller::Mode;
use nalgebra::Vector3;

/// hole_z with friction `mu`, a 2 mm chamfer, the physical hole `error` m off along x, the peg
/// starting on the nominal axis.
fn cell(mu: f64, tip: PegTip, error: f64) -> Scenario {
    cell_in("hole_z", mu, tip, error)
}

/// [`cell`] on the shipped scenario `base` (hole along z).
fn cell_in(base: &str, mu: f64, tip: PegTip, error: f64) -> Scenario {
    use cdsim_suite::{array, value};
    cdsim_suite::edit(
        &cdsim_suite::load(base),
        &[
            ("physics.friction", mu.into()),
            ("peg.tip", value(tip)),
            ("hole.chamfer", 0.002.into()),
            ("task.misalignment_offset", array(&[0.0; 2])),
            ("task.misalignment_tilt", array(&[0.0; 2])),
            ("task.hole_position_error", array(&[error, 0.0])),
        ],
    )
}

/// Runs `s` in the physics with fixed joint stiffness, every tick shown to `observe`.
fn run(s: &Scenario, observe: &mut (dyn Observer + Send)) {
    cdsim_suite::run_physics(s, Mode::Fixed, observe);
}

/// Axial friction and normal load summed over the ticks in which the peg slides into the bore
/// (tip 5–35 mm deep, moving), for a friction coefficient `mu`.
fn slide(mu: f64) -> (f64, f64, usize) {
    slide_in(&cell(mu, PegTip::Round, 0.001))
}

/// [`slide`] in the cell `s` (from 5 mm deep to 5 mm short of its hole's bottom).
fn slide_in(s: &Scenario) -> (f64, f64, usize) {
    let bottom = s.spec().hole.depth - 0.005;
    let axis = Vector3::z();
    let (mut friction, mut normal, mut ticks) = (0.0, 0.0, 0);
    let mut last_depth = f64::NAN;
    let mut observe = |tick: &Tick, _: &TickOutput, sample: &Sample| -> cdsim::Result<()> {
        let depth = tick.tip.depth;
        let moving = depth - last_depth > 1e-6;
        last_depth = depth;
        if !(0.005..bottom).contains(&depth) || !moving {
            return Ok(());
        }
        let axis_world = sample.t_world_obj.rotation * axis;
        for p in &sample.contact.as_ref().unwrap().points {
            let n = p.force.dot(&p.normal);
            let tangential = p.force - p.normal * n;
            normal += n.abs();
            friction += tangential.dot(&axis_world);
        }
        ticks += 1;
        Ok(())
    };
    run(s, &mut observe);
    (friction, normal, ticks)
}

#[test]
fn sliding_along_the_bore_the_wall_pulls_back_with_mu_times_the_normal_load() {
    for mu in [0.2, 0.4] {
        let (friction, normal, ticks) = slide(mu);
        assert!(ticks > 500, "μ {mu}: the peg slid for only {ticks} ticks");
        assert!(
            normal > 0.1 * ticks as f64,
            "μ {mu}: no normal load ({normal} N·ticks)"
        );
        // The friction on the peg points out of the hole (+z) while it moves in.
        let ratio = friction / normal;
        eprintln!(
            "μ {mu}: axial friction / normal load = {ratio:.4} over {ticks} ticks (mean normal load {:.3} N)",
            normal / ticks as f64
        );
        assert!(
            (ratio - mu).abs() < 0.05 * mu,
            "μ {mu}: axial friction is {ratio:.4} of the normal load"
        );
    }
}

#[test]
fn the_friction_check_tells_a_doubled_coefficient_apart() {
    // A simulation with μ = 0.8 checked against μ = 0.4 must fail the 5 % band by far.
    let (friction, normal, _) = slide(0.8);
    let ratio = friction / normal;
    assert!((ratio - 0.4).abs() > 0.5 * 0.4, "ratio {ratio:.4}");
}

/// Axial and lateral (radial, towards the hole axis) force on the peg summed over the ticks in
/// which it touches only the chamfer, sliding down it, for a friction coefficient `mu`.
fn chamfer_crossing(mu: f64) -> (f64, f64, usize) {
    chamfer_crossing_in(&cell(mu, PegTip::Flat, 0.0015))
}

/// [`chamfer_crossing`] in the cell `s` (its 2 mm chamfer; a rectangular hole's side across x).
fn chamfer_crossing_in(s: &Scenario) -> (f64, f64, usize) {
    let hole = s.hole().t_obj_hole;
    let radius = s.hole().radius;
    let (mut axial, mut lateral, mut ticks) = (0.0, 0.0, 0);
    let mut observe = |_: &Tick, _: &TickOutput, sample: &Sample| -> cdsim::Result<()> {
        let t_world_hole = sample.t_world_obj * hole;
        let c = sample.contact.as_ref().unwrap();
        if c.points.is_empty() {
            return Ok(());
        }
        // Only chamfer contacts: every point between the mouth and the chamfer's foot, outside
        // the bore's radius.
        let mut f = Vector3::zeros();
        for p in &c.points {
            let local = t_world_hole.inverse() * nalgebra::Point3::from(p.point);
            let r = local.coords.xy().norm();
            if !(local.z < -1e-5 && local.z > -0.002 + 1e-4 && r > radius + 1e-4) {
                return Ok(());
            }
            f += t_world_hole.rotation.inverse() * p.force;
        }
        // Radial direction of the (single-sided) contact: from the hole axis to the peg's tip.
        let tip =
            t_world_hole.inverse() * nalgebra::Point3::from(sample.t_world_tool.translation.vector);
        let inward = -tip.coords.xy().normalize();
        axial += f.z;
        lateral += f.xy().dot(&inward);
        ticks += 1;
        Ok(())
    };
    run(s, &mut observe);
    (axial, lateral, ticks)
}

/// Quasi-static sliding down a 45° chamfer (Coulomb on an inclined face). In the plane of the
/// hole axis z (up, out of the hole) and the radial direction r (outwards), the chamfer face's
/// normal into the hole is n = (−1, 1)/√2 and the peg's edge slides down it along
/// d = (−1, −1)/√2. The wall's force on the peg is N·n plus friction μN against the sliding,
/// −μN·d: F = N/√2 · (μ − 1, 1 + μ). So the axial force over the inward lateral force is
/// (1 + μ)/(1 − μ) whatever N is (1.5 at μ = 0.2, 2.33 at μ = 0.4): for a face at angle α to the
/// axis, (sin α + μ cos α)/(cos α − μ sin α). The flat peg is used (its edge rides on the face; a
/// hemispherical tip would touch the chamfer's rim instead); only ticks in which every contact
/// point is on the chamfer count.
/// Coulomb's axial / lateral ratio on a 45° face at friction `mu`.
fn coulomb(mu: f64) -> f64 {
    (1.0 + mu) / (1.0 - mu)
}

/// A chamfer crossing (`chamfer_crossing_in`'s sums) against Coulomb's ratio at `mu`, `what`
/// naming it; the measured ratio.
fn check_chamfer_ratio((axial, lateral, ticks): (f64, f64, usize), mu: f64, what: &str) -> f64 {
    let ratio = axial / lateral;
    eprintln!(
        "{what}: on the chamfer for {ticks} ticks, axial/lateral = {ratio:.4} (Coulomb: {:.4})",
        coulomb(mu)
    );
    assert!(ticks >= 20, "{what}: only {ticks} ticks on the chamfer");
    assert!(
        (ratio - coulomb(mu)).abs() < 0.1 * coulomb(mu),
        "{what}: axial/lateral {ratio:.4}, Coulomb {:.4}",
        coulomb(mu)
    );
    ratio
}

#[test]
fn crossing_the_45_degree_chamfer_the_force_ratio_is_coulombs() {
    let ratios: Vec<f64> = [0.2, 0.4]
        .into_iter()
        .map(|mu| check_chamfer_ratio(chamfer_crossing(mu), mu, &format!("μ {mu}")))
        .collect();
    // A model with μ off by 2× (0.2 for 0.4) is outside the band.
    assert!((ratios[0] - coulomb(0.4)).abs() > 0.1 * coulomb(0.4));
}

/// The checks above at the NIST task board's tolerances: the Ø 3.988 mm pin in its Ø 4.1 mm hole
/// (0.112 mm diametral clearance) and the 12 × 8 mm KET pin (0.217 mm), each on its `nist/`
/// scenario's contact settings, with the 2 mm chamfer and the hole off the plan as above. The
/// coefficient the friction ratio is read against is the simulated one; read against twice it,
/// the same runs fail (the last assertion).
#[test]
fn at_the_boards_tolerances_friction_and_the_chamfer_ratio_are_coulombs() {
    let mu = 0.4;
    for base in ["nist/round_4_z", "nist/ket_12_z"] {
        let (friction, normal, ticks) = slide_in(&cell_in(base, mu, PegTip::Flat, 0.001));
        let ratio = friction / normal;
        eprintln!(
            "{base}: axial friction / normal load = {ratio:.4} over {ticks} ticks (mean normal {:.3} N)",
            normal / ticks.max(1) as f64
        );
        assert!(ticks > 300, "{base}: the peg slid for only {ticks} ticks");
        assert!(
            (ratio - mu).abs() < 0.05 * mu,
            "{base}: friction ratio {ratio:.4}"
        );
        assert!(
            (ratio - 2.0 * mu).abs() > 0.5 * mu,
            "{base}: the check cannot tell μ from 2μ"
        );
        let crossing = chamfer_crossing_in(&cell_in(base, mu, PegTip::Flat, 0.0015));
        check_chamfer_ratio(crossing, mu, base);
    }
}
