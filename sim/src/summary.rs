//! The run summary (one JSON object) and the accumulator that builds it tick by tick.

use std::fmt;
use std::path::Path;

use cdsim_controller::controller::{ControlOutput, Mode};
use cdsim_controller::{ARM_DOF, CellVector, Matrix6};
use serde::Serialize;

use crate::inspect::rows;

/// Sampled time series (at `rate_hz`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct TimeSeries {
    pub rate_hz: f64,
    pub t: Vec<f64>,
    #[serde(rename = "e_K")]
    pub e_k: Vec<f64>,
    pub k_cms1: Vec<f64>,
    pub k_cms2: Vec<f64>,
}

/// Everything that depends on the machine's speed (kept apart so that summaries compare exactly).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    pub wall_time_s: f64,
    pub real_time_factor: f64,
}

/// The summary of one run. Matrices are arrays of rows; SI units.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub mode: Mode,
    /// `kinematic` (exact integration of the commands) or `physics`.
    pub plant: &'static str,
    pub duration_s: f64,
    pub control_rate_hz: f64,
    #[serde(rename = "e_K_initial")]
    pub e_k_initial: f64,
    #[serde(rename = "e_K_final")]
    pub e_k_final: f64,
    #[serde(rename = "e_K_min")]
    pub e_k_min: f64,
    pub k_cms_initial: [f64; 2],
    pub k_cms_final: [f64; 2],
    pub q_a_final: Vec<f64>,
    pub q_b_final: Vec<f64>,
    #[serde(rename = "K_joint_final")]
    pub k_joint_final: Vec<f64>,
    #[serde(rename = "K_c_final")]
    pub k_c_final: Vec<Vec<f64>>,
    #[serde(rename = "K_des")]
    pub k_des: Vec<Vec<f64>>,
    /// Largest distance of the object origin from its desired position (m).
    pub object_position_drift_m: f64,
    /// Largest translational error of the relative pose from its trajectory (m).
    pub relative_pose_error_m: f64,
    /// Largest rotational error of the relative pose (rad).
    pub relative_pose_error_rad: f64,
    /// The same two maxima over the hold phase only (nothing commanded to move).
    pub relative_pose_error_hold_m: f64,
    pub relative_pose_error_hold_rad: f64,
    /// Largest joint posture change from the start (rad).
    pub max_joint_excursion_rad: f64,
    pub joint_limit_active_fraction: f64,
    pub steps: u64,
    /// Degradations the run went through (each once, with its first time).
    pub warnings: Vec<String>,
    /// Set when the run stopped early; the summary then covers the run up to that point.
    pub error: Option<String>,
    pub time_series: TimeSeries,
    /// Insertion and contact metrics (physics plant only).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub physics: Option<crate::physics::metrics::InsertionSummary>,
    pub timing: Timing,
}

impl Summary {
    /// Writes the summary as pretty JSON.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(path, text + "\n")
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let row = |f: &mut fmt::Formatter<'_>, k: &str, v: String| writeln!(f, "  {k:<28} {v}");
        writeln!(
            f,
            "{} ({}, {} plant)",
            self.scenario,
            self.mode.name(),
            self.plant
        )?;
        row(
            f,
            "duration",
            format!("{:.3} s, {} steps", self.duration_s, self.steps),
        )?;
        row(
            f,
            "e_K initial / final / min",
            format!(
                "{:.1} % / {:.1} % / {:.1} %",
                100.0 * self.e_k_initial,
                100.0 * self.e_k_final,
                100.0 * self.e_k_min
            ),
        )?;
        row(
            f,
            "k_cms initial → final",
            format!(
                "[{:.1}, {:.1}] → [{:.1}, {:.1}] N·m/rad",
                self.k_cms_initial[0],
                self.k_cms_initial[1],
                self.k_cms_final[0],
                self.k_cms_final[1]
            ),
        )?;
        row(
            f,
            "object drift (max)",
            format!("{:.4} mm", 1e3 * self.object_position_drift_m),
        )?;
        if let Some(p) = &self.physics {
            row(
                f,
                "insertion",
                format!(
                    "{} — depth {:.2} mm (max {:.2} mm), time {}",
                    if p.success { "success" } else { "FAILED" },
                    1e3 * p.insertion_depth_m,
                    1e3 * p.max_insertion_depth_m,
                    p.time_to_insert_s
                        .map_or("—".into(), |t| format!("{t:.3} s"))
                ),
            )?;
            row(
                f,
                "peak force total/lat/axial",
                format!(
                    "{:.2} / {:.2} / {:.2} N (mean {:.2} N, impulse {:.3} N·s)",
                    p.peak_contact_force_n,
                    p.peak_lateral_force_n,
                    p.peak_axial_force_n,
                    p.mean_contact_force_n,
                    p.contact_impulse_ns
                ),
            )?;
            row(
                f,
                "peak F/T",
                format!("{:.2} N, {:.3} N·m", p.peak_ft_force_n, p.peak_ft_torque_nm),
            )?;
            row(
                f,
                "object displacement (sim)",
                format!("{:.4} mm", 1e3 * p.object_displacement_m),
            )?;
            row(
                f,
                "joint deflection (max)",
                format!("{:.4} mrad", 1e3 * p.max_joint_deflection_rad),
            )?;
        }
        row(
            f,
            "relative pose error (max)",
            format!(
                "{:.4} mm / {:.4} mrad",
                1e3 * self.relative_pose_error_m,
                1e3 * self.relative_pose_error_rad
            ),
        )?;
        row(
            f,
            "largest joint excursion",
            format!("{:.1}°", self.max_joint_excursion_rad.to_degrees()),
        )?;
        row(
            f,
            "joint limit active",
            format!("{:.1} % of ticks", 100.0 * self.joint_limit_active_fraction),
        )?;
        row(
            f,
            "wall time",
            format!(
                "{:.2} s ({:.1}× real time)",
                self.timing.wall_time_s, self.timing.real_time_factor
            ),
        )?;
        for w in &self.warnings {
            row(f, "warning", w.clone())?;
        }
        if let Some(e) = &self.error {
            row(f, "stopped early", e.clone())?;
        }
        Ok(())
    }
}

