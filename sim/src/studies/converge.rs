//! `cdsim converge`: how the contact metrics move with the physics' resolution. One setting is
//! varied at a time around the scenario's own (the loop's tick rate, physics substeps per tick,
//! the solver's friction passes per step, contact prediction distance, the distance within which
//! contacts always reach the solver, contact stiffness), every run in the physics with the
//! scenario's mode, and each metric is compared with the finest value of that setting (the
//! fastest tick, most substeps and passes, largest prediction and active distances, stiffest
//! contacts), the closest the engine gets to converged; each row also carries the two physical
//! checks of Eq. 3 at that setting (probe-stiffness, and the F/T at rest against K_c·Δx). The
//! defaults are chosen from this table (docs/physics.md).

use std::io::Write;
use std::time::Instant;

use cdsim_controller::controller::Mode;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::scenario::loaded::Scenario;
use crate::studies::baseline::run_physics;
use crate::studies::probe;

/// A setting of `[physics]` the study varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Knob {
    /// `controller.rate_hz`: the loop's tick, so the physics' step and the controller's period
    /// at once (a coarser tick is what a learning loop would buy speed with).
    TickRate,
    /// `physics.substeps`.
    Substeps,
    /// `physics.stabilization_iterations`: friction's passes per physics step.
    StabilizationIterations,
    /// `physics.prediction_distance` (m).
    PredictionDistance,
    /// `physics.active_contact_distance` (m); its finest value is the prediction distance,
    /// where every contact rapier finds reaches the solver.
    ActiveContactDistance,
    /// `physics.contact_frequency_hz`.
    ContactFrequency,
}

impl Knob {
    /// The scenario field.
    pub fn field(self) -> &'static str {
        match self {
            Knob::TickRate => "controller.rate_hz",
            Knob::Substeps => "physics.substeps",
            Knob::StabilizationIterations => "physics.stabilization_iterations",
            Knob::PredictionDistance => "physics.prediction_distance",
            Knob::ActiveContactDistance => "physics.active_contact_distance",
            Knob::ContactFrequency => "physics.contact_frequency_hz",
        }
    }

    /// `scenario` with this setting at `v`, checked.
    fn apply(self, scenario: &Scenario, v: f64) -> Result<Scenario> {
        let counted = matches!(self, Knob::Substeps | Knob::StabilizationIterations);
        if counted && !(v >= 1.0 && v.fract() == 0.0) {
            return Err(Error::Request {
                path: scenario.path.clone(),
                message: format!("{}: {v} is not a whole number ≥ 1", self.field()),
            });
        }
        scenario.edited(|s| match self {
            Knob::TickRate => s.controller.cds.rate_hz = v,
            Knob::Substeps => s.physics.substeps = v as usize,
            Knob::StabilizationIterations => s.physics.stabilization_iterations = v as usize,
            Knob::PredictionDistance => s.physics.prediction_distance = v,
            Knob::ActiveContactDistance => s.physics.active_contact_distance = v,
            Knob::ContactFrequency => s.physics.contact_frequency_hz = Some(v),
        })
    }
}

/// What the study runs: values per setting (each list ends with the finest).
#[derive(Clone, Debug)]
pub struct Study {
    pub axes: Vec<(Knob, Vec<f64>)>,
}

impl Default for Study {
    fn default() -> Self {
        Self {
            axes: vec![
                (Knob::TickRate, vec![250.0, 500.0, 1000.0, 2000.0, 4000.0]),
                (Knob::Substeps, vec![1.0, 2.0, 4.0, 8.0, 16.0]),
                (Knob::StabilizationIterations, vec![1.0, 2.0, 4.0, 8.0]),
                (Knob::PredictionDistance, vec![0.0005, 0.001, 0.002, 0.004]),
                (
                    Knob::ActiveContactDistance,
                    vec![0.000025, 0.00005, 0.0001, 0.0002, 0.0005],
                ),
                (Knob::ContactFrequency, vec![120.0, 240.0, 480.0, 960.0]),
            ],
        }
    }
}

impl Study {
    /// The default study's values of `knob` (the CLI's defaults; empty for a knob it leaves out).
    pub fn default_values(knob: Knob) -> Vec<f64> {
        Self::default()
            .axes
            .into_iter()
            .find(|(k, _)| *k == knob)
            .map(|(_, v)| v)
            .unwrap_or_default()
    }
}

/// The metrics of one run of the study.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub knob: Knob,
    pub value: f64,
    pub success: bool,
    pub peak_contact_force_n: f64,
    pub peak_lateral_force_n: f64,
    pub peak_axial_force_n: f64,
    pub mean_contact_force_n: f64,
    pub contact_impulse_ns: f64,
    pub time_to_insert_s: Option<f64>,
    /// Largest relative difference of the four forces and the impulse from the finest value.
    pub max_force_deviation: f64,
    /// `cdsim probe-stiffness`'s ‖K_meas − K_c‖_F / ‖K_c‖_F at the start.
    pub probe_error: f64,
    /// The F/T force at rest on the hole's bottom against K_c·Δx, relative
    /// ([`crate::studies::probe::pressed_on_the_bottom`]).
    pub pressed_error: f64,
    /// Wall-clock time of the run, s.
    pub wall_time_s: f64,
}

