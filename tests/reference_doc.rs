//! `docs/reference.md` names every scenario field and every summary key: a field or key added
//! without its line there fails this test.

use std::collections::BTreeSet;

use cdsim::run::{PlantKind, RunJob};
use serde_json::Value;

fn reference() -> String {
    std::fs::read_to_string(cdsim_suite::assets().join("../docs/reference.md")).unwrap()
}

/// Dotted paths of the leaves of `v` (objects only; arrays and values are leaves).
fn leaves(v: &Value, prefix: &str, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(v, &p, out);
            }
        }
        _ => {
            out.insert(prefix.to_owned());
        }
    }
}

/// The names of `names` that `text` does not show as `` `name` ``.
fn missing(text: &str, names: impl IntoIterator<Item = String>) -> Vec<String> {
    names
        .into_iter()
        .filter(|n| !text.contains(&format!("`{n}`")))
        .collect()
}

#[test]
fn every_scenario_field_is_in_the_reference() {
    let s = cdsim_suite::load("hole_z");
    let mut fields = BTreeSet::new();
    leaves(&serde_json::to_value(s.spec()).unwrap(), "", &mut fields);
    assert!(fields.len() > 50, "{fields:?}");
    let gone = missing(&reference(), fields);
    assert!(gone.is_empty(), "docs/reference.md lacks the scenario fields {gone:?}");
}

#[test]
fn every_summary_key_is_in_the_reference() {
    let s = cdsim_suite::edit(
        &cdsim_suite::load("hole_z"),
        &[("task.duration", 0.05.into())],
    );
    let summary = RunJob::new(PlantKind::Physics).execute(&s).unwrap();
    let Value::Object(top) = serde_json::to_value(&summary).unwrap() else {
        panic!("a summary is an object");
    };
    let mut names: BTreeSet<String> = top.keys().cloned().collect();
    // The parts of the nested objects, by their own names.
    for v in top.values() {
        if let Value::Object(inner) = v {
            names.extend(inner.keys().cloned());
        }
    }
    assert!(names.len() > 45, "{names:?}");
    let gone = missing(&reference(), names);
    assert!(gone.is_empty(), "docs/reference.md lacks the summary keys {gone:?}");
}

#[test]
fn the_check_finds_a_name_that_is_not_there() {
    let text = "| `a.b` | m | 1 | … |";
    assert!(missing(text, ["a.b".to_owned()]).is_empty());
    assert_eq!(missing(text, ["a.c".to_owned()]), ["a.c"]);
}
