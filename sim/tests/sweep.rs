//! `cdsim sweep`: expansion of grids, variants and draws; every case checked before any runs;
//! resume after an interruption; numbers independent of the thread count; shards merged equal
//! to the unsharded run; the Parquet table read back by the parquet crate's own reader.

use std::path::{Path, PathBuf};
use std::process::Command;

use cdsim::studies::sweep::table::{CaseRecord, read_records};
use cdsim::studies::sweep::{self, ParamValue, Recordings, Shard, Sweep, SweepOptions};

mod common;
use common::{assets, fails_with};

fn smoke_text() -> String {
    std::fs::read_to_string(assets().join("sweeps/smoke.toml")).unwrap()
}

/// A sweep file in the shipped sweeps' folder (so `base` resolves), parsed from `text`.
fn sweep_of(text: &str) -> cdsim::Result<Sweep> {
    Sweep::from_toml(text, assets().join("sweeps/edited.toml"))
}

fn opts(out: &Path, threads: usize, shard: Shard) -> SweepOptions {
    SweepOptions {
        out: out.to_owned(),
        shard,
        threads,
        recordings: Recordings::None,
        progress: false,
        registry: Default::default(),
        max_minutes: cdsim::run::cost::DEFAULT_MAX_MINUTES,
    }
}

/// The records (as JSON) without what may differ between two runs of the same case: wall-clock
/// timing.
fn numbers(mut records: Vec<CaseRecord>) -> Vec<serde_json::Value> {
    records.sort_by_key(|r| r.case);
    records
        .iter()
        .map(|r| {
            let mut v = serde_json::to_value(r).unwrap();
            if let Some(serde_json::Value::Object(m)) = v.get_mut("summary") {
                m.remove("timing");
            }
            v
        })
        .collect()
}

fn number(p: &(String, ParamValue)) -> f64 {
    match p.1 {
        ParamValue::Number(x) => x,
        ParamValue::Text(_) => panic!("{} is not a number", p.0),
    }
}

#[test]
fn cases_are_variants_times_grid_times_samples_with_common_seeded_draws() {
    let text = smoke_text().replace("samples = 2", "samples = 3");
    let s = sweep_of(&text).unwrap();
    // 2 variants × 2 frictions × 3 samples, the sample innermost.
    assert_eq!(s.len(), 12);
    assert_eq!(
        s.param_names(),
        ["variant", "physics.friction", "task.hole_position_error[0]"]
    );
    let c7 = &s.case(7);
    assert_eq!(c7.params[0].1, ParamValue::Text("cms_only".into()));
    assert_eq!(number(&c7.params[1]), 0.2);
    // The values are in the case's scenario, next to the [set] ones.
    let case7 = &s.validate().unwrap()[7];
    assert_eq!(case7.spec().physics.friction, 0.2);
    assert_eq!(case7.spec().controller.cds.mode.name(), "cms_only");
    assert_eq!(case7.spec().task.duration, 2.0);
    let drawn = |c: usize| number(&s.case(c).params[2]);
    assert_eq!(case7.spec().task.hole_position_error[0], drawn(7));
    for c in 0..12 {
        let x = drawn(c);
        assert!((0.0..=0.001).contains(&x), "case {c}: {x}");
        // Draw j is the same at every variant and grid point.
        assert_eq!(x, drawn(c % 3));
    }
    assert!(drawn(0) != drawn(1) && drawn(1) != drawn(2));
    // Reproducible from the seed, and another seed draws other values.
    let again = sweep_of(&text).unwrap();
    assert_eq!(number(&again.case(5).params[2]), drawn(5));
    let other = sweep_of(&text.replace("seed = 3", "seed = 4")).unwrap();
    assert!(number(&other.case(0).params[2]) != drawn(0));
    assert!(s.validate().is_ok());
}

