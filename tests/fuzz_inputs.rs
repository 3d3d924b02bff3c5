//! Bad input never panics and never runs unbounded: mutated scenario files and URDFs go through
//! load, `inspect`, and a short kinematic and physics run (20 ticks). Each case either is refused
//! with an error or runs; a panic fails the property. `PROPTEST_CASES` sets the count (256 by
//! default, as in CI; `PROPTEST_CASES=10000` for a longer local run).

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use cdsim::run::Run;
use cdsim::run::{PlantKind, RunJob};
use cdsim::scenario::Scenario;
use cdsim::studies::inspect::{InspectReport, Overrides};
use proptest::prelude::*;

/// Values that break numbers.
fn bad_number() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-1.0),
        Just(1e12),
        Just(-1e12),
        Just(1e-12),
        (-10.0..10.0f64),
    ]
}

/// Every path to a number (or an array element) of a TOML table.
fn numeric_paths(v: &toml::Value, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let mut p = prefix.clone();
                p.push(k.clone());
                numeric_paths(v, p, out);
            }
        }
        toml::Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                let mut p = prefix.clone();
                p.push(format!("#{i}"));
                numeric_paths(v, p, out);
            }
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => out.push(prefix),
        _ => {}
    }
}

fn at<'a>(v: &'a mut toml::Value, path: &[String]) -> Option<&'a mut toml::Value> {
    let mut v = v;
    for p in path {
        v = match p.strip_prefix('#') {
            Some(i) => v.as_array_mut()?.get_mut(i.parse::<usize>().ok()?)?,
            None => v.as_table_mut()?.get_mut(p)?,
        };
    }
    Some(v)
}

/// One mutation of a scenario's tables.
#[derive(Clone, Debug)]
enum Mutation {
    Number(usize, f64),
    Integer(usize, i64),
    WrongType(usize),
    RemoveTable(usize),
    UnknownField(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), bad_number()).prop_map(|(i, v)| Mutation::Number(i, v)),
        1 => (any::<usize>(), prop_oneof![Just(0i64), Just(-1), Just(1_000_000_000), Just(i64::MAX)])
            .prop_map(|(i, v)| Mutation::Integer(i, v)),
        1 => any::<usize>().prop_map(Mutation::WrongType),
        1 => any::<usize>().prop_map(Mutation::RemoveTable),
        1 => any::<usize>().prop_map(Mutation::UnknownField),
    ]
}

fn apply(base: &toml::Value, mutations: &[Mutation]) -> String {
    let mut v = base.clone();
    for m in mutations {
        let mut paths = Vec::new();
        numeric_paths(&v, Vec::new(), &mut paths);
        let tables: Vec<String> = v.as_table().unwrap().keys().cloned().collect();
        let numeric = matches!(
            m,
            Mutation::Number(..) | Mutation::Integer(..) | Mutation::WrongType(..)
        );
        if numeric && paths.is_empty() {
            continue;
        }
        match m {
            Mutation::Number(i, x) => {
                if let Some(slot) = at(&mut v, &paths[i % paths.len()]) {
                    *slot = toml::Value::Float(*x);
                }
            }
            Mutation::Integer(i, x) => {
                if let Some(slot) = at(&mut v, &paths[i % paths.len()]) {
                    *slot = toml::Value::Integer(*x);
                }
            }
            Mutation::WrongType(i) => {
                if let Some(slot) = at(&mut v, &paths[i % paths.len()]) {
                    *slot = toml::Value::String("x".into());
                }
            }
            Mutation::RemoveTable(i) => {
                v.as_table_mut().unwrap().remove(&tables[i % tables.len()]);
            }
            Mutation::UnknownField(i) => {
                if let Some(toml::Value::Table(t)) =
                    v.as_table_mut().unwrap().get_mut(&tables[i % tables.len()])
                {
                    t.insert("bogus".into(), toml::Value::Float(1.0));
                }
            }
        }
    }
    toml::to_string(&v).unwrap_or_default()
}

