//! What a run will cost before it starts: ticks, physics steps, contact pieces, and an estimate of
//! the wall-clock time on one core, so a scenario that would run for hours is refused up front
//! (`cdsim run --max-minutes` raises the limit).
//!
//! The model is linear in what dominates: each control tick pays the controller, each physics
//! substep pays the articulations plus a share per collider of the hole block (the broad and
//! narrow phases scale with them). Its coefficients are measured on the shipped experiments (see
//! [`Calibration::MEASURED`]); the estimate is meant to be right within a factor of two, which is
//! what a limit of minutes needs, not a benchmark (the benches are in `benches/`).

use serde::Serialize;

use crate::error::{Error, Result};
use crate::interface::plant::PlantKind;
use crate::scenario::loaded::Scenario;
use crate::scenario::scene;

/// The default limit of `cdsim run` and of the baseline commands, minutes of estimated compute.
pub const DEFAULT_MAX_MINUTES: f64 = 30.0;

/// Seconds of one core per unit of work.
#[derive(Clone, Copy, Debug)]
pub struct Calibration {
    /// One controller tick (CDS/CMS, task priority), s.
    pub per_tick_s: f64,
    /// One physics substep of the two arms without the block, s.
    pub per_step_s: f64,
    /// One physics substep per collider of the block, s.
    pub per_step_piece_s: f64,
}

impl Calibration {
    /// Measured with `cdsim run --no-record` on the CI machine class (release build, one run
    /// at a time): hole_z (then 4 substeps at 1 kHz and 2 mm prediction distance, 8 s) with 8,
    /// 32 and 128 hole segments (25, 97 and 385 block colliders: 3.24, 5.97 and 24.4 s), a
    /// least-squares line through the three, and `--kinematic` for the tick alone (0.30 s). The
    /// line is within 25 % of each point; at today's 0.5 mm it overestimates by about 30 %.
    pub const MEASURED: Calibration = Calibration {
        per_tick_s: 37e-6,
        per_step_s: 23e-6,
        per_step_piece_s: 1.88e-6,
    };
}

/// The size of a run and its estimated cost.
#[derive(Clone, Debug, Serialize)]
pub struct RunCost {
    /// Control ticks (`task.duration × controller.rate_hz`).
    pub ticks: u64,
    /// Physics steps (ticks × `physics.substeps`; 0 for the kinematic plant).
    pub physics_steps: u64,
    /// Colliders of the hole block.
    pub block_pieces: usize,
    /// Estimated wall-clock time on one core, s.
    pub estimate_s: f64,
}

impl RunCost {
    /// The cost of running `scenario` on `plant`.
    pub fn of(scenario: &Scenario, plant: PlantKind) -> Self {
        Self::with(scenario, plant, &Calibration::MEASURED)
    }

    /// As [`Self::of`] with other coefficients.
    pub fn with(scenario: &Scenario, plant: PlantKind, c: &Calibration) -> Self {
        let spec = scenario.spec();
        let ticks = (spec.task.duration * spec.controller.cds.rate_hz)
            .ceil()
            .max(0.0) as u64;
        let (physics_steps, block_pieces) = match plant {
            // What a caller's plant costs is the caller's to know.
            PlantKind::Kinematic | PlantKind::External => (0, 0),
            PlantKind::Physics => (
                ticks.saturating_mul(spec.physics.substeps.max(1) as u64),
                scene::hole_pieces(&spec.peg, &spec.hole, spec.object.hole_axis.index()).len(),
            ),
        };
        let estimate_s = ticks as f64 * c.per_tick_s
            + physics_steps as f64 * (c.per_step_s + c.per_step_piece_s * block_pieces as f64);
        Self {
            ticks,
            physics_steps,
            block_pieces,
            estimate_s,
        }
    }

    /// The same run cut or stretched to `ticks` control ticks.
    pub fn for_steps(mut self, ticks: u64) -> Self {
        if self.ticks > 0 {
            let per_tick = self.estimate_s / self.ticks as f64;
            self.physics_steps = self.physics_steps / self.ticks * ticks;
            self.estimate_s = per_tick * ticks as f64;
        }
        self.ticks = ticks;
        self
    }

    /// Refuses a run estimated above `max_minutes`, naming what makes it long and the flag that
    /// raises the limit.
    pub fn check(&self, scenario: &Scenario, max_minutes: f64) -> Result<()> {
        if self.estimate_s <= 60.0 * max_minutes {
            return Ok(());
        }
        let s = scenario.spec();
        Err(Error::Request {
            path: scenario.path.clone(),
            message: format!(
                "this run is estimated at {:.0} min of compute, above the limit of {max_minutes} min \
                 ({} ticks: task.duration = {} s × controller.rate_hz = {} Hz; {} physics steps: \
                 × physics.substeps = {}; {} block colliders from hole.segments = {}); shorten it \
                 or raise the limit with --max-minutes",
                self.estimate_s / 60.0,
                self.ticks,
                s.task.duration,
                s.controller.cds.rate_hz,
                self.physics_steps,
                s.physics.substeps,
                self.block_pieces,
                s.hole.segments,
            ),
        })
    }
}
