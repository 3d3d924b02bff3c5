//! Insertion and contact-force metrics, for plants with contact sensing. Where a metric is
//! defined, its regression tolerance is too ([`InsertionSummary::regression_metrics`]).

use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

use super::regression::{FORCE_FLOOR_N, RegressionMetric};
use crate::error::Error;
use crate::interface::events::EventKind;
use crate::interface::observer::{Observer, Tick, TickOutput};
use crate::interface::plant::{ContactReading, Sample};
use crate::scenario::scene::{self, Hole};

/// The physics part of the summary.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct InsertionSummary {
    /// The insertion completed (tip inside the hole at ≥ 95 % of its depth) at some time.
    pub success: bool,
    /// Final depth of the peg tip below the mouth (m, along −axis).
    pub insertion_depth_m: f64,
    /// Deepest the tip got (m).
    pub max_insertion_depth_m: f64,
    /// First time the insertion was complete (s).
    pub time_to_insert_s: Option<f64>,
    /// First time the peg touched anything (s).
    pub first_contact_s: Option<f64>,
    /// The insertion stalled while pushing before it was complete (it may have freed later).
    pub jammed: bool,
    /// When it first jammed (s), and the tip's depth then (m).
    pub jam_time_s: Option<f64>,
    pub jam_depth_m: Option<f64>,
    /// The jam was below μ·d, where Whitney's wedging condition holds (see
    /// [`crate::interface::events::EventKind::Jam`]).
    pub wedged: bool,
    /// Largest total contact force on the peg (N), on its 10 ms moving average (as the other
    /// peaks below).
    pub peak_contact_force_n: f64,
    /// Largest component of it perpendicular to the hole axis (N).
    pub peak_lateral_force_n: f64,
    /// Largest component along the hole axis (N).
    pub peak_axial_force_n: f64,
    /// Mean total contact force over the ticks in contact (N).
    pub mean_contact_force_n: f64,
    /// ∫ |F| dt of the total contact force (N·s).
    pub contact_impulse_ns: f64,
    /// The work the tip's motion into the hole did against the contact, ∫ F_axial d(depth) (J):
    /// the axial force pushing the peg out times each tick's gain in depth, summed (friction on
    /// the wall and the chamfer's reaction; pressing on the bottom adds nothing).
    #[serde(default)]
    pub insertion_work_j: f64,
    /// Largest force measured by the F/T sensor (N).
    pub peak_ft_force_n: f64,
    /// Largest torque measured by the F/T sensor (N·m).
    pub peak_ft_torque_nm: f64,
    /// Largest physical displacement of the object origin from its start (m).
    pub object_displacement_m: f64,
    /// Largest deviation of the simulated joint angles from the controller's reference (rad).
    pub max_joint_deflection_rad: f64,
    /// The deepest the peg went into what it touched, over the run's contact points (m): the
    /// soft contacts' overlap, against the clearance it must stay well inside of.
    #[serde(default)]
    pub peak_penetration_m: f64,
    /// That overlap as a share of the radial clearance (hole.clearance / 2).
    #[serde(default)]
    pub peak_penetration_share: f64,
    /// The hole's diametral clearance (m): what the penetration is a share of, and the x of a
    /// sweep over parts (`part.nist`).
    #[serde(default)]
    pub clearance_m: f64,
    /// A rectangular peg's roll about the hole axis off its (physical) hole's section at the
    /// end of the run (rad, in (−π/2, π/2]; `scene::roll`); absent for a round peg.
    #[serde(default)]
    pub roll_error_final_rad: Option<f64>,
    /// Every pair of bodies other than the peg and the block that touched (an arm's link
    /// against the other arm, the other's load or a fixed link), with its largest normal force
    /// (N) and when it first touched (s). Empty when only the peg touched the block.
    #[serde(default)]
    pub collisions: Vec<CollisionSummary>,
}

/// One pair of bodies that touched during the run.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct CollisionSummary {
    pub between: [String; 2],
    pub peak_force_n: f64,
    pub first_s: f64,
}

impl InsertionSummary {
    /// A warning when the peak contact force exceeds what the arms' springs can press with
    /// (`force_bound_n`): the simulation, not the contact, produced it.
    pub fn implausible(&self, force_bound_n: f64) -> Option<String> {
        (self.peak_contact_force_n > force_bound_n).then(|| {
            format!(
                "peak contact force {:.1} N is beyond the {:.1} N the arms' springs can press with: physically implausible (check the physics settings)",
                self.peak_contact_force_n, force_bound_n
            )
        })
    }

