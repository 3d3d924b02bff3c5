//! The `cdsim` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use cdsim::inspect::InspectReport;
use cdsim::scenario::Scenario;
use cdsim_controller::{ARM_DOF, ArmVector, CELL_DOF, CellVector, dual_arm, validate};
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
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
