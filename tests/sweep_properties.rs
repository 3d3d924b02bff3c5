//! Sweep expansion, sharding and merge, as properties over generated sweeps (grids, draws,
//! variants, shards) and shard logs (shuffled, partly finished, with a duplicated, renumbered or
//! out-of-range record). No physics runs: a record is the expansion's parameters and a marker.
//! `PROPTEST_CASES` sets the count (256 by default, as in CI; raise it for a longer local run).
//!
//! The invariants: the count is variants × grid points × samples; every case is a pure function
//! of its index (the grid in mixed radix with the last path fastest, draw `j` the same for every
//! variant and grid point); the shards partition the cases; a merge of valid shards holds each
//! finished case once, in order, and says how many are missing; a bad record is refused naming
//! file and line, before anything is written, and neither merge nor a refusal changes an input.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use cdsim::studies::sweep::spec::Expansion;
use cdsim::studies::sweep::table::CaseRecord;
use cdsim::studies::sweep::{self, Manifest, ParamValue, Shard, Sweep};
use proptest::prelude::*;

const GRID_PATHS: [&str; 4] = [
    "physics.friction",
    "hole.clearance",
    "task.hold",
    "peg.diameter",
];
const DRAW_PATHS: [&str; 2] = ["task.hole_position_error[0]", "task.hole_position_error[1]"];

/// What is wrong with one shard's log, if anything.
#[derive(Clone, Copy, Debug)]
enum Flaw {
    None,
    /// A line repeated (another line of the same case).
    Duplicate,
    /// A record's case index changed to another case of its shard.
    Renumber,
    /// A case index past the sweep's end.
    OutOfRange,
    /// A case of another shard.
    ForeignCase,
}

#[derive(Clone, Debug)]
struct Generated {
    variants: usize,
    grid: Vec<(usize, Vec<f64>)>,
    draws: Vec<(usize, bool)>,
    samples: usize,
    seed: u64,
    shards: usize,
    /// Per case, whether its shard finished it; a permutation key per case.
    finished: Vec<bool>,
    order: Vec<u32>,
    flaw: Flaw,
    flawed_shard: usize,
    pick: usize,
}

fn generated() -> impl Strategy<Value = Generated> {
    let grid = proptest::sample::subsequence((0..GRID_PATHS.len()).collect::<Vec<_>>(), 0..=3)
        .prop_flat_map(|paths| {
            paths
                .into_iter()
                .map(|p| {
                    proptest::collection::btree_set(0u32..50, 1..=4).prop_map(move |v| {
                        (p, v.into_iter().map(|x| f64::from(x) * 0.01).collect())
                    })
                })
                .collect::<Vec<_>>()
        });
    let draws = proptest::sample::subsequence((0..DRAW_PATHS.len()).collect::<Vec<_>>(), 0..=2)
        .prop_flat_map(|paths| {
            paths
                .into_iter()
                .map(|p| any::<bool>().prop_map(move |normal| (p, normal)))
                .collect::<Vec<_>>()
        });
    let flaw = prop_oneof![
        3 => Just(Flaw::None),
        1 => Just(Flaw::Duplicate),
        1 => Just(Flaw::Renumber),
        1 => Just(Flaw::OutOfRange),
        1 => Just(Flaw::ForeignCase),
    ];
    (
        0usize..=3,
        grid,
        draws,
        1usize..=4,
        any::<u64>(),
        1usize..=5,
        flaw,
        any::<usize>(),
        any::<usize>(),
    )
        .prop_flat_map(
            |(variants, grid, draws, samples, seed, shards, flaw, fs, pick)| {
                let n = variants.max(1)
                    * grid
                        .iter()
                        .map(|(_, v): &(usize, Vec<f64>)| v.len())
                        .product::<usize>()
                    * samples;
                (
                    proptest::collection::vec(any::<bool>(), n),
                    proptest::collection::vec(any::<u32>(), n),
                )
                    .prop_map(move |(finished, order)| Generated {
                        variants,
                        grid: grid.clone(),
                        draws: draws.clone(),
                        samples,
                        seed,
                        shards,
                        finished,
                        order,
                        flaw,
                        flawed_shard: fs % shards,
                        pick,
                    })
            },
        )
}

impl Generated {
    fn text(&self) -> String {
        let mut t = format!(
            "base = \"../scenarios/hole_z.toml\"\nseed = {}\nsamples = {}\n",
            self.seed, self.samples
        );
        if !self.grid.is_empty() {
            t += "[grid]\n";
            for (p, v) in &self.grid {
                t += &format!("\"{}\" = {v:?}\n", GRID_PATHS[*p]);
            }
        }
        if !self.draws.is_empty() {
            t += "[draw]\n";
            for (p, normal) in &self.draws {
                let d = if *normal { "normal" } else { "uniform" };
                t += &format!("\"{}\" = {{ {d} = [0.0, 0.001] }}\n", DRAW_PATHS[*p]);
            }
        }
        for k in 0..self.variants {
            t += &format!(
                "[[variant]]\nlabel = \"v{k}\"\nset = {{ \"physics.damping_ratio\" = {} }}\n",
                0.5 + 0.1 * k as f64
            );
        }
        t
    }
}

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

