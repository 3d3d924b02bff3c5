//! The physical plant: both arms as rapier multibody articulations with joint-space springs (KUKA's
//! joint impedance mode), the peg and the hole block, and the sensors.
//!
//! Units are SI; rapier works in f32, so poses cross the boundary through [`to_pose`] and
//! [`from_pose`]. Gravity is on (−z); the arms are gravity-compensated as the real LWR is, and
//! exactly so: every arm body (links, flange, block, peg) has gravity scale 0, which is what a
//! compensation torque g(q) from a perfect model does.

pub mod metrics;
pub mod probe;
pub mod scene;
pub mod sensor;
pub mod world;

use nalgebra::Isometry3;
use rapier3d::prelude::Pose;

pub use world::{CellWorld, PhysicsPlant};

/// f64 isometry → rapier pose.
pub fn to_pose(t: &Isometry3<f64>) -> Pose {
    let t32: Isometry3<f32> = t.cast();
    t32.into()
}

/// rapier pose → f64 isometry.
pub fn from_pose(p: &Pose) -> Isometry3<f64> {
    let t32: Isometry3<f32> = (*p).into();
    t32.cast()
}

/// Builds the physics plant for a prepared run (the arms at the run's start configuration) and
/// checks that nothing starts in collision.
pub fn plant_for(run: &crate::run::Run) -> Result<PhysicsPlant, world::WorldError> {
    let s = &run.scenario;
    let mut world = CellWorld::new(
        &s.urdf_path(),
        run.controller.cell(),
        run.controller.q_ref(),
        &s.spec.physics,
        &s.spec.peg,
        &s.spec.hole,
        s.spec.object.hole_axis.index(),
    )?;
    world.check_start_collisions()?;
    Ok(PhysicsPlant {
        world,
        last_wrench: Default::default(),
        last_contacts: Vec::new(),
    })
}

/// Runs `run` on the physics plant; `on_tick` sees each tick after the physics step.
pub fn simulate(
    run: &mut crate::run::Run,
    mut on_tick: impl FnMut(u64, f64, &cdsim_controller::controller::ControlOutput, &PhysicsPlant),
) -> Result<crate::summary::Summary, world::WorldError> {
    let mut plant = plant_for(run)?;
    let dt = run.controller.config().dt;
    let mut metrics = metrics::InsertionMetrics::new(&plant.world, dt);
    let mut summary = run.execute(&mut plant, |step, t, out, p: &PhysicsPlant| {
        let deflection = (p.world.joint_angles() - out.q_cmd).amax();
        metrics.tick(
            t + dt,
            &p.world,
            &p.last_wrench,
            &p.last_contacts,
            deflection,
        );
        on_tick(step, t, out, p);
    });
    summary.physics = Some(metrics.summary);
    Ok(summary)
}
