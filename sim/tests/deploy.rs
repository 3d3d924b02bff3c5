//! The cluster files under deploy/, run here as far as a machine without a cluster allows: the
//! Slurm job-array script as three local "array tasks" (the environment Slurm gives them), then
//! `cdsim sweep merge`. (The Kubernetes Job manifest is checked against its schema by `.ci/run`.)

use std::process::Command;

use cdsim::studies::sweep::table::read_records;

mod common;
use common::assets;

#[test]
fn the_slurm_array_script_shards_the_sweep_and_the_shards_merge_whole() {
    let dir = tempfile::tempdir().unwrap();
    let script = assets().join("../deploy/slurm/sweep.sbatch");
    let out = dir.path().join("smoke");
    let tasks: Vec<_> = (0..3)
        .map(|i| {
            Command::new("bash")
                .arg(&script)
                .env("CDSIM", env!("CARGO_BIN_EXE_cdsim"))
                .env("SWEEP", assets().join("sweeps/smoke.toml"))
                .env("OUT", &out)
                .env("SLURM_ARRAY_TASK_ID", (10 + i).to_string())
                .env("SLURM_ARRAY_TASK_MIN", "10")
                .env("SLURM_ARRAY_TASK_COUNT", "3")
                .env("SLURM_CPUS_PER_TASK", "1")
                .spawn()
                .unwrap()
        })
        .collect();
    for mut t in tasks {
        assert!(t.wait().unwrap().success());
    }
    for i in 0..3 {
        let cases: Vec<usize> =
            read_records(&out.join(format!("shard-{}/summaries.jsonl", 10 + i)))
                .unwrap()
                .iter()
                .map(|r| r.case)
                .collect();
        let mut cases = cases;
        cases.sort();
        let expected: Vec<usize> = (0..8).filter(|c| c % 3 == i).collect();
        assert_eq!(cases, expected, "task {}", 10 + i);
    }
    let merged = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args(["sweep", "merge"])
        .args((10..13).map(|i| out.join(format!("shard-{i}"))))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        merged.status.success(),
        "{}",
        String::from_utf8_lossy(&merged.stderr)
    );
    let rows = read_records(&out.join("summaries.jsonl")).unwrap();
    assert_eq!(
        rows.iter().map(|r| r.case).collect::<Vec<_>>(),
        (0..8).collect::<Vec<_>>()
    );
    assert!(out.join("results.parquet").exists() && out.join("results.csv").exists());
    // Outside an array task the script says what it needs.
    let bare = Command::new("bash")
        .arg(&script)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(!bare.status.success());
    assert!(String::from_utf8_lossy(&bare.stderr).contains("Slurm array task"));
}