fn record(e: &Expansion, case: usize) -> CaseRecord {
    CaseRecord {
        case,
        params: e.case(case).params,
        summary: None,
        error: Some(format!("synthetic record of case {case}")),
    }
}

fn line(r: &CaseRecord) -> String {
    serde_json::to_string(r).unwrap() + "\n"
}

/// Every file under `dir`, with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(snapshot(&p));
        } else {
            out.insert(p.clone(), std::fs::read(&p).unwrap());
        }
    }
    out
}

fn check(g: &Generated, base_text: &str) -> Result<(), TestCaseError> {
    let sweep_path = assets().join("sweeps/generated.toml");
    let base_path = assets().join("scenarios/hole_z.toml");
    let s = Sweep::from_texts(&g.text(), &sweep_path, base_text, &base_path)
        .map_err(|e| TestCaseError::fail(format!("{e}\n{}", g.text())))?;
    let e = &s.expansion;
    // The count, the names.
    let grid_points: usize = g.grid.iter().map(|(_, v)| v.len()).product();
    let n = g.variants.max(1) * grid_points * g.samples;
    prop_assert_eq!(e.len(), n);
    let mut names: Vec<String> = Vec::new();
    if g.variants > 0 {
        names.push("variant".into());
    }
    let mut grid: Vec<(&str, &Vec<f64>)> =
        g.grid.iter().map(|(p, v)| (GRID_PATHS[*p], v)).collect();
    grid.sort_by_key(|(p, _)| *p);
    names.extend(grid.iter().map(|(p, _)| p.to_string()));
    let mut draw_names: Vec<&str> = g.draws.iter().map(|(p, _)| DRAW_PATHS[*p]).collect();
    draw_names.sort();
    names.extend(draw_names.iter().map(|p| p.to_string()));
    prop_assert_eq!(e.param_names(), names.clone());
    // Every case from its index: mixed radix, the last path fastest; draws common to all.
    let again = Expansion::new(&s.spec).unwrap();
    let mut draw_of_sample: BTreeMap<usize, Vec<(String, ParamValue)>> = BTreeMap::new();
    for i in 0..n {
        let c = e.case(i);
        prop_assert_eq!(c.index, i);
        prop_assert_eq!(&c.params, &again.case(i).params);
        let names_here: Vec<&String> = c.params.iter().map(|(k, _)| k).collect();
        prop_assert_eq!(names_here, names.iter().collect::<Vec<_>>());
        let (j, mut rest) = (i % g.samples, i / g.samples);
        let mut k = c.params.len() - draw_names.len();
        for (_, values) in grid.iter().rev() {
            k -= 1;
            prop_assert_eq!(
                &c.params[k].1,
                &ParamValue::Number(values[rest % values.len()])
            );
            rest /= values.len();
        }
        if g.variants > 0 {
            prop_assert_eq!(&c.params[0].1, &ParamValue::Text(format!("v{rest}")));
        }
        let drawn = c.params[c.params.len() - draw_names.len()..].to_vec();
        let first = draw_of_sample.entry(j).or_insert_with(|| drawn.clone());
        prop_assert_eq!(
            &*first,
            &drawn,
            "case {}: draw {} differs between grid points",
            i,
            j
        );
    }
    // The shards partition the cases.
    let shards: Vec<Shard> = (0..g.shards)
        .map(|k| Shard::parse(&format!("{k}/{}", g.shards)).unwrap())
        .collect();
    let mut all: Vec<usize> = shards.iter().flat_map(|&sh| e.indices(sh)).collect();
    all.sort_unstable();
    prop_assert_eq!(all, (0..n).collect::<Vec<_>>());

    // Shard folders: each the shard's finished cases, shuffled; one flaw in one of them.
    let tmp = tempfile::tempdir().unwrap();
    let mut dirs = Vec::new();
    let mut expected = BTreeSet::new();
    let mut flawed: Option<&'static str> = None;
    for (k, &sh) in shards.iter().enumerate() {
        let dir = tmp.path().join("in").join(format!("shard{k}"));
        std::fs::create_dir_all(&dir).unwrap();
        let m = Manifest::of(&s, Some(sh));
        std::fs::write(dir.join("sweep.json"), serde_json::to_string(&m).unwrap()).unwrap();
        let own: Vec<usize> = e.indices(sh).collect();
        let mut done: Vec<usize> = own.iter().copied().filter(|&i| g.finished[i]).collect();
        done.sort_by_key(|&i| (g.order[i], i));
        let mut records: Vec<CaseRecord> = done.iter().map(|&i| record(e, i)).collect();
        expected.extend(done.iter().copied());
        if k == g.flawed_shard {
            match g.flaw {
                Flaw::None => {}
                Flaw::Duplicate if !records.is_empty() => {
                    let r = records[g.pick % records.len()].clone();
                    records.insert((g.pick / 7) % (records.len() + 1), r);
                    flawed = Some("is also on line");
                }
                Flaw::Renumber if !records.is_empty() => {
                    let at = g.pick % records.len();
                    let free: Vec<usize> =
                        own.iter().copied().filter(|i| !done.contains(i)).collect();
                    if !free.is_empty() {
                        let to = free[(g.pick / 3) % free.len()];
                        let same = e.case(to).params == records[at].params;
                        expected.remove(&records[at].case);
                        records[at].case = to;
                        if same {
                            // The same parameters: the very case (a run is deterministic).
                            expected.insert(to);
                        } else {
                            flawed = Some("are not the sweep's");
                        }
                    }
                }
                Flaw::OutOfRange => {
                    let mut r = record(e, 0);
                    r.case = n + g.pick % 1000;
                    records.insert(g.pick % (records.len() + 1), r);
                    flawed = Some("is outside the sweep's");
                }
                Flaw::ForeignCase if g.shards > 1 => {
                    let other = shards[(k + 1) % g.shards];
                    let theirs: Vec<usize> = e.indices(other).collect();
                    if !theirs.is_empty() {
                        let r = record(e, theirs[g.pick % theirs.len()]);
                        records.insert(g.pick % (records.len() + 1), r);
                        flawed = Some("is not in shard");
                    }
                }
                _ => {}
            }
        }
        let text: String = records.iter().map(line).collect();
        std::fs::write(dir.join("summaries.jsonl"), text).unwrap();
        dirs.push(dir);
    }
    let inputs = snapshot(&tmp.path().join("in"));
    let out = tmp.path().join("merged");
    let merged = sweep::merge(&dirs, &out);
    prop_assert!(
        snapshot(&tmp.path().join("in")) == inputs,
        "merge changed an input"
    );
    match (merged, flawed) {
        (Ok((records, missing)), None) => {
            let cases: Vec<usize> = records.iter().map(|r| r.case).collect();
            prop_assert_eq!(cases, expected.iter().copied().collect::<Vec<_>>());
            prop_assert_eq!(missing, n - expected.len());
            let back = sweep::table::read_records(&out.join("summaries.jsonl")).unwrap();
            prop_assert_eq!(back.len(), records.len());
            // Merging again into the same folder: an earlier merge of the same inputs.
            let outputs = snapshot(&out);
            let again = sweep::merge(&dirs, &out).unwrap();
            prop_assert_eq!(again.0.len(), records.len());
            prop_assert!(
                snapshot(&out) == outputs,
                "merging again changed the output"
            );
        }
        (Err(err), Some(why)) => {
            let m = err.to_string();
            prop_assert!(m.contains(why), "{m}\nexpected: {why}");
            prop_assert!(m.contains("summaries.jsonl: line "), "{m}");
            prop_assert!(!out.exists(), "a refused merge wrote {}", out.display());
        }
        (Ok(_), Some(why)) => prop_assert!(false, "merged a log that {why}"),
        (Err(err), None) => prop_assert!(false, "refused a valid merge: {err}"),
    }
    Ok(())
}