#[test]
fn a_bad_case_is_refused_before_any_case_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let bad = smoke_text().replace(
        "\"physics.friction\" = [0.2, 0.6]",
        "\"physics.friction\" = [0.2, -1.0]",
    );
    let s = sweep_of(&bad).unwrap();
    let e = sweep::run(&s, &opts(&out, 2, Shard::ALL))
        .unwrap_err()
        .to_string();
    // Case 2: the first variant's second friction, its first sample.
    for needle in ["edited.toml", "case 2", "physics.friction = -1", "friction"] {
        assert!(e.contains(needle), "`{needle}` not in: {e}");
    }
    assert!(!out.exists(), "something ran");
    // A path that is no field of the scenario, and one the sweep file cannot mean.
    let typo = smoke_text().replace("\"physics.friction\"", "\"physics.frction\"");
    let e = sweep_of(&typo).unwrap().validate().unwrap_err().to_string();
    assert!(e.contains("case 0") && e.contains("frction"), "{e}");
    let index = smoke_text().replace("hole_position_error[0]", "hole_position_error[5]");
    let e = sweep_of(&index).unwrap_err().to_string();
    assert!(e.contains("has 2 elements, no [5]"), "{e}");
    let unknown = smoke_text().replace("seed = 3", "sed = 3");
    let e = sweep_of(&unknown).unwrap_err().to_string();
    assert!(e.contains("unknown field `sed`"), "{e}");
}

#[test]
fn numbers_do_not_depend_on_the_thread_count_and_an_interrupted_sweep_resumes() {
    let s = sweep_of(&smoke_text()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    let r1 = sweep::run(&s, &opts(&one, 1, Shard::ALL)).unwrap();
    let r2 = sweep::run(&s, &opts(&two, 2, Shard::ALL)).unwrap();
    assert_eq!((r1.ran, r2.ran), (8, 8));
    let full = numbers(read_records(&one.join("summaries.jsonl")).unwrap());
    assert_eq!(
        full,
        numbers(read_records(&two.join("summaries.jsonl")).unwrap())
    );
    assert!(full.iter().all(|r| r["error"].is_null()));

    // Interrupted after three cases, the fourth cut off mid-line.
    let log = two.join("summaries.jsonl");
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let cut = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        &lines[3][..lines[3].len() / 2]
    );
    std::fs::write(&log, cut).unwrap();
    let r = sweep::run(&s, &opts(&two, 2, Shard::ALL)).unwrap();
    assert_eq!((r.resumed, r.ran), (3, 5));
    assert_eq!(full, numbers(read_records(&log).unwrap()));
    // Nothing left: a third run runs nothing.
    assert_eq!(sweep::run(&s, &opts(&two, 2, Shard::ALL)).unwrap().ran, 0);
    // The tables are rewritten from every finished case.
    let csv = std::fs::read_to_string(two.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8);

    // The same folder refuses the sweep file once changed (unless resumed from the stored
    // text), and another sweep file.
    let other = sweep_of(&smoke_text().replace("seed = 3", "seed = 9")).unwrap();
    let e = sweep::run(&other, &opts(&two, 2, Shard::ALL))
        .unwrap_err()
        .to_string();
    assert!(e.contains("changed") && e.contains("--use-stored"), "{e}");
    let elsewhere = Sweep::from_toml(
        &smoke_text().replace("seed = 3", "seed = 9"),
        assets().join("sweeps/elsewhere.toml"),
    )
    .unwrap();
    let e = sweep::run(&elsewhere, &opts(&two, 2, Shard::ALL))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("another sweep") && e.contains("elsewhere.toml"),
        "{e}"
    );
    // The stored text resumes (nothing left to run) wherever the folder is now.
    let moved = dir.path().join("moved");
    std::fs::rename(&two, &moved).unwrap();
    let stored = sweep::read_manifest(&moved.join("sweep.json"))
        .unwrap()
        .sweep()
        .unwrap();
    assert_eq!(
        sweep::run(&stored, &opts(&moved, 2, Shard::ALL))
            .unwrap()
            .ran,
        0
    );
}