/// Accumulates the per-tick quantities of a run.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    sample_every: u64,
    hold_until: f64,
    q0: CellVector,
    pub e_k_initial: f64,
    pub e_k_min: f64,
    pub k_cms_initial: [f64; 2],
    pub object_drift: f64,
    pub rel_m: f64,
    pub rel_rad: f64,
    pub rel_hold_m: f64,
    pub rel_hold_rad: f64,
    pub excursion: f64,
    pub limit_ticks: u64,
    pub steps: u64,
    pub series: TimeSeries,
    pub warnings: Vec<String>,
    warned_tracking: bool,
    warned_rank: bool,
    warned_speed: bool,
}

/// Relative-pose error beyond which the tracking is reported as lost (m).
pub const TRACKING_WARNING_M: f64 = 1e-3;

impl MetricsAccumulator {
    /// `rate_hz`: control rate; `sample_hz`: rate of the time series; `hold_until`: end of the hold
    /// phase (s).
    pub fn new(
        rate_hz: f64,
        sample_hz: f64,
        hold_until: f64,
        q0: CellVector,
        k_cms0: [f64; 2],
    ) -> Self {
        let sample_every = (rate_hz / sample_hz).round().max(1.0) as u64;
        Self {
            sample_every,
            hold_until,
            q0,
            e_k_initial: f64::NAN,
            e_k_min: f64::INFINITY,
            k_cms_initial: k_cms0,
            object_drift: 0.0,
            rel_m: 0.0,
            rel_rad: 0.0,
            rel_hold_m: 0.0,
            rel_hold_rad: 0.0,
            excursion: 0.0,
            limit_ticks: 0,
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

    /// Records one tick at time `t` (the state the controller saw, before its update).
    pub fn tick(&mut self, t: f64, out: &ControlOutput) {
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
        self.excursion = self.excursion.max((out.q_cmd - self.q0).amax());
        self.limit_ticks += u64::from(d.limit_active);
        if em > TRACKING_WARNING_M && !self.warned_tracking {
            self.warned_tracking = true;
            self.warnings.push(format!(
                "t = {t:.3} s: relative pose error {:.2} mm: the trajectory may leave the workspace (DLS keeps running)",
                em * 1e3
            ));
        }
        if d.task_rank < 9 && !self.warned_rank {
            self.warned_rank = true;
            self.warnings.push(format!(
                "t = {t:.3} s: [J_1; J_R] lost rank ({}): singular configuration, damped least squares",
                d.task_rank
            ));
        }
        if d.task_scale < 1.0 && !self.warned_speed {
            self.warned_speed = true;
            self.warnings.push(format!(
                "t = {t:.3} s: the tasks alone exceed the joint speed cap; slowed by {:.2}",
                d.task_scale
            ));
        }
        if self.steps.is_multiple_of(self.sample_every) {
            self.series.t.push(t);
            self.series.e_k.push(d.e_k);
            self.series.k_cms1.push(out.k_cms[0]);
            self.series.k_cms2.push(out.k_cms[1]);
        }
        self.steps += 1;
    }
}

/// The final state a summary reports.
#[derive(Clone, Debug)]
pub struct FinalState {
    pub q: CellVector,
    pub k_joint: CellVector,
    pub k_cms: [f64; 2],
    pub k_c: Matrix6,
    pub e_k: f64,
}

/// Builds the summary from the accumulated metrics and the final state.
#[allow(clippy::too_many_arguments)]
pub fn build(
    scenario: &str,
    mode: Mode,
    plant: &'static str,
    rate_hz: f64,
    k_des: &Matrix6,
    m: &MetricsAccumulator,
    last: &FinalState,
    error: Option<String>,
    wall_time_s: f64,
) -> Summary {
    let duration_s = m.steps as f64 / rate_hz;
    Summary {
        scenario: scenario.to_owned(),
        mode,
        plant,
        duration_s,
        control_rate_hz: rate_hz,
        e_k_initial: m.e_k_initial,
        e_k_final: last.e_k,
        e_k_min: m.e_k_min.min(last.e_k),
        k_cms_initial: m.k_cms_initial,
        k_cms_final: last.k_cms,
        q_a_final: last.q.iter().take(ARM_DOF).copied().collect(),
        q_b_final: last.q.iter().skip(ARM_DOF).copied().collect(),
        k_joint_final: last.k_joint.iter().copied().collect(),
        k_c_final: rows(&last.k_c),
        k_des: rows(k_des),
        object_position_drift_m: m.object_drift,
        relative_pose_error_m: m.rel_m,
        relative_pose_error_rad: m.rel_rad,
        relative_pose_error_hold_m: m.rel_hold_m,
        relative_pose_error_hold_rad: m.rel_hold_rad,
        max_joint_excursion_rad: m.excursion,
        joint_limit_active_fraction: if m.steps > 0 {
            m.limit_ticks as f64 / m.steps as f64
        } else {
            0.0
        },
        steps: m.steps,
        warnings: m.warnings.clone(),
        error,
        time_series: m.series.clone(),
        physics: None,
        timing: Timing {
            wall_time_s,
            real_time_factor: if wall_time_s > 0.0 {
                duration_s / wall_time_s
            } else {
                0.0
            },
        },
    }
}
