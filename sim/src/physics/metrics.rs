//! Insertion and contact-force metrics of a physics run.

use nalgebra::Vector3;
use serde::Serialize;

use super::sensor::{ContactSample, Wrench};
use super::world::CellWorld;

/// The physics part of the summary.
#[derive(Clone, Debug, Default, Serialize)]
pub struct InsertionSummary {
    /// Depth ≥ 95 % of the hole depth with the peg inside the hole, at some time.
    pub success: bool,
    /// Final depth of the peg tip below the mouth (m, along −axis).
    pub insertion_depth_m: f64,
    /// Deepest the tip got (m).
    pub max_insertion_depth_m: f64,
    /// First time the success condition held (s).
    pub time_to_insert_s: Option<f64>,
    /// First time the peg touched anything (s).
    pub first_contact_s: Option<f64>,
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
    /// Largest force measured by the F/T sensor (N).
    pub peak_ft_force_n: f64,
    /// Largest torque measured by the F/T sensor (N·m).
    pub peak_ft_torque_nm: f64,
    /// Largest physical displacement of the object origin from its start (m).
    pub object_displacement_m: f64,
    /// Largest deviation of the simulated joint angles from the controller's reference (rad).
    pub max_joint_deflection_rad: f64,
}

/// Accumulates [`InsertionSummary`] tick by tick.
#[derive(Clone, Debug)]
pub struct InsertionMetrics {
    pub summary: InsertionSummary,
    axis: Vector3<f64>,
    hole_radius: f64,
    hole_depth: f64,
    object_start: Vector3<f64>,
    dt: f64,
    contact_ticks: u64,
    force_sum: f64,
    /// The last ticks' world force, F/T force and F/T torque, for the filtered peaks.
    window: std::collections::VecDeque<[Vector3<f64>; 3]>,
    window_len: usize,
}

/// Window of the moving average the peak forces are taken on (s). Single-tick peaks are chaotic:
/// float-level perturbations moved them by ±25 %; a 10 ms average is what a filtered F/T shows.
pub const PEAK_FILTER_S: f64 = 0.010;

/// Where the peg tip is relative to the hole.
#[derive(Clone, Copy, Debug)]
pub struct TipState {
    /// Depth below the mouth along −axis (m).
    pub depth: f64,
    /// Distance from the hole axis (m).
    pub lateral: f64,
}

/// The peg tip relative to the hole, from the simulator's poses.
pub fn tip_state(world: &CellWorld) -> TipState {
    let (obj, tool) = world.object_and_tool();
    let p = obj.inverse() * nalgebra::Point3::from(tool.translation.vector);
    let e = Vector3::ith(world.hole_axis, 1.0);
    let along = p.coords.dot(&e);
    TipState {
        depth: -along,
        lateral: (p.coords - e * along).norm(),
    }
}

impl InsertionMetrics {
    /// Starts accumulating for `world` at control period `dt`.
    pub fn new(world: &CellWorld, dt: f64) -> Self {
        Self {
            summary: InsertionSummary::default(),
            axis: Vector3::ith(world.hole_axis, 1.0),
            hole_radius: super::scene::hole_radius(&world.peg_spec, &world.hole_spec),
            hole_depth: world.hole_spec.depth,
            object_start: world.object_and_tool().0.translation.vector,
            dt,
            contact_ticks: 0,
            force_sum: 0.0,
            window: std::collections::VecDeque::new(),
            window_len: ((PEAK_FILTER_S / dt).round() as usize).max(1),
        }
    }

    /// Records one tick: the sensor wrench, the contacts and the poses after the physics step.
    pub fn tick(
        &mut self,
        t: f64,
        world: &CellWorld,
        wrench: &Wrench,
        contacts: &[ContactSample],
        deflection: f64,
    ) {
        let s = &mut self.summary;
        let (obj, _) = world.object_and_tool();
        let tip = tip_state(world);
        s.insertion_depth_m = tip.depth;
        s.max_insertion_depth_m = s.max_insertion_depth_m.max(tip.depth);
        let inside = tip.lateral < self.hole_radius + 1e-3;
        if !s.success && inside && tip.depth >= 0.95 * self.hole_depth {
            s.success = true;
            s.time_to_insert_s = Some(t);
        }
        s.object_displacement_m = s
            .object_displacement_m
            .max((obj.translation.vector - self.object_start).norm());
        s.max_joint_deflection_rad = s.max_joint_deflection_rad.max(deflection);
        if self.window.len() == self.window_len {
            self.window.pop_front();
        }
        self.window
            .push_back([wrench.force_world, wrench.force, wrench.torque]);
        let n = self.window.len() as f64;
        let mean = |k: usize| self.window.iter().map(|w| w[k]).sum::<Vector3<f64>>() / n;
        let (filtered, ft_force, ft_torque) = (mean(0), mean(1), mean(2));
        s.peak_ft_force_n = s.peak_ft_force_n.max(ft_force.norm());
        s.peak_ft_torque_nm = s.peak_ft_torque_nm.max(ft_torque.norm());
        let axis_obj = obj.rotation * self.axis;
        let axial = filtered.dot(&axis_obj);
        s.peak_contact_force_n = s.peak_contact_force_n.max(filtered.norm());
        s.peak_lateral_force_n = s
            .peak_lateral_force_n
            .max((filtered - axis_obj * axial).norm());
        s.peak_axial_force_n = s.peak_axial_force_n.max(axial.abs());
        if contacts.is_empty() && wrench.force_world == Vector3::zeros() {
            return;
        }
        if s.first_contact_s.is_none() {
            s.first_contact_s = Some(t);
        }
        // The tick's mean over its physics substeps (the sensor's reading), not one substep.
        let total = wrench.force_world;
        s.contact_impulse_ns += total.norm() * self.dt;
        self.contact_ticks += 1;
        self.force_sum += total.norm();
        s.mean_contact_force_n = self.force_sum / self.contact_ticks as f64;
    }
}