#[test]
fn shards_run_as_three_processes_and_merged_equal_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = assets().join("sweeps/smoke.toml");
    let whole = dir.path().join("whole");
    let st = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--out",
            whole.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let shard_dir = |i: usize| dir.path().join(format!("shard-{i}"));
    let children: Vec<_> = (0..3)
        .map(|i| {
            Command::new(env!("CARGO_BIN_EXE_cdsim"))
                .args(["sweep", file.to_str().unwrap(), "--threads", "1"])
                .args(["--shard", &format!("{i}/3"), "--out"])
                .arg(shard_dir(i))
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let merged = dir.path().join("merged");
    let dirs: Vec<PathBuf> = (0..3).map(shard_dir).collect();
    let out = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args(["sweep", "merge"])
        .args(&dirs)
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = |d: &Path| numbers(read_records(&d.join("summaries.jsonl")).unwrap());
    assert_eq!(rows(&merged), rows(&whole));
    assert_eq!(rows(&merged).len(), 8);
    // Shard 1 of 3 ran cases 1, 4, 7.
    let cases: Vec<usize> = rows(&shard_dir(1))
        .iter()
        .map(|r| r["case"].as_u64().unwrap() as usize)
        .collect();
    assert_eq!(cases, [1, 4, 7]);

    // A shard of another sweep file, or twice the same shard, is refused.
    let manifest = shard_dir(2).join("sweep.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(&manifest, text.replace("seed = 3", "seed = 5")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args(["sweep", "merge"])
        .args(&dirs)
        .arg("--out")
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    fails_with(&out, &["shard-2", "different sweep file"]);
    let out = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args(["sweep", "merge"])
        .args([&dirs[0], &dirs[0]])
        .arg("--out")
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    fails_with(&out, &["shard-0", "is given twice"]);
    let copy = dir.path().join("copy-of-0");
    std::fs::create_dir(&copy).unwrap();
    for f in ["sweep.json", "summaries.jsonl"] {
        std::fs::copy(dirs[0].join(f), copy.join(f)).unwrap();
    }
    let out = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args(["sweep", "merge"])
        .arg(&dirs[0])
        .arg(&copy)
        .arg("--out")
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    fails_with(
        &out,
        &["copy-of-0", "also in", "shard-0", "overlapping shards"],
    );
    // A merge never writes into one of its inputs.
    let out = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args(["sweep", "merge"])
        .args(&dirs[..2])
        .arg("--out")
        .arg(&dirs[1])
        .output()
        .unwrap();
    fails_with(&out, &["shard-1", "never writes its inputs"]);
}

#[test]
fn the_parquet_table_reads_back_equal_to_the_csv() {
    use arrow::array::{Array, BooleanArray, Float64Array, StringArray, UInt64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let dir = tempfile::tempdir().unwrap();
    let s = sweep_of(&smoke_text()).unwrap();
    sweep::run(&s, &opts(dir.path(), 2, Shard::ALL)).unwrap();
    let file = std::fs::File::open(dir.path().join("results.parquet")).unwrap();
    let batches: Vec<_> = ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let batch = arrow::compute::concat_batches(&batches[0].schema(), &batches).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let schema = batch.schema();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(names, header);
    assert_eq!(batch.num_rows(), 8);
    for name in [
        "case",
        "physics.friction",
        "peak_lateral_force_n",
        "success",
        "variant",
        "posture_change_max_rad[0]",
        "manipulability_final[1]",
        "gravity_effort_ratio",
    ] {
        assert!(names.contains(&name), "no column {name}");
    }
    // The Parquet file's numbers, flags and texts are the runs' own.
    let records = read_records(&dir.path().join("summaries.jsonl")).unwrap();
    let mut records = records;
    records.sort_by_key(|r| r.case);
    let col = |n: &str| {
        batch
            .column(names.iter().position(|c| *c == n).unwrap())
            .clone()
    };
    let cases = col("case");
    let cases = cases.as_any().downcast_ref::<UInt64Array>().unwrap();
    let lateral = col("peak_lateral_force_n");
    let lateral = lateral.as_any().downcast_ref::<Float64Array>().unwrap();
    let success = col("success");
    let success = success.as_any().downcast_ref::<BooleanArray>().unwrap();
    let variant = col("variant");
    let variant = variant.as_any().downcast_ref::<StringArray>().unwrap();
    for (i, r) in records.iter().enumerate() {
        let s = r.summary.as_ref().unwrap();
        assert_eq!(cases.value(i) as usize, r.case);
        let p = s.physics.as_ref().unwrap();
        assert_eq!(lateral.value(i), p.peak_lateral_force_n);
        assert_eq!(success.value(i), p.success);
        assert_eq!(
            Some(variant.value(i)),
            r.params.first().map(|p| match &p.1 {
                ParamValue::Text(t) => t.as_str(),
                ParamValue::Number(_) => "",
            })
        );
        assert!(!lateral.is_null(i));
    }

    // The plots of the same folder: their numbers counted here from the records, the files
    // what their extensions say, and the sweep's recording decodable with one series per variant.
    let files = cdsim::studies::plot::plot_dir(dir.path()).unwrap().files;
    let table = cdsim::studies::sweep::table::Table::of(&records).unwrap();
    let data = cdsim::studies::plot::data::data(&table, dir.path()).unwrap();
    let curves = cdsim::studies::plot::data::curves(&data, "physics.friction");
    for (variant, points) in &curves {
        for p in points {
            let runs: Vec<&CaseRecord> = records
                .iter()
                .filter(|r| {
                    r.params[0].1 == ParamValue::Text(variant.clone())
                        && number(&r.params[1]) == p.x
                })
                .collect();
            let ok = runs
                .iter()
                .filter(|r| {
                    r.summary
                        .as_ref()
                        .unwrap()
                        .physics
                        .as_ref()
                        .unwrap()
                        .success
                })
                .count();
            assert_eq!(
                (p.n, p.success_rate),
                (runs.len(), ok as f64 / runs.len() as f64)
            );
        }
    }
    assert_eq!(curves.len(), 2);
    let png = files
        .iter()
        .find(|f| f.ends_with("plots/success_vs_physics_friction.png"))
        .unwrap();
    assert_eq!(&std::fs::read(png).unwrap()[..4], b"\x89PNG");
    let svg = std::fs::read_to_string(png.with_extension("svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("cds_cms"),
        "{}",
        &svg[..200.min(svg.len())]
    );
    let rrd = files.iter().find(|f| f.ends_with("sweep.rrd")).unwrap();
    let reader = std::io::BufReader::new(std::fs::File::open(rrd).unwrap());
    let mut entities = std::collections::BTreeSet::new();
    for msg in rerun::external::re_log_encoding::DecoderApp::decode_lazy(reader) {
        if let rerun::log::LogMsg::ArrowMsg(store, arrow) = msg.expect("decodable")
            && store.is_recording()
        {
            let c = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
            let entity = c.entity_path().to_string();
            if entity.starts_with("/sweep/") {
                assert!(c.timelines().contains_key(&"case".into()), "{entity}");
                entities.insert(entity);
            }
        }
    }
    for v in ["cds_cms", "cms_only"] {
        assert!(
            entities.contains(&format!("/sweep/{v}/peak_lateral_force_n")),
            "{entities:?}"
        );
    }
}

#[test]
fn a_cluster_scheduler_assigns_the_shard_through_the_environment() {
    let env = |vars: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    let slurm = env(&[
        ("SLURM_ARRAY_TASK_ID", "7"),
        ("SLURM_ARRAY_TASK_MIN", "5"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ]);
    assert_eq!(
        Shard::from_env(slurm, None).unwrap(),
        Some(Shard { index: 2, count: 4 })
    );
    let k8s = env(&[("JOB_COMPLETION_INDEX", "3")]);
    assert_eq!(
        Shard::from_env(k8s, Some(16)).unwrap(),
        Some(Shard {
            index: 3,
            count: 16
        })
    );
    assert!(
        Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "3")]), None)
            .unwrap_err()
            .contains("--shards")
    );
    assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "16")]), Some(16)).is_err());
    assert_eq!(Shard::from_env(env(&[]), None).unwrap(), None);
    assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
    assert!(Shard::parse("3/3").is_err() && Shard::parse("x").is_err());
}