/// Cases loaded, and runs that reached the plant (kinematic, physics): reported every 1000 cases.
static COUNTS: [AtomicUsize; 4] = [const { AtomicUsize::new(0) }; 4];

fn count(i: usize) {
    let n = COUNTS[i].fetch_add(1, Ordering::Relaxed) + 1;
    if i == 0 && n.is_multiple_of(1000) {
        let c: Vec<usize> = COUNTS.iter().map(|c| c.load(Ordering::Relaxed)).collect();
        eprintln!(
            "{} cases: {} loaded, {} kinematic and {} physics runs",
            c[3], c[0], c[1], c[2]
        );
    }
}

/// Load, inspect and run a scenario text (in `dir`, beside a URDF) a few ticks on both plants.
fn exercise(dir: &Path, text: &str) {
    let path = dir.join("scenarios/fuzz.toml");
    std::fs::write(&path, text).unwrap();
    COUNTS[3].fetch_add(1, Ordering::Relaxed);
    let Ok(s) = Scenario::load(&path) else {
        return;
    };
    count(0);
    let _report = InspectReport::of(&s, &Overrides::default());
    for kind in [PlantKind::Kinematic, PlantKind::Physics] {
        let Ok(run) = Run::new(&s, None) else {
            return;
        };
        let job = RunJob::new(kind)
            .steps(run.steps.min(20))
            .max_minutes(f64::INFINITY);
        if let Ok(summary) = job.execute(&s) {
            count(if kind == PlantKind::Kinematic { 1 } else { 2 });
            assert!(summary.steps <= 20);
        }
    }
}

fn cell_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("scenarios")).unwrap();
    std::fs::create_dir_all(dir.path().join("urdf")).unwrap();
    std::fs::copy(
        cdsim_suite::assets().join("urdf/kuka_lwr4.urdf"),
        dir.path().join("urdf/kuka_lwr4.urdf"),
    )
    .unwrap();
    dir
}

fn shipped() -> (String, toml::Value) {
    let text =
        std::fs::read_to_string(cdsim_suite::assets().join("scenarios/hole_z.toml")).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    (text, v)
}

proptest! {
    #[test]
    fn mutated_scenarios_are_refused_or_run_but_never_panic(
        mutations in prop::collection::vec(mutation(), 1..4)
    ) {
        let (_, base) = shipped();
        let dir = cell_dir();
        exercise(dir.path(), &apply(&base, &mutations));
    }

    #[test]
    fn mutated_urdfs_are_refused_or_run_but_never_panic(
        picks in prop::collection::vec((any::<usize>(), bad_number()), 1..4)
    ) {
        let dir = cell_dir();
        let urdf_path = dir.path().join("urdf/kuka_lwr4.urdf");
        let mut urdf = std::fs::read_to_string(&urdf_path).unwrap();
        // Every quoted attribute value that is a number (or a list of them) is a target.
        for (i, x) in picks {
            let spots: Vec<(usize, usize)> = urdf
                .match_indices('"')
                .map(|(k, _)| k)
                .collect::<Vec<_>>()
                .chunks(2)
                .filter(|c| c.len() == 2)
                .map(|c| (c[0] + 1, c[1]))
                .filter(|&(a, b)| {
                    let v = &urdf[a..b];
                    !v.is_empty() && v.split_whitespace().all(|w| w.parse::<f64>().is_ok())
                })
                .collect();
            if spots.is_empty() {
                break;
            }
            let (a, b) = spots[i % spots.len()];
            let n = urdf[a..b].split_whitespace().count();
            let replacement = vec![format!("{x}"); n].join(" ");
            urdf.replace_range(a..b, &replacement);
        }
        std::fs::write(&urdf_path, urdf).unwrap();
        let (text, _) = shipped();
        exercise(dir.path(), &text);
    }
}