    /// The metrics a baseline pins, with their floors ([`super::regression`]). Not the mean
    /// contact force: over a whole run it is dominated by long light touches (0.19 N on hole_z)
    /// and could drop to zero inside any useful tolerance; the insertion's work says what it cost.
    pub fn regression_metrics(&self) -> Vec<RegressionMetric> {
        let f = FORCE_FLOOR_N;
        vec![
            RegressionMetric::new("peak_contact_force_n", self.peak_contact_force_n, f),
            RegressionMetric::new("peak_lateral_force_n", self.peak_lateral_force_n, f),
            RegressionMetric::new("peak_axial_force_n", self.peak_axial_force_n, f),
            RegressionMetric::new("insertion_work_j", self.insertion_work_j, 5e-5),
            RegressionMetric::new("contact_impulse_ns", self.contact_impulse_ns, 0.005),
            RegressionMetric::new("peak_ft_force_n", self.peak_ft_force_n, f),
            RegressionMetric::new("peak_ft_torque_nm", self.peak_ft_torque_nm, 0.002),
            RegressionMetric::new(
                "time_to_insert_s",
                self.time_to_insert_s.unwrap_or(f64::NAN),
                0.005,
            ),
            RegressionMetric::new("insertion_depth_m", self.insertion_depth_m, 1e-4),
        ]
    }
}

/// Window of the moving average the peak forces are taken on (s). Single-tick peaks are chaotic:
/// float-level perturbations moved them by ±25 %; a 10 ms average is what a filtered F/T shows.
pub const PEAK_FILTER_S: f64 = 0.010;

/// The F/T and contact forces of one tick after the [`PEAK_FILTER_S`] moving average: what the
/// summary's peaks are taken from, and what the recording logs as `forces/filtered/*`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredForces {
    /// |F| of the contacts on the peg (N).
    pub total_n: f64,
    /// Across the hole axis (N).
    pub lateral_n: f64,
    /// |along the hole axis| (N).
    pub axial_n: f64,
    /// |F| of the F/T sensor (N).
    pub ft_force_n: f64,
    /// |τ| of the F/T sensor (N·m).
    pub ft_torque_nm: f64,
}

/// The [`PEAK_FILTER_S`] moving average of a sample's wrench: one filter for the summary and the
/// recording, so the two cannot disagree.
#[derive(Clone, Debug)]
pub struct ForceFilter {
    hole: Hole,
    /// The last ticks' world force, F/T force and F/T torque.
    window: std::collections::VecDeque<[Vector3<f64>; 3]>,
    window_len: usize,
}

impl ForceFilter {
    /// For the scenario's hole at control period `dt`.
    pub fn new(hole: Hole, dt: f64) -> Self {
        let window_len = ((PEAK_FILTER_S / dt).round() as usize).max(1);
        Self {
            hole,
            window: std::collections::VecDeque::with_capacity(window_len),
            window_len,
        }
    }

    /// Adds one tick's reading and returns the filtered forces.
    pub fn push(
        &mut self,
        contact: &ContactReading,
        t_world_obj: &Isometry3<f64>,
    ) -> FilteredForces {
        let wrench = &contact.wrench;
        if self.window.len() == self.window_len {
            self.window.pop_front();
        }
        self.window
            .push_back([wrench.force_world, wrench.force, wrench.torque]);
        let n = self.window.len() as f64;
        let mean = |k: usize| self.window.iter().map(|w| w[k]).sum::<Vector3<f64>>() / n;
        let (filtered, ft_force, ft_torque) = (mean(0), mean(1), mean(2));
        let split = self.hole.split(&filtered, t_world_obj);
        FilteredForces {
            total_n: filtered.norm(),
            lateral_n: split.lateral,
            axial_n: split.axial.abs(),
            ft_force_n: ft_force.norm(),
            ft_torque_nm: ft_torque.norm(),
        }
    }
}