/// The head of the study's markdown table.
pub const HEADER: &str = "| setting | value | success | peak contact (N) | peak lateral (N) | peak axial (N) | mean (N) | impulse (N·s) | time to insert (s) | max force deviation | probe-stiffness error | F/T vs K_c·Δx | wall (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|";

impl Row {
    /// One run of `s` at `knob = value`: its contact metrics and the two probes of Eq. 3 (the
    /// force deviation is set once the setting's finest value has run).
    fn measure(s: &Scenario, mode: Mode, knob: Knob, value: f64) -> Result<Row> {
        let t0 = Instant::now();
        let p = run_physics(s, mode)?.physics.unwrap_or_default();
        let wall_time_s = t0.elapsed().as_secs_f64();
        let probe_error = probe::probe_stiffness(s, 0.0, &Default::default())?.relative_error;
        let pressed_error = probe::pressed_on_the_bottom(s)?.relative_error;
        Ok(Row {
            knob,
            value,
            success: p.success,
            peak_contact_force_n: p.peak_contact_force_n,
            peak_lateral_force_n: p.peak_lateral_force_n,
            peak_axial_force_n: p.peak_axial_force_n,
            mean_contact_force_n: p.mean_contact_force_n,
            contact_impulse_ns: p.contact_impulse_ns,
            time_to_insert_s: p.time_to_insert_s,
            max_force_deviation: f64::NAN,
            probe_error,
            pressed_error,
            wall_time_s,
        })
    }

    /// The row of the study's markdown table ([`HEADER`]).
    pub fn markdown(&self) -> String {
        let r = self;
        format!(
            "| `{}` | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.4} | {} | {:.1} % | {:.2} % | {:.2} % | {:.1} |",
            r.knob.field(),
            r.value,
            if r.success { "yes" } else { "no" },
            r.peak_contact_force_n,
            r.peak_lateral_force_n,
            r.peak_axial_force_n,
            r.mean_contact_force_n,
            r.contact_impulse_ns,
            r.time_to_insert_s.map_or("—".into(), |t| format!("{t:.3}")),
            100.0 * r.max_force_deviation,
            100.0 * r.probe_error,
            100.0 * r.pressed_error,
            r.wall_time_s
        )
    }

    fn forces(&self) -> [f64; 5] {
        [
            self.peak_contact_force_n,
            self.peak_lateral_force_n,
            self.peak_axial_force_n,
            self.mean_contact_force_n,
            self.contact_impulse_ns,
        ]
    }
}

/// Runs the study on `scenario`, printing each row as it is done and, with `json`, rewriting
/// that file with the rows so far after each run (a setting's deviations are `null` until its
/// finest value has run); returns all rows. Every value and the JSON path are checked before
/// the first run.
pub fn run(
    scenario: &Scenario,
    study: &Study,
    out: &mut dyn Write,
    json: Option<&std::path::Path>,
) -> Result<Vec<Row>> {
    let write_json = |rows: &[Row]| -> Result<()> {
        let Some(path) = json else { return Ok(()) };
        let text = serde_json::to_string_pretty(rows)
            .map_err(|e| Error::serialise(path, "the study's rows", e))?;
        crate::studies::sweep::table::write_atomically(path, (text + "\n").as_bytes())
    };
    let io = |cause| Error::Io {
        path: "stdout".into(),
        what: "cannot print",
        cause,
    };
    let mode = scenario.spec().controller.cds.mode;
    // Every value is checked before the first run.
    let variants: Vec<Vec<Scenario>> = study
        .axes
        .iter()
        .map(|(knob, values)| values.iter().map(|&v| knob.apply(scenario, v)).collect())
        .collect::<Result<_>>()?;
    for (knob, values) in &study.axes {
        if values.is_empty() {
            return Err(Error::Request {
                path: scenario.path.clone(),
                message: format!("{}: no value to try", knob.field()),
            });
        }
    }
    let mut rows = Vec::new();
    write_json(&rows)?;
    writeln!(out, "{HEADER}").map_err(io)?;

    let total: usize = study.axes.iter().map(|(_, v)| v.len()).sum();
    let mut done = 0;
    for ((knob, values), scenarios) in study.axes.iter().zip(&variants) {
        let mut axis = Vec::new();
        for (&v, s) in values.iter().zip(scenarios) {
            done += 1;
            // A line per run on stderr: a study is minutes long, the table's row waits for its
            // setting's finest value.
            eprintln!("converge: run {done}/{total}: {} = {v}", knob.field());
            axis.push(Row::measure(s, mode, *knob, v)?);
            write_json(&[&rows[..], &axis[..]].concat())?;
        }
        let finest = axis.last().map(Row::forces).unwrap_or_default();
        for r in &mut axis {
            r.max_force_deviation = r
                .forces()
                .iter()
                .zip(&finest)
                .map(|(a, b)| (a - b).abs() / b.abs().max(1e-9))
                .fold(0.0, f64::max);
            writeln!(out, "{}", r.markdown()).map_err(io)?;
        }
        rows.extend(axis);
        write_json(&rows)?;
    }
    Ok(rows)
}