proptest! {
    #[test]
    fn expansion_shards_and_merge_keep_every_case_once(g in generated()) {
        let base_text = std::fs::read_to_string(assets().join("scenarios/hole_z.toml")).unwrap();
        check(&g, &base_text)?;
    }
}

/// The largest sweep there may be is only counted, and a shard of it expands its own cases.
#[test]
fn a_shard_of_a_million_case_sweep_expands_only_its_own() {
    let text = "base = \"../scenarios/hole_z.toml\"\nsamples = 1000\n[grid]\n\"physics.friction\" = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]\n\"hole.clearance\" = [1e-4, 2e-4, 3e-4, 4e-4, 5e-4, 6e-4, 7e-4, 8e-4, 9e-4, 1e-3]\n[draw]\n\"task.hole_position_error[0]\" = { uniform = [0.0, 0.001] }\n";
    let s = Sweep::from_toml(text, assets().join("sweeps/million.toml")).unwrap();
    assert_eq!(s.len(), 100 * 1000);
    let big = text.replace("samples = 1000", "samples = 10000");
    let s = Sweep::from_toml(&big, assets().join("sweeps/million.toml")).unwrap();
    assert_eq!(s.len(), sweep::spec::MAX_CASES);
    let shard = Shard::parse("999999/1000000").unwrap();
    let mine: Vec<usize> = s.expansion.indices(shard).collect();
    assert_eq!(mine, [999_999]);
    let c = s.case(999_999);
    // The last case: every axis at its last value (friction is the faster, alphabetically last).
    assert_eq!(c.params[0].1, ParamValue::Number(1e-3));
    assert_eq!(c.params[1].1, ParamValue::Number(1.0));
    let over = text.replace("samples = 1000", "samples = 10001");
    let e = Sweep::from_toml(&over, assets().join("sweeps/million.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than 1000000 cases"), "{e}");
}
