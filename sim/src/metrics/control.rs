//! The controller's metrics: e_K, CMS, task errors, posture change, warnings and the sampled
//! time series. They describe the controller's state at each tick's `t_control`.

use cdsim_controller::CellVector;
use cdsim_controller::interface::TaskPriorityDiagnostics;
use serde::Serialize;

use crate::error::Error;
use crate::interface::observer::{Observer, Tick, TickOutput};
use crate::interface::plant::Sample;
use crate::metrics::naturalness::PostureChange;

/// Sampled time series (at `rate_hz`).
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct TimeSeries {
    pub rate_hz: f64,
    pub t: Vec<f64>,
    #[serde(
        rename = "e_K",
        deserialize_with = "crate::json_matrix::nan_as_null::list"
    )]
    pub e_k: Vec<f64>,
    /// The common mode stiffnesses; absent (empty) for a controller without them.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "crate::json_matrix::nan_as_null::list"
    )]
    pub k_cms1: Vec<f64>,
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "crate::json_matrix::nan_as_null::list"
    )]
    pub k_cms2: Vec<f64>,
}

/// Relative-pose error beyond which the tracking is reported as lost (m).
pub const TRACKING_WARNING_M: f64 = 1e-3;
/// Measured relative-pose error (the plant's pose against the target) beyond which the summary
/// warns that the plant does not follow the reference (m).
pub const MEASURED_WARNING_M: f64 = 2e-3;
/// Share of the ticks with a joint limit shaping the motion beyond which the summary warns.
pub const LIMIT_WARNING_SHARE: f64 = 0.2;

/// Accumulates the per-tick quantities of the controller.
#[derive(Clone, Debug)]
pub struct ControlMetrics {
    sample_every: u64,
    hold_until: f64,
    pub e_k_initial: f64,
    pub e_k_min: f64,
    /// The controller's common mode stiffnesses at the start (`None`: it has none).
    pub k_cms_initial: Option<[f64; 2]>,
    pub object_drift: f64,
    pub rel_m: f64,
    pub rel_rad: f64,
    pub rel_hold_m: f64,
    pub rel_hold_rad: f64,
    /// Largest measured relative-pose error (the plant's T_obj_tool against the target), m, rad.
    pub measured_m: f64,
    pub measured_rad: f64,
    /// The commanded posture's change from the start (the springs' rest angles).
    pub commanded: PostureChange,
    pub limit_ticks: u64,
    /// Ticks whose controller reported its task-priority state.
    pub task_priority_ticks: u64,
    pub steps: u64,
    pub series: TimeSeries,
    pub warnings: Vec<String>,
    warned_tracking: bool,
    warned_rank: bool,
    warned_speed: bool,
}

impl ControlMetrics {
    /// `rate_hz`: control rate; `sample_hz`: rate of the time series; `hold_until`: end of the hold
    /// phase (s); `q0`, `k_cms0`: the start.
    pub fn new(
        rate_hz: f64,
        sample_hz: f64,
        hold_until: f64,
        q0: CellVector,
        k_cms0: Option<[f64; 2]>,
    ) -> Self {
        let sample_every = (rate_hz / sample_hz).round().max(1.0) as u64;
        Self {
            sample_every,
            hold_until,
            e_k_initial: f64::NAN,
            e_k_min: f64::INFINITY,
            k_cms_initial: k_cms0,
            object_drift: 0.0,
            rel_m: 0.0,
            rel_rad: 0.0,
            rel_hold_m: 0.0,
            rel_hold_rad: 0.0,
            measured_m: 0.0,
            measured_rad: 0.0,
            commanded: PostureChange::new(q0),
            limit_ticks: 0,
            task_priority_ticks: 0,
            steps: 0,
            series: TimeSeries {
                rate_hz: rate_hz / sample_every as f64,
                ..Default::default()
            },
            warnings: Vec::new(),
            warned_tracking: false,
            warned_rank: false,
            warned_speed: false,
        }
    }