/// Accumulates [`InsertionSummary`] tick by tick.
#[derive(Clone, Debug)]
pub struct InsertionMetrics {
    pub summary: InsertionSummary,
    object_start: Vector3<f64>,
    dt: f64,
    contact_ticks: u64,
    force_sum: f64,
    filter: ForceFilter,
    hole: Hole,
    /// The tip's depth at the last tick (m).
    last_depth: Option<f64>,
    /// hole.clearance / 2 (m): what the peak penetration is a share of.
    radial_clearance: f64,
}

impl InsertionMetrics {
    /// Starts from the plant's first sample, for the scenario's hole (its diametral
    /// `clearance`, m) at control period `dt`.
    pub fn new(start: &Sample, hole: Hole, clearance: f64, dt: f64) -> Self {
        Self {
            summary: InsertionSummary {
                clearance_m: clearance,
                ..Default::default()
            },
            object_start: start.t_world_obj.translation.vector,
            dt,
            contact_ticks: 0,
            force_sum: 0.0,
            filter: ForceFilter::new(hole, dt),
            hole,
            last_depth: None,
            radial_clearance: 0.5 * clearance,
        }
    }
}

impl Observer for InsertionMetrics {
    fn observe(&mut self, tick: &Tick<'_>, out: &TickOutput, sample: &Sample) -> Result<(), Error> {
        let Some(contact) = &sample.contact else {
            return Ok(());
        };
        let s = &mut self.summary;
        let obj = &sample.t_world_obj;
        if self.hole.rectangular {
            let t_hole_tool = (obj * self.hole.t_obj_hole).inverse() * sample.t_world_tool;
            s.roll_error_final_rad = Some(scene::roll(&t_hole_tool, self.hole.axis_index));
        }
        s.insertion_depth_m = tick.tip.depth;
        s.max_insertion_depth_m = s.max_insertion_depth_m.max(tick.tip.depth);
        for e in tick.events {
            match e.kind {
                EventKind::InsertionComplete { .. } => {
                    s.success = true;
                    s.time_to_insert_s = Some(e.t);
                }
                EventKind::FirstContact => s.first_contact_s = Some(e.t),
                EventKind::Jam { depth_m, wedged } => {
                    s.jammed = true;
                    s.wedged = wedged;
                    s.jam_time_s = Some(e.t);
                    s.jam_depth_m = Some(depth_m);
                }
            }
        }
        s.object_displacement_m = s
            .object_displacement_m
            .max((obj.translation.vector - self.object_start).norm());
        let deflection = (sample.q - out.command.q_cmd).amax();
        s.max_joint_deflection_rad = s.max_joint_deflection_rad.max(deflection);
        let deepest = contact
            .points
            .iter()
            .map(|p| p.penetration_m)
            .fold(0.0, f64::max);
        if deepest > s.peak_penetration_m {
            s.peak_penetration_m = deepest;
            s.peak_penetration_share = deepest / self.radial_clearance;
        }
        for c in &contact.collisions {
            match s.collisions.iter_mut().find(|k| k.between == c.between) {
                Some(k) => k.peak_force_n = k.peak_force_n.max(c.force_n),
                None => s.collisions.push(CollisionSummary {
                    between: c.between.clone(),
                    peak_force_n: c.force_n,
                    first_s: tick.t,
                }),
            }
        }
        let wrench = &contact.wrench;
        let gained = tick.tip.depth - self.last_depth.unwrap_or(tick.tip.depth);
        self.last_depth = Some(tick.tip.depth);
        s.insertion_work_j += self.hole.split(&wrench.force_world, obj).axial * gained;
        let f = self.filter.push(contact, obj);
        s.peak_ft_force_n = s.peak_ft_force_n.max(f.ft_force_n);
        s.peak_ft_torque_nm = s.peak_ft_torque_nm.max(f.ft_torque_nm);
        s.peak_contact_force_n = s.peak_contact_force_n.max(f.total_n);
        s.peak_lateral_force_n = s.peak_lateral_force_n.max(f.lateral_n);
        s.peak_axial_force_n = s.peak_axial_force_n.max(f.axial_n);
        if !contact.in_contact() {
            return Ok(());
        }
        // The tick's mean over its physics substeps (the sensor's reading), not one substep.
        let total = wrench.force_world;
        s.contact_impulse_ns += total.norm() * self.dt;
        self.contact_ticks += 1;
        self.force_sum += total.norm();
        s.mean_contact_force_n = self.force_sum / self.contact_ticks as f64;
        Ok(())
    }
}
