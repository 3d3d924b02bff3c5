//! The `cdsim` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use cdsim::baseline;
use cdsim::inspect::InspectReport;
use cdsim::record::{Recorder, RecorderOptions, SceneState};
use cdsim::run::{KinematicPlant, Run};
use cdsim::scenario::Scenario;
use cdsim_controller::controller::Mode;
use cdsim_controller::{ARM_DOF, ArmVector, CELL_DOF, CellVector, dual_arm, validate};
use clap::{Parser, Subcommand, ValueEnum};

#[derive(Parser)]
#[command(
    name = "cdsim",
    version,
    about = "Dual-arm CDS/CMS stiffness control testbed"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Controller mode on the command line.
#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    /// The paper: CMS and CDS together.
    #[value(name = "cds_cms")]
    CdsCms,
    /// Common mode stiffness only (no null-space motion).
    #[value(name = "cms_only")]
    CmsOnly,
    /// Constant joint stiffness.
    #[value(name = "fixed")]
    Fixed,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::CdsCms => Mode::CdsCms,
            ModeArg::CmsOnly => Mode::CmsOnly,
            ModeArg::Fixed => Mode::Fixed,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario in closed loop and summarise it.
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Integrate the commanded joint velocities exactly instead of simulating physics.
        #[arg(long)]
        kinematic: bool,
        /// Controller mode (overrides the scenario's `controller.mode`).
        #[arg(long, value_enum)]
        mode: Option<ModeArg>,
        /// Write the summary JSON here.
        #[arg(long)]
        summary: Option<PathBuf>,
        /// Write the Rerun recording here (default: next to the summary, else out/<name>.rrd).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Do not record.
        #[arg(long, conflicts_with = "out")]
        no_record: bool,
        /// Recording rate of poses, ellipsoids and metrics (Hz).
        #[arg(long, default_value_t = 100.0)]
        record_rate: f64,
        /// Record contacts and forces at every control tick.
        #[arg(long)]
        record_forces_every_step: bool,
    },
    /// Measure the realised relative stiffness in the physics and compare it with Eq. 3.
    ProbeStiffness {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Freeze the controller's commands at this time of the run (s); the peg must be out of
        /// contact then.
        #[arg(long, default_value_t = 0.0)]
        at_time: f64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Rewrite the contact-force baselines of scenarios from fresh physics runs.
    Bless {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Modes to bless (default: all three).
        #[arg(long, value_enum)]
        mode: Vec<ModeArg>,
    },
    /// Compare fresh physics runs with their baselines; exit ≠ 0 on any difference past tolerance.
    Check {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Modes to check (default: every mode in the baseline).
        #[arg(long, value_enum)]
        mode: Vec<ModeArg>,
    },
    /// The paper's claim made physical: cds_cms vs cms_only vs fixed (same trace) as a table.
    Compare {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
    /// Print the kinematic and stiffness state of the cell (poses, J_rel, K_c, ellipses).
    Inspect {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Arm A joint angles, 7 values in rad (default: the scenario's q_init).
        #[arg(long, num_args = 1.., value_delimiter = ',', allow_negative_numbers = true)]
        q_a: Option<Vec<f64>>,
        /// Arm B joint angles, 7 values in rad.
        #[arg(long, num_args = 1.., value_delimiter = ',', allow_negative_numbers = true)]
        q_b: Option<Vec<f64>>,
        /// Joint stiffness of both arms, 14 values in N·m/rad (arm A then arm B).
        #[arg(long, num_args = 1.., value_delimiter = ',', allow_negative_numbers = true)]
        k_joint: Option<Vec<f64>>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

fn arm_override(field: &str, values: Option<Vec<f64>>, default: ArmVector) -> Result<ArmVector> {
    match values {
        None => Ok(default),
        Some(v) => {
            validate::length(field, &v, ARM_DOF)?;
            validate::finite(field, &v)?;
            Ok(ArmVector::from_column_slice(&v))
        }
    }
}

fn inspect(
    path: PathBuf,
    q_a: Option<Vec<f64>>,
    q_b: Option<Vec<f64>>,
    k_joint: Option<Vec<f64>>,
    json: bool,
) -> Result<()> {
    let scenario = Scenario::load(&path)?;
    let cell = scenario.cell()?;
    let (qa0, qb0) = dual_arm::split(&scenario.q_init());
    let q = dual_arm::join(
        &arm_override("--q-a", q_a, qa0)?,
        &arm_override("--q-b", q_b, qb0)?,
    );
    let k = match k_joint {
        None => scenario.joint_stiffness(),
        Some(v) => {
            validate::length("--k-joint", &v, CELL_DOF)?;
            validate::positive("--k-joint", &v)?;
            CellVector::from_column_slice(&v)
        }
    };
    let report = InspectReport::new(&scenario, &cell, &q, &k)
        .with_context(|| format!("{}: cannot map the joint stiffness", path.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
    }
    Ok(())
}

/// Recording options of `cdsim run`.
struct RecordArgs {
    out: Option<PathBuf>,
    no_record: bool,
    rate: f64,
    forces_every_step: bool,
}

fn run(
    path: PathBuf,
    kinematic: bool,
    mode: Option<ModeArg>,
    summary_path: Option<PathBuf>,
    rec: RecordArgs,
) -> Result<()> {
    let scenario = Scenario::load(&path)?;
    let mut run = Run::new(scenario, mode.map(Mode::from))?;
    let rrd = (!rec.no_record).then(|| {
        rec.out.clone().unwrap_or_else(|| match &summary_path {
            Some(s) => s.with_extension("rrd"),
            None => PathBuf::from("out").join(format!("{}.rrd", run.scenario.spec.name)),
        })
    });
    if !(rec.rate > 0.0 && rec.rate.is_finite()) {
        anyhow::bail!("--record-rate must be > 0, got {}", rec.rate);
    }
    let mut recorder = match &rrd {
        None => None,
        Some(p) => Some(Recorder::create(
            p,
            &run.scenario,
            1.0 / run.controller.config().dt,
            run.k_desired,
            RecorderOptions {
                rate_hz: rec.rate,
                forces_every_step: rec.forces_every_step,
                ..Default::default()
            },
        )?),
    };
    let summary = if kinematic {
        let mut plant = KinematicPlant::new(*run.controller.q_ref());
        let cell = run.controller.cell().clone();
        run.execute(&mut plant, |step, t, out, _| {
            if let Some(r) = recorder.as_mut().filter(|r| r.wants(step)) {
                let _ = r.tick(
                    step,
                    t,
                    out,
                    &SceneState::from_kinematics(&cell, &out.q_cmd),
                );
            }
        })
    } else {
        let steps = run.steps;
        let bar = indicatif::ProgressBar::new(steps);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {msg}").expect("static template"),
        );
        let started = std::time::Instant::now();
        let summary = cdsim::physics::simulate(&mut run, |step, t, out, p| {
            if step % 100 == 0 {
                bar.set_position(step);
                let wall = started.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!("t = {t:.2} s, {:.2}× real time", t / wall));
            }
            if let Some(r) = recorder.as_mut().filter(|r| r.wants(step)) {
                let _ = r.tick(step, t, out, &SceneState::from_physics(p));
            }
        })
        .with_context(|| format!("{}: cannot build the physics world", path.display()))?;
        bar.finish_and_clear();
        summary
    };
    if let Some(mut r) = recorder {
        let (step, t) = (summary.steps, summary.duration_s);
        let last = run.final_state();
        let s = run.controller.cell().state(&last.q);
        r.final_state(
            step,
            t,
            last.e_k,
            &last.k_c,
            &s.t_world_obj,
            &s.t_world_tool,
        )?;
        for w in &summary.warnings {
            r.event(step, t, "WARN", w);
        }
        if let Some(e) = &summary.error {
            r.event(step, t, "ERROR", e);
        }
        r.finish()?;
    }
    if let Some(p) = &summary_path {
        summary
            .write(p)
            .with_context(|| format!("cannot write the summary to {}", p.display()))?;
    }
    print!("{summary}");
    if let Some(p) = &rrd {
        println!("  {:<28} {}", "recording", p.display());
    }
    if let Some(e) = &summary.error {
        anyhow::bail!("{}: {e}", path.display());
    }
    Ok(())
}

const ALL_MODES: [Mode; 3] = [Mode::CdsCms, Mode::CmsOnly, Mode::Fixed];

fn mode_from_name(name: &str) -> Option<Mode> {
    ALL_MODES.into_iter().find(|m| m.name() == name)
}

fn bless(paths: Vec<PathBuf>, modes: Vec<ModeArg>) -> Result<()> {
    let modes: Vec<Mode> = if modes.is_empty() {
        ALL_MODES.to_vec()
    } else {
        modes.into_iter().map(Mode::from).collect()
    };
    for path in paths {
        let scenario = Scenario::load(&path)?;
        let name = scenario.spec.name.clone();
        let file = baseline::baseline_path(&path, &name);
        let old = baseline::load(&file, &path.display().to_string()).ok();
        let mut new = baseline::BaselineFile {
            format: baseline::FORMAT,
            scenario: name.clone(),
            rapier_version: rapier3d::VERSION.into(),
            settings: serde_json::to_value(&scenario.spec)?,
            modes: old.as_ref().map(|o| o.modes.clone()).unwrap_or_default(),
        };
        for &mode in &modes {
            let summary = baseline::run_physics(&scenario, mode)?;
            let entry = baseline::mode_baseline(&summary);
            match old.as_ref().and_then(|o| o.modes.get(mode.name())) {
                Some(prev) => {
                    let rows = baseline::compare(mode, prev, &summary);
                    let changed: Vec<_> = rows
                        .into_iter()
                        .filter(|r| r.now.to_bits() != r.baseline.to_bits())
                        .collect();
                    if changed.is_empty() {
                        println!("{name} {}: unchanged", mode.name());
                    } else {
                        println!("{name} {}: changed", mode.name());
                        print!("{}", baseline::table(&changed));
                    }
                }
                None => println!("{name} {}: new baseline", mode.name()),
            }
            new.modes.insert(mode.name().into(), entry);
        }
        if let Some(dir) = file.parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(&file, serde_json::to_string_pretty(&new)? + "\n")
            .with_context(|| format!("cannot write {}", file.display()))?;
        println!("wrote {}", file.display());
    }
    Ok(())
}

fn check(paths: Vec<PathBuf>, modes: Vec<ModeArg>) -> Result<()> {
    let mut failed = Vec::new();
    for path in paths {
        let scenario = Scenario::load(&path)?;
        let name = scenario.spec.name.clone();
        let file = baseline::baseline_path(&path, &name);
        let base = baseline::load(&file, &path.display().to_string())?;
        let wanted: Vec<Mode> = if modes.is_empty() {
            base.modes
                .keys()
                .filter_map(|k| mode_from_name(k))
                .collect()
        } else {
            modes.iter().map(|m| Mode::from(*m)).collect()
        };
        for mode in wanted {
            let entry = base.modes.get(mode.name()).ok_or_else(|| {
                baseline::BaselineError::MissingMode {
                    path: file.clone(),
                    scenario: path.display().to_string(),
                    mode: mode.name().into(),
                }
            })?;
            let summary = baseline::run_physics(&scenario, mode)?;
            let rows = baseline::compare(mode, entry, &summary);
            let bad = rows.iter().filter(|r| !r.pass).count();
            println!(
                "{name} {}: {}",
                mode.name(),
                if bad == 0 {
                    "ok".to_string()
                } else {
                    format!("{bad} metric(s) past tolerance")
                }
            );
            if bad > 0 {
                print!("{}", baseline::table(&rows));
                failed.push(format!("{name} {}", mode.name()));
            }
        }
    }
    if !failed.is_empty() {
        anyhow::bail!("contact-force regression in {}", failed.join(", "));
    }
    Ok(())
}

fn compare(paths: Vec<PathBuf>) -> Result<()> {
    println!(
        "| scenario | mode | e_K final | success | time to insert (s) | peak lateral force (N) |"
    );
    println!("|---|---|---|---|---|---|");
    for path in paths {
        let scenario = Scenario::load(&path)?;
        let runs = [
            ("cds_cms", scenario.clone(), Mode::CdsCms),
            ("cms_only", scenario.clone(), Mode::CmsOnly),
            (
                "fixed (same trace)",
                baseline::same_trace_fixed(&scenario)?,
                Mode::Fixed,
            ),
        ];
        for (label, s, mode) in runs {
            let r = baseline::run_physics(&s, mode)?;
            let p = r.physics.clone().unwrap_or_default();
            println!(
                "| {} | {label} | {:.1} % | {} | {} | {:.2} |",
                scenario.spec.name,
                100.0 * r.e_k_final,
                if p.success { "yes" } else { "no" },
                p.time_to_insert_s.map_or("—".into(), |t| format!("{t:.3}")),
                p.peak_lateral_force_n
            );
        }
    }
    Ok(())
}

fn probe(path: PathBuf, at_time: f64, json: bool) -> Result<()> {
    let scenario = Scenario::load(&path)?;
    let r = cdsim::physics::probe::probe_stiffness(&scenario, at_time, &Default::default())?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    let show = |name: &str, m: &[Vec<f64>]| {
        println!("{name}:");
        for row in m {
            println!(
                "  {}",
                row.iter().map(|v| format!("{v:>10.2}")).collect::<String>()
            );
        }
    };
    println!(
        "{} at t = {} s (rows/cols [x y z rx ry rz] of Σ_obj)",
        r.scenario, r.at_time_s
    );
    show("K_meas (physics)", &r.k_meas);
    show("K_c (Eq. 3)", &r.k_c);
    println!(
        "‖K_meas − K_c‖_F / ‖K_c‖_F = {:.2} %   (asymmetry of K_meas {:.2} %)",
        100.0 * r.relative_error,
        100.0 * r.asymmetry
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            kinematic,
            mode,
            summary,
            out,
            no_record,
            record_rate,
            record_forces_every_step,
        } => run(
            scenario,
            kinematic,
            mode,
            summary,
            RecordArgs {
                out,
                no_record,
                rate: record_rate,
                forces_every_step: record_forces_every_step,
            },
        ),
        Command::Bless { scenarios, mode } => bless(scenarios, mode),
        Command::Check { scenarios, mode } => check(scenarios, mode),
        Command::Compare { scenarios } => compare(scenarios),
        Command::ProbeStiffness {
            scenario,
            at_time,
            json,
        } => probe(scenario, at_time, json),
        Command::Inspect {
            scenario,
            q_a,
            q_b,
            k_joint,
            json,
        } => inspect(scenario, q_a, q_b, k_joint, json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