#[test]
fn a_signal_stops_a_sweep_keeping_the_finished_cases_and_the_same_command_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let file = assets().join("sweeps/smoke.toml");
    let args = |c: &mut Command| {
        c.args(["sweep", file.to_str().unwrap(), "--threads", "1", "--out"])
            .arg(&out);
    };
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cdsim"));
    args(&mut cmd);
    let child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let log = out.join("summaries.jsonl");
    let lines = || {
        std::fs::read_to_string(&log)
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    let t0 = std::time::Instant::now();
    while lines() < 2 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let done = child.wait_with_output().unwrap();
    let kept = lines();
    assert_eq!(
        done.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert!((2..8).contains(&kept), "{kept} cases kept");
    assert!(String::from_utf8_lossy(&done.stderr).contains("resume"));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + kept);
    // The same command finishes the rest.
    let mut again = Command::new(env!("CARGO_BIN_EXE_cdsim"));
    args(&mut again);
    let rest = again.output().unwrap();
    assert!(rest.status.success());
    let text = String::from_utf8_lossy(&rest.stdout);
    assert!(
        text.contains(&format!("{kept} resumed, {} run now", 8 - kept)),
        "{text}"
    );
    assert_eq!(lines(), 8);
}

#[test]
fn sweep_files_that_would_lose_or_mislabel_a_case_are_refused_before_anything_runs() {
    let refused = |text: &str, needle: &str| {
        let e = sweep_of(text).unwrap_err().to_string();
        assert!(
            e.contains("edited.toml") && e.contains(needle),
            "`{needle}` not in {e}"
        );
    };
    // One path in [grid] and [draw]; a variant setting a gridded path.
    let both = smoke_text().replace(
        "[draw]\n",
        "[draw]\n\"physics.friction\" = { uniform = [0.1, 0.3] }\n",
    );
    refused(&both, "is in [grid] and in [draw]");
    let variant = smoke_text().replace(
        "set = { \"controller.mode\" = \"cms_only\" }",
        "set = { \"controller.mode\" = \"cms_only\", \"physics.friction\" = 0.3 }",
    );
    refused(&variant, "which [grid] varies");
    // Labels that would share a file name and an entity path; labels of other scripts are
    // kept as they are (α, β).
    let labels = |a: &str, b: &str| {
        smoke_text()
            .replace("label = \"cds_cms\"", &format!("label = {a:?}"))
            .replace("label = \"cms_only\"", &format!("label = {b:?}"))
    };
    refused(&labels("a b", "a_b"), "would name the same files");
    refused(&labels("???", "b"), "no letter or digit");
    let greek = sweep_of(&labels("α", "β")).unwrap();
    assert_eq!(greek.case(0).params[0].1, ParamValue::Text("α".into()));
    assert_eq!(cdsim::studies::sweep::spec::stem("β 2"), "β_2");
    // Counts past the limit, or past usize, before anything proportional is allocated.
    refused(
        &smoke_text().replace("samples = 2", "samples = 1000000000"),
        "more than 1000000 cases",
    );
    refused(
        &smoke_text().replace("samples = 2", "samples = 4611686018427387904"),
        "more than 1000000 cases",
    );
    // 64 axes of 2 values: 2^64 cases would wrap a usize to 0.
    let grid: String = (0..64)
        .map(|i| format!("\"task.k{i}\" = [0.0, 1.0]\n"))
        .collect();
    refused(
        &smoke_text().replace("[grid]\n", &format!("[grid]\n{grid}")),
        "more than 1000000 cases",
    );
}

