//! The `cdsim` command line: parses the arguments and calls the library. [`main_with`] is the
//! whole CLI for a binary that registers its own controller kinds (`examples/own_controller`).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::record::RecorderOptions;
use crate::run::{PlantKind, Registration, Registry, RunJob};
use crate::scenario::Scenario;
use crate::studies::baseline;
use crate::studies::converge::{Knob, Study};
use crate::studies::inspect::{InspectReport, Overrides};
use anyhow::Result;
use cdsim_controller::controller::Mode;
use clap::{Parser, Subcommand};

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

#[derive(Subcommand)]
enum Command {
    /// Run a scenario in closed loop and summarise it.
    Run(RunArgs),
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
    /// Solve both arms' start postures for the scenario's frames (IK, the largest joint-limit
    /// margin free of collision) and print them as TOML, or write them into the file.
    Place(PlaceArgs),
    /// Rewrite the contact-force baselines of scenarios from fresh physics runs.
    Bless {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Modes to bless (default: all three).
        #[arg(long)]
        mode: Vec<Mode>,
    },
    /// Compare fresh physics runs with their baselines; exit ≠ 0 on any difference past tolerance.
    Check {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Modes to check (default: every mode in the baseline).
        #[arg(long)]
        mode: Vec<Mode>,
        /// The baseline file (default: assets/baselines/<name>.json; one scenario only).
        #[arg(long)]
        baseline: Option<PathBuf>,
        /// Also write a JUnit XML report here (a test case per metric per mode).
        #[arg(long)]
        junit: Option<PathBuf>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Check a scenario that differs from the one blessed (the fields are still named).
        #[arg(long)]
        allow_changed_scenario: bool,
    },
    /// The paper's claim made physical: cds_cms vs cms_only vs fixed (same trace) as a table.
    Compare {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Also write each run's summary JSON into this folder.
        #[arg(long)]
        summaries: Option<PathBuf>,
    },
    /// How the contact metrics move with the physics' resolution (tick rate, substeps, friction's
    /// solver passes, prediction distance, active-contact distance, contact stiffness), one
    /// setting at a time, each against its finest value; a setting given without a list
    /// (`--substeps`) is left out.
    Converge(ConvergeArgs),
    /// Run a scenario over a grid and random draws of its fields, every case in the physics on
    /// all cores; `cdsim sweep merge` joins shards.
    #[command(args_conflicts_with_subcommands = true)]
    Sweep {
        #[command(subcommand)]
        action: Option<SweepAction>,
        #[command(flatten)]
        args: Option<SweepArgs>,
    },
    /// The smallest e_K the cell reaches with every joint within a budget of its start, the task
    /// held (offline, multi-start Nelder–Mead): the bound for the online controller's front.
    OptimisePosture {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Largest change of any joint from its start (degrees).
        #[arg(long)]
        budget: f64,
        /// Optimisation starts (the start posture, then seeded random ones).
        #[arg(long, default_value_t = 12)]
        starts: usize,
        /// Seed of the random starts.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Also write the scenario with the optimum as its start (q_init, joint_stiffness) here.
        #[arg(long)]
        write_start: Option<PathBuf>,
    },
    /// Plot a sweep's results (DIR/plots/*.png and *.svg); with --front, the naturalness front
    /// of several posture sweeps (assets/sweeps/posture_front_*.toml) in one picture.
    Plot {
        /// Sweep output folders (one, or one per experiment with --front).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Draw e_K against posture change into FRONT.png and FRONT.svg.
        #[arg(long)]
        front: Option<PathBuf>,
        /// With --front: use the base scenario stored in each DIR/sweep.json even when the file
        /// has changed since the sweep ran.
        #[arg(long)]
        use_stored: bool,
    },
    /// One physics run as figures (the paper's Fig. 6 and 5/8/9, forces, depth with its events)
    /// and an index.html with the summary and the paper's values, for review and CI artifacts.
    Report {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output folder (index.html, summary.json, *.png, *.svg).
        #[arg(long)]
        out: PathBuf,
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

#[derive(clap::Args)]
struct RunArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Integrate the commanded joint velocities exactly instead of simulating physics.
    #[arg(long)]
    kinematic: bool,
    /// Controller mode (overrides the scenario's `controller.mode`): cds_cms, cms_only, fixed.
    #[arg(long)]
    mode: Option<Mode>,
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
    /// Refuse a run estimated above this many minutes of compute (the estimate is printed
    /// by `cdsim inspect`).
    #[arg(long, default_value_t = crate::run::cost::DEFAULT_MAX_MINUTES)]
    max_minutes: f64,
}

#[derive(clap::Args)]
struct ConvergeArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Loop tick rates to try, Hz (`controller.rate_hz`: the physics' step and the
    /// controller's period; the last is the reference).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_values_t = Study::default_values(Knob::TickRate))]
    rate_hz: Vec<f64>,
    /// Substeps per control tick to try (the last is the reference).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_values_t = Study::default_values(Knob::Substeps))]
    substeps: Vec<f64>,
    /// The solver's unbiased passes per physics step to try (`physics.stabilization_iterations`,
    /// the passes that solve friction; the last is the reference).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_values_t = Study::default_values(Knob::StabilizationIterations))]
    stabilization: Vec<f64>,
    /// Contact prediction distances to try, m (the last is the reference).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_values_t = Study::default_values(Knob::PredictionDistance))]
    prediction: Vec<f64>,
    /// Distances within which a contact always reaches the solver, m (the last, the
    /// prediction distance, keeps every contact: the reference).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_values_t = Study::default_values(Knob::ActiveContactDistance))]
    active_contact: Vec<f64>,
    /// Contact natural frequencies to try, Hz (the last is the reference).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_values_t = Study::default_values(Knob::ContactFrequency))]
    contact_hz: Vec<f64>,
    /// Also write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(clap::Args)]
struct SweepArgs {
    /// Sweep file (TOML).
    file: PathBuf,
    /// Output folder: results.parquet, results.csv, summaries.jsonl, sweep.json (re-running
    /// into it resumes).
    #[arg(long)]
    out: PathBuf,
    /// Run every N-th case from I (0 ≤ I < N). Without it, a Slurm array task or a Kubernetes
    /// Indexed Job shards itself from its environment.
    #[arg(long)]
    shard: Option<String>,
    /// The number of shards when only the index comes from the environment (a Kubernetes
    /// Indexed Job's `completions`).
    #[arg(long)]
    shards: Option<usize>,
    /// Worker threads (default: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Which cases keep a recording in OUT/rrd/.
    #[arg(long, value_enum, default_value_t = crate::studies::sweep::Recordings::None)]
    record: crate::studies::sweep::Recordings,
    /// Refuse, before any runs, a case estimated above this many minutes (as `cdsim run`).
    #[arg(long, default_value_t = crate::run::cost::DEFAULT_MAX_MINUTES)]
    max_minutes: f64,
    /// Resume OUT with the sweep and base text stored in OUT/sweep.json when the files have
    /// changed since it was started.
    #[arg(long)]
    use_stored: bool,
}

#[derive(Subcommand)]
enum SweepAction {
    /// Join the outputs of a sweep's shards into one table.
    Merge {
        /// Shard output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the merged table goes.
        #[arg(long)]
        out: PathBuf,
    },
}

fn sweep(args: SweepArgs, registry: &Registry) -> Result<()> {
    use crate::studies::sweep::{self, Shard, SweepOptions};
    let shard = match &args.shard {
        Some(s) => Shard::parse(s).map_err(anyhow::Error::msg)?,
        None => Shard::from_env(|k| std::env::var(k).ok(), args.shards)
            .map_err(anyhow::Error::msg)?
            .unwrap_or(Shard::ALL),
    };
    let manifest_path = args.out.join("sweep.json");
    let loaded = if args.use_stored && manifest_path.exists() {
        let m = sweep::read_manifest(&manifest_path)?;
        for f in m.changed_files() {
            eprintln!(
                "{}: changed since {} was started; resuming with the text stored in {}",
                f.display(),
                args.out.display(),
                manifest_path.display()
            );
        }
        m.sweep()?
    } else {
        sweep::Sweep::load(&args.file)?
    };
    registry.admit(&loaded.base)?;
    eprintln!(
        "{}: {} cases; shard {}/{}",
        args.file.display(),
        loaded.len(),
        shard.index,
        shard.count
    );
    let report = sweep::run(
        &loaded,
        &SweepOptions {
            out: args.out.clone(),
            shard,
            threads: args.threads,
            recordings: args.record,
            progress: true,
            registry: registry.clone(),
            max_minutes: args.max_minutes,
        },
    )?;
    emit(&format!(
        "{} cases in this shard: {} resumed, {} run now, {} failed (insertion or run) in {:.1} s\nresults: {}\n",
        report.cases_in_shard,
        report.resumed,
        report.ran,
        report.failed,
        report.wall_time_s,
        args.out.display()
    ))?;
    if let Some(signal) = report.interrupted {
        return Err(anyhow::Error::new(Interrupted(
            signal.exit_code(),
            format!(
                "{}: interrupted; the finished cases are kept, run the same command to resume",
                args.file.display()
            ),
        )));
    }
    Ok(())
}

fn dispatch(command: Command, registry: &Registry) -> Result<()> {
    match command {
        Command::Run(args) => run(args, registry),
        Command::ProbeStiffness {
            scenario,
            at_time,
            json,
        } => {
            let s = registry.load(&scenario)?;
            let r = crate::studies::probe::probe_stiffness(&s, at_time, &Default::default())?;
            print(&r, json)
        }
        Command::Bless { scenarios, mode } => Ok(baseline::bless(
            &scenarios,
            &mode,
            registry,
            &mut std::io::stdout(),
        )?),
        Command::Check {
            scenarios,
            mode,
            baseline,
            junit,
            json,
            allow_changed_scenario,
        } => {
            let opts = baseline::CheckOptions {
                modes: mode,
                baseline,
                junit,
                json,
                allow_changed_scenario,
            };
            baseline::check(&scenarios, &opts, registry, &mut std::io::stdout())?;
            Ok(())
        }
        Command::Compare {
            scenarios,
            summaries,
        } => Ok(crate::studies::compare::compare_modes(
            &scenarios,
            summaries.as_deref(),
            registry,
            &mut std::io::stdout(),
        )?),
        Command::Converge(args) => converge(&registry.load(&args.scenario)?, args),
        Command::Sweep { action, args } => match (action, args) {
            (Some(SweepAction::Merge { dirs, out }), _) => merge(&dirs, &out),
            (None, Some(args)) => sweep(args, registry),
            (None, None) => anyhow::bail!("cdsim sweep FILE --out DIR, or cdsim sweep merge"),
        },
        Command::OptimisePosture {
            scenario,
            budget,
            starts,
            seed,
            json,
            write_start,
        } => {
            let s = registry.load(&scenario)?;
            optimise(&s, budget, starts, seed, json, write_start)
        }
        Command::Plot {
            dirs,
            front,
            use_stored,
        } => plot(&dirs, front.as_ref(), use_stored),
        Command::Report { scenario, out } => report(&registry.load(&scenario)?, &out),
        Command::Place(args) => place(&args, registry),
        Command::Inspect {
            scenario,
            q_a,
            q_b,
            k_joint,
            json,
        } => {
            let s = registry.load(&scenario)?;
            let report = InspectReport::of(&s, &Overrides { q_a, q_b, k_joint })?;
            print(&report, json)
        }
    }
}

/// `cdsim place`'s arguments.
#[derive(clap::Args, Debug)]
struct PlaceArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Distance of the peg tip from the hole mouth along the hole axis (m).
    #[arg(long, default_value_t = 0.02)]
    approach: f64,
    /// IK starts per arm.
    #[arg(long, default_value_t = 300)]
    starts: usize,
    /// Replace both arms' q_init in the scenario file (its comments kept).
    #[arg(long)]
    write: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// `cdsim place`: the postures printed, and written into the file with `--write`.
fn place(a: &PlaceArgs, registry: &Registry) -> Result<()> {
    let (scenario, approach) = (a.scenario.as_path(), a.approach);
    if !(approach.is_finite() && approach >= 0.0) {
        anyhow::bail!("--approach must be finite and ≥ 0 m, got {approach}");
    }
    // Its q_init is what this command solves, so the start is not checked as a run's; the
    // controller kind and its table are (another kind's constructor checks its table; the
    // paper's controller plans from the start, which is not there yet).
    let s = Scenario::load_to_place(scenario)?;
    if s.spec().controller.kind == crate::run::PaperController::NAME {
        registry.check(&s)?;
    } else {
        registry.build(&s, None)?;
    }
    let opts = crate::studies::place::PlaceOptions {
        approach,
        starts: a.starts.max(1),
        ..Default::default()
    };
    let p = crate::studies::place::place(&s, &opts)?;
    if a.write {
        let text = std::fs::read_to_string(scenario)
            .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", scenario.display()))?;
        let new = crate::studies::place::write_into(&text, &p)
            .map_err(|e| anyhow::anyhow!("{}: {e}", scenario.display()))?;
        // The written file must load as the scenario it claims to be.
        registry.admit(&Scenario::from_toml(&new, scenario)?)?;
        std::fs::write(scenario, new)
            .map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", scenario.display()))?;
    }
    print(&p, a.json)
}

/// `cdsim run`: the summary as text, then an error (with a signal's exit code) if the run
/// stopped early.
fn run(a: RunArgs, registry: &Registry) -> Result<()> {
    if !(a.record_rate > 0.0 && a.record_rate.is_finite()) {
        anyhow::bail!("--record-rate must be > 0, got {}", a.record_rate);
    }
    if a.max_minutes.is_nan() || a.max_minutes <= 0.0 {
        anyhow::bail!("--max-minutes must be > 0, got {}", a.max_minutes);
    }
    let loaded = registry.load(&a.scenario)?;
    let recording = (!a.no_record).then(|| {
        a.out
            .unwrap_or_else(|| RunJob::default_recording(a.summary.as_ref(), &loaded))
    });
    let job = RunJob {
        plant: if a.kinematic {
            PlantKind::Kinematic
        } else {
            PlantKind::Physics
        },
        mode: a.mode,
        summary: a.summary,
        recording: recording.clone(),
        recorder: RecorderOptions {
            rate_hz: a.record_rate,
            forces_every_step: a.record_forces_every_step,
            ..Default::default()
        },
        progress: !a.kinematic,
        interruptible: true,
        max_minutes: a.max_minutes,
        registry: Some(registry),
        ..Default::default()
    };
    let s = job.execute(&loaded)?;
    let mut text = s.to_string();
    if let Some(p) = &recording {
        text.push_str(&format!("  {:<28} {}\n", "recording", p.display()));
    }
    emit(&text)?;
    if let Some(e) = s.stop.error() {
        let message = format!("{}: {e}", a.scenario.display());
        if let Some(signal) = s.stop.signal() {
            // 128 + the signal, as a shell reports a process it killed.
            return Err(anyhow::Error::new(Interrupted(signal.exit_code(), message)));
        }
        anyhow::bail!(message);
    }
    Ok(())
}

/// A report as pretty JSON or as its text.
fn print<T: serde::Serialize + std::fmt::Display>(report: &T, json: bool) -> Result<()> {
    if json {
        emit(&(serde_json::to_string_pretty(report)? + "\n"))?;
    } else {
        emit(&report.to_string())?;
    }
    Ok(())
}

/// `cdsim converge`: the settings given (an empty list is left out), each against its finest.
fn converge(s: &Scenario, a: ConvergeArgs) -> Result<()> {
    let axes = [
        (Knob::TickRate, a.rate_hz),
        (Knob::Substeps, a.substeps),
        (Knob::StabilizationIterations, a.stabilization),
        (Knob::PredictionDistance, a.prediction),
        (Knob::ActiveContactDistance, a.active_contact),
        (Knob::ContactFrequency, a.contact_hz),
    ];
    let study = Study {
        axes: axes.into_iter().filter(|(_, v)| !v.is_empty()).collect(),
    };
    crate::studies::converge::run(s, &study, &mut std::io::stdout(), a.json.as_deref())?;
    Ok(())
}

/// `cdsim report`: the page and how long it took.
fn report(s: &Scenario, out: &std::path::Path) -> Result<()> {
    let t0 = std::time::Instant::now();
    let r = crate::studies::report::report(s, out)?;
    emit(&format!(
        "{} ({} figures, {:.1} s)\n",
        r.index.display(),
        r.figures.len(),
        t0.elapsed().as_secs_f64()
    ))?;
    Ok(())
}

fn merge(dirs: &[PathBuf], out: &std::path::Path) -> Result<()> {
    let (records, missing) = crate::studies::sweep::merge(dirs, out)?;
    emit(&format!(
        "{} cases merged into {}{}\n",
        records.len(),
        out.display(),
        if missing > 0 {
            format!(" ({missing} cases of the sweep are in none of the shards)")
        } else {
            String::new()
        }
    ))?;
    Ok(())
}

fn optimise(
    s: &Scenario,
    budget: f64,
    starts: usize,
    seed: u64,
    json: bool,
    write_start: Option<PathBuf>,
) -> Result<()> {
    let opt = crate::studies::optimise::optimise(s, budget, starts, seed)?;
    if let Some(p) = write_start {
        let text = crate::studies::optimise::as_start(s, &opt)?;
        std::fs::write(&p, text)
            .map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", p.display()))?;
    }
    print(&opt, json)?;
    if !opt.feasible {
        anyhow::bail!(
            "{}: --budget {}° is infeasible: the task's own motion moves a joint {:.2}° beyond it",
            s.path.display(),
            budget,
            opt.budget_excess_rad.to_degrees()
        );
    }
    Ok(())
}

fn plot(dirs: &[PathBuf], front: Option<&PathBuf>, use_stored: bool) -> Result<()> {
    let files = match (front, dirs) {
        (Some(stem), _) => crate::studies::plot::front(dirs, stem, use_stored)?,
        (None, [dir]) => {
            let plots = crate::studies::plot::plot_dir(dir)?;
            if let Some(note) = &plots.note {
                eprintln!("{}: {note}", dir.display());
            }
            plots.files
        }
        (None, _) => anyhow::bail!("cdsim plot DIR takes one folder (several with --front)"),
    };
    for p in files {
        emit(&format!("{}\n", p.display()))?;
    }
    Ok(())
}

/// A run stopped by a signal: the exit code, and what to say.
#[derive(Debug)]
struct Interrupted(u8, String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.1)
    }
}

impl std::error::Error for Interrupted {}

/// Prints to stdout without panicking on a closed pipe or a full disk.
fn emit(text: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()
}

/// Whether the error is stdout's reader having gone away (`cdsim … | head`): not worth a word.
fn closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        let io = c
            .downcast_ref::<std::io::Error>()
            .or(match c.downcast_ref::<crate::Error>() {
                Some(crate::Error::Io { cause, .. }) => Some(cause),
                _ => None,
            });
        io.is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The `cdsim` command line with the built-in controller kinds and `extra`: every command
/// (`run`, `check`, `sweep`, …) runs a scenario's `controller.kind` from them.
pub fn main_with(extra: &[Registration]) -> ExitCode {
    let registry = match Registry::with(extra) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    match dispatch(Cli::parse().command, &registry) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if closed_pipe(&e) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => {
            eprintln!("error: {e:#}");
            ExitCode::from(e.downcast_ref::<Interrupted>().map_or(1, |i| i.0))
        }
        Err(e) if matches!(e.downcast_ref(), Some(crate::Error::Regression { .. })) => {
            eprintln!("error: {e:#}");
            ExitCode::from(crate::Error::REGRESSION_EXIT)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
