//! `docs/reference.md` names every scenario field and every summary key: a field or key added
//! without its line there fails this test.

use std::collections::BTreeSet;

use cdsim::run::{PlantKind, RunJob};
use serde_json::Value;

fn reference() -> String {
    std::fs::read_to_string(cdsim_suite::assets().join("../docs/reference.md")).unwrap()
}

/// The names of `names` that no table row of `text` names (as `` `name` ``) in its first cell:
/// a mention in the prose does not count.
fn missing(text: &str, names: impl IntoIterator<Item = String>) -> Vec<String> {
    let first_cells: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("| "))
        .filter_map(|l| l.split(" | ").next())
        .collect();
    names
        .into_iter()
        .filter(|n| {
            let quoted = format!("`{n}`");
            !first_cells.iter().any(|c| c.contains(&quoted))
        })
        .collect()
}

#[test]
fn every_scenario_field_is_in_the_reference() {
    let s = cdsim_suite::load("hole_z");
    let mut fields = BTreeSet::new();
    cdsim_suite::leaves(&serde_json::to_value(s.spec()).unwrap(), "", &mut fields);
    assert!(fields.len() > 50, "{fields:?}");
    let gone = missing(&reference(), fields);
    assert!(
        gone.is_empty(),
        "docs/reference.md lacks the scenario fields {gone:?}"
    );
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
    // The parts of the nested objects, as `parent.part` (but the controller's parameters, which
    // are the scenario's own fields, listed above).
    for (k, v) in &top {
        if let Value::Object(inner) = v
            && k != "controller_parameters"
        {
            names.extend(inner.keys().map(|i| format!("{k}.{i}")));
        }
    }
    assert!(names.len() > 45, "{names:?}");
    let gone = missing(&reference(), names);
    assert!(
        gone.is_empty(),
        "docs/reference.md lacks the summary keys {gone:?}"
    );
}

#[test]
fn the_check_finds_a_name_that_is_not_there() {
    let text = "The field `a.c` in prose.\n| `a.b` | m | 1 | `a.d` in a later cell |";
    assert!(missing(text, ["a.b".to_owned()]).is_empty());
    assert_eq!(
        missing(text, ["a.c".to_owned(), "a.d".to_owned()]),
        ["a.c", "a.d"]
    );
}