#[test]
fn a_log_or_folder_that_is_not_this_sweep_s_is_refused_naming_file_and_line() {
    let s = sweep_of(&smoke_text()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // A folder of a user's results without a manifest.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("results.csv"), "mine\n").unwrap();
    let e = sweep::run(&s, &opts(&out, 1, Shard::ALL))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no sweep.json"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("results.csv")).unwrap(),
        "mine\n"
    );
    std::fs::remove_file(out.join("results.csv")).unwrap();
    // A second writer is refused naming the first's pid.
    let lock = std::fs::File::create(out.join(".lock")).unwrap();
    lock.try_lock().unwrap();
    std::fs::write(out.join(".lock"), "4242").unwrap();
    let e = sweep::run(&s, &opts(&out, 1, Shard::ALL))
        .unwrap_err()
        .to_string();
    assert!(e.contains("pid 4242"), "{e}");
    drop(lock);
    // More threads than cores.
    let e = sweep::run(&s, &opts(&out, 100_000, Shard::ALL))
        .unwrap_err()
        .to_string();
    assert!(e.contains("--threads 100000"), "{e}");
    // A finished shard of two cases, then its log duplicated and renumbered.
    let shard = dir.path().join("shard");
    sweep::run(&s, &opts(&shard, 1, Shard { index: 0, count: 4 })).unwrap();
    // A shard's figures say that they are a shard's.
    let note = cdsim::studies::plot::plot_dir(&shard)
        .unwrap()
        .note
        .unwrap_or_default();
    assert!(
        note.contains("shard 0/4") && note.contains("merge"),
        "{note}"
    );
    let log = shard.join("summaries.jsonl");
    let text = std::fs::read_to_string(&log).unwrap();
    let first = text.lines().next().unwrap().to_owned();
    std::fs::write(&log, format!("{text}{first}\n")).unwrap();
    let e = sweep::run(&s, &opts(&shard, 1, Shard { index: 0, count: 4 }))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("summaries.jsonl") && e.contains("line 3") && e.contains("also on line 1"),
        "{e}"
    );
    let renumbered = first.replacen("{\"case\":0,", "{\"case\":1000,", 1);
    std::fs::write(&log, format!("{renumbered}\n")).unwrap();
    let e = sweep::run(&s, &opts(&shard, 1, Shard { index: 0, count: 4 }))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 1") && e.contains("case 1000 is outside"),
        "{e}"
    );
    let moved = first.replacen("{\"case\":0,", "{\"case\":4,", 1);
    std::fs::write(&log, format!("{moved}\n")).unwrap();
    let e = sweep::run(&s, &opts(&shard, 1, Shard { index: 0, count: 4 }))
        .unwrap_err()
        .to_string();
    assert!(e.contains("are not the sweep's"), "{e}");
    // merge --out into another sweep's finished folder.
    std::fs::write(&log, &text).unwrap();
    let other = sweep_of(&smoke_text().replace("seed = 3", "seed = 4")).unwrap();
    let theirs = dir.path().join("theirs");
    sweep::run(&other, &opts(&theirs, 1, Shard { index: 1, count: 4 })).unwrap();
    let merged = dir.path().join("theirs-merged");
    sweep::merge(std::slice::from_ref(&theirs), &merged).unwrap();
    let e = sweep::merge(std::slice::from_ref(&shard), &merged)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not an earlier merge of this sweep"), "{e}");
    // Merge leaves its inputs alone, even with a cut last line.
    std::fs::write(&log, format!("{text}{{\"case\":4")).unwrap();
    let before = std::fs::read(&log).unwrap();
    sweep::merge(std::slice::from_ref(&shard), &dir.path().join("ours")).unwrap();
    assert_eq!(std::fs::read(&log).unwrap(), before);
}