    /// End-of-run warnings: joint-limit saturation.
    pub fn final_warnings(&self) -> Vec<String> {
        let share = self.limit_active_fraction().unwrap_or(0.0);
        if share > LIMIT_WARNING_SHARE {
            vec![format!(
                "a joint limit shaped the motion in {:.0} % of the ticks: the posture saturates",
                100.0 * share
            )]
        } else {
            Vec::new()
        }
    }

    /// Share of the ticks in which a joint limit shaped the motion; `None` when the controller
    /// reported no task-priority state (it has no joint-limit handling to report on).
    pub fn limit_active_fraction(&self) -> Option<f64> {
        (self.task_priority_ticks > 0).then(|| self.limit_ticks as f64 / self.steps as f64)
    }

    /// Records one tick's output, computed from the state at `t`.
    fn record(&mut self, t: f64, out: &TickOutput) {
        let d = &out.diagnostics;
        if self.steps == 0 {
            self.e_k_initial = d.e_k;
        }
        self.e_k_min = self.e_k_min.min(d.e_k);
        self.object_drift = self.object_drift.max(d.object_error.norm());
        let em = d.relative_error.fixed_rows::<3>(0).norm();
        let er = d.relative_error.fixed_rows::<3>(3).norm();
        self.rel_m = self.rel_m.max(em);
        self.rel_rad = self.rel_rad.max(er);
        if t < self.hold_until {
            self.rel_hold_m = self.rel_hold_m.max(em);
            self.rel_hold_rad = self.rel_hold_rad.max(er);
        }
        let measured = &d.measured_relative_error;
        let mm = measured.fixed_rows::<3>(0).norm();
        if mm > MEASURED_WARNING_M && self.measured_m <= MEASURED_WARNING_M {
            self.warnings.push(format!(
                "t = {t:.3} s: the measured tool pose is {:.2} mm from the target (the plant does not follow the reference)",
                mm * 1e3
            ));
        }
        self.measured_m = self.measured_m.max(mm);
        self.measured_rad = self.measured_rad.max(measured.fixed_rows::<3>(3).norm());
        self.commanded.record(&out.command.q_cmd);
        if em > TRACKING_WARNING_M && !self.warned_tracking {
            self.warned_tracking = true;
            self.warnings.push(format!(
                "t = {t:.3} s: relative pose error {:.2} mm: the trajectory may leave the workspace (DLS keeps running)",
                em * 1e3
            ));
        }
        if let Some(p) = &d.task_priority {
            self.task_priority(t, p);
        }
        if self.steps.is_multiple_of(self.sample_every) {
            self.series.t.push(t);
            self.series.e_k.push(d.e_k);
            if let Some([k1, k2]) = out.k_cms {
                self.series.k_cms1.push(k1);
                self.series.k_cms2.push(k2);
            }
        }
        self.steps += 1;
    }

    /// What a task-priority controller reports: limit activity, rank and speed warnings.
    fn task_priority(&mut self, t: f64, p: &TaskPriorityDiagnostics) {
        self.task_priority_ticks += 1;
        self.limit_ticks += u64::from(p.limit_active);
        if p.task_rank < 9 && !self.warned_rank {
            self.warned_rank = true;
            self.warnings.push(format!(
                "t = {t:.3} s: [J_1; J_R] lost rank ({}): singular configuration, damped least squares",
                p.task_rank
            ));
        }
        if p.task_scale < 1.0 && !self.warned_speed {
            self.warned_speed = true;
            self.warnings.push(format!(
                "t = {t:.3} s: the tasks alone exceed the joint speed cap; slowed by {:.2}",
                p.task_scale
            ));
        }
    }
}

impl Observer for ControlMetrics {
    fn observe(&mut self, tick: &Tick<'_>, out: &TickOutput, _: &Sample) -> Result<(), Error> {
        self.record(tick.t_control, out);
        Ok(())
    }
}
