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

use cdsim::observer::Tick;
use cdsim::plant::Sample;
use cdsim::plants::{self, PlantKind};
use cdsim::run::Run;
use cdsim_controller::controller::{ControlOutput, Mode};
use nalgebra::Vector3;

/// Axial friction and normal load summed over the ticks in which the peg slides into the bore
/// (tip 5–35 mm deep, moving), for a friction coefficient `mu`.
fn slide(mu: f64) -> (f64, f64, usize) {
    let mut s = cdsim_suite::load("hole_z");
    s.spec.physics.friction = mu;
    s.spec.hole.chamfer = 0.002;
    s.spec.task.misalignment_offset = [0.0; 2];
    s.spec.task.misalignment_tilt = [0.0; 2];
    s.spec.task.hole_position_error = [0.001, 0.0];
    let axis = Vector3::z();
    let mut run = Run::new(&s, Some(Mode::Fixed)).unwrap();
    let mut plant = plants::build(PlantKind::Physics, &run).unwrap();
    let (mut friction, mut normal, mut ticks) = (0.0, 0.0, 0);
    let mut last_depth = f64::NAN;
    let mut observe = |tick: &Tick, _: &ControlOutput, sample: &Sample| -> cdsim::Result<()> {
        let depth = tick.tip.depth;
        let moving = depth - last_depth > 1e-6;
        last_depth = depth;
        if !(0.005..0.035).contains(&depth) || !moving {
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
    let summary = run.execute(plant.as_mut(), &mut [&mut observe]);
    assert!(summary.error.is_none(), "{:?}", summary.error);
    (friction, normal, ticks)
}

#[test]
fn sliding_along_the_bore_the_wall_pulls_back_with_mu_times_the_normal_load() {
    for mu in [0.2, 0.4] {
        let (friction, normal, ticks) = slide(mu);
        assert!(ticks > 500, "μ {mu}: the peg slid for only {ticks} ticks");
        assert!(normal > 0.1 * ticks as f64, "μ {mu}: no normal load ({normal} N·ticks)");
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