/// A two-case sweep file in `dir` (its base the shipped hole_z, in absolute terms), and beside
/// it `front.toml`, the same over two posture weights: a naturalness front's sweep.
fn two_case_sweep(dir: &Path) -> PathBuf {
    let text = smoke_text()
        .replace(
            "base = \"../scenarios/hole_z.toml\"",
            &format!("base = {:?}", assets().join("scenarios/hole_z.toml")),
        )
        .replace("samples = 2", "samples = 1")
        .replace("\"physics.friction\" = [0.2, 0.6]", "")
        .replace(
            "\"task.hole_position_error[0]\" = { uniform = [0.0, 0.001] }",
            "",
        );
    let file = dir.join("two.toml");
    std::fs::write(&file, &text).unwrap();
    let front = text.replace(
        "[grid]\n",
        "[grid]\n\"controller.posture_weight\" = [0.0, 1.0]\n",
    );
    std::fs::write(dir.join("front.toml"), front).unwrap();
    file
}

#[test]
fn plots_read_the_stored_sweep_from_any_folder_and_say_what_they_cannot_draw() {
    let tmp = tempfile::tempdir().unwrap();
    let work = tmp.path().join("work");
    let other = tmp.path().join("other");
    std::fs::create_dir_all(&work).unwrap();
    std::fs::create_dir_all(&other).unwrap();
    two_case_sweep(&work);
    for (sweep, out) in [("two.toml", "out"), ("front.toml", "front")] {
        let run = Command::new(env!("CARGO_BIN_EXE_cdsim"))
            .current_dir(&work)
            .args(["sweep", sweep, "--out", out])
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
    let plot = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_cdsim"))
            .current_dir(&other)
            .arg("plot")
            .args(args)
            .output()
            .unwrap()
    };
    // Two cases that differ only in their variant: no curve, and it says so.
    let out = plot(&["../work/out"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no curve to draw"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // --front of a sweep that does not vary the posture weight is refused.
    fails_with(
        &plot(&["../work/out", "--front", "front"]),
        &["not a naturalness-front sweep", "controller.posture_weight"],
    );
    // The front from another folder: the stored paths are absolute, the base from its text.
    let out = plot(&["../work/front", "--front", "front"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(other.join("front.png").exists());
    // The sweep file edited since: refused, unless the stored text is asked for.
    let file = work.join("front.toml");
    std::fs::write(
        &file,
        std::fs::read_to_string(&file).unwrap() + "# edited\n",
    )
    .unwrap();
    fails_with(
        &plot(&["../work/front", "--front", "front"]),
        &["front.toml", "changed since the sweep", "--use-stored"],
    );
    let out = plot(&["../work/front", "--front", "front", "--use-stored"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A folder that is not there, or not a sweep's.
    fails_with(&plot(&["../work/nothing"]), &["nothing", "no such folder"]);
    fails_with(&plot(&["../work"]), &["not a sweep's output folder"]);
}

#[test]
fn an_output_folder_deleted_mid_sweep_stops_the_sweep_with_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let file = assets().join("sweeps/smoke.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_cdsim"))
        .args(["sweep", file.to_str().unwrap(), "--threads", "1", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let log = out.join("summaries.jsonl");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&log).map_or(0, |t| t.lines().count()) < 1 {
        assert!(t0.elapsed().as_secs() < 120, "no case finished");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::fs::remove_dir_all(&out).unwrap();
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(!done.status.success(), "{stderr}");
    assert!(
        stderr.contains("deleted or moved while the sweep ran"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn figure_labels_carry_units_and_success_rates_their_wilson_intervals() {
    use cdsim::studies::plot::{axis_label, wilson};
    // The 95 % Wilson interval of 8 in 10, by hand: centre (0.8 + z²/20)/(1 + z²/10) = 0.7168,
    // half-width z·√(0.016 + z²/400)/(1 + z²/10) = 0.2266.
    let (lo, hi) = wilson(8, 10);
    assert!(
        (lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4,
        "{lo} {hi}"
    );
    assert_eq!(wilson(0, 5).0, 0.0);
    assert_eq!(wilson(5, 5).1, 1.0);
    assert_eq!(
        axis_label("hole.clearance"),
        ("hole clearance (diametral) (mm)".to_owned(), 1000.0)
    );
    let (l, k) = axis_label("task.hole_orientation_error[1]");
    assert!(
        l.contains("[1]") && l.ends_with("(°)") && (k - 57.2958).abs() < 1e-3,
        "{l}"
    );
    assert_eq!(axis_label("physics.friction").1, 1.0);
    assert_eq!(axis_label("some.unknown").0, "some.unknown");
}
