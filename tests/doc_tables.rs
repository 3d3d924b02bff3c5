//! The docs' tables that a command makes are that command's output: each is regenerated here and
//! compared cell by cell with the markdown in the repository, so an edited figure, or a change
//! of the physics that moves one, fails until the table is regenerated with the command it names.
//!
//! - `docs/results.md`: `cdsim compare assets/scenarios/hole_{x,y,z}.toml` (12 physics runs);
//! - `README.md`, "Results at a glance": the same runs, e_K of three modes and two lateral peaks;
//! - `docs/results.md`, "Robots": `cdsim compare` of the Panda, xArm7 and mixed cells;
//! - `docs/results.md`, "NIST task board": `cdsim compare` of the 21 `nist/` scenarios (84 runs);
//! - `docs/physics.md`: `cdsim converge assets/scenarios/hole_z.toml` (every column but the wall
//!   time, which is the machine's), and, in "Contacts at the board's tolerances", the same on
//!   `nist/round_4_z` with the lists it names.

use std::path::Path;

use cdsim::run::Registry;
use cdsim::studies::converge::{self, Study};

fn doc(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
}

/// The rows of the markdown table whose header line is `header` (trimmed), without the header
/// and the rule.
fn table_after<'a>(text: &'a str, header: &str) -> Vec<&'a str> {
    let mut lines = text.lines().skip_while(|l| l.trim() != header.trim());
    assert!(lines.next().is_some(), "no table headed `{header}`");
    lines
        .skip(1)
        .take_while(|l| l.starts_with('|'))
        .map(str::trim)
        .collect()
}

fn cells(row: &str) -> Vec<&str> {
    row.trim_matches('|').split('|').map(str::trim).collect()
}

/// `Ok` when the documented rows are the command's, cell by cell, with the columns `skip` left
/// out (the machine's wall time); else the first difference, naming row and column.
fn agree(
    documented: &[&str],
    generated: &[String],
    header: &str,
    skip: &[usize],
) -> Result<(), String> {
    if documented.len() != generated.len() {
        return Err(format!(
            "{} documented rows, the command gives {}",
            documented.len(),
            generated.len()
        ));
    }
    let names = cells(header);
    for (d, g) in documented.iter().zip(generated) {
        let (d, g) = (cells(d), cells(g));
        for (j, (a, b)) in d.iter().zip(&g).enumerate() {
            if !skip.contains(&j) && a != b {
                return Err(format!(
                    "row `{}`, column `{}`: the doc says {a}, the command gives {b}",
                    g.first().copied().unwrap_or(""),
                    names.get(j).copied().unwrap_or("?")
                ));
            }
        }
    }
    Ok(())
}

#[test]
fn the_agreement_check_fails_on_one_edited_figure() {
    let header = "| a | b | wall |";
    let rows = [
        "| x | 1.35 | 0.8 |".to_owned(),
        "| y | 2.48 | 1.1 |".to_owned(),
    ];
    let doc = format!("{header}\n|---|---|---|\n{}\n{}\n\ntext", rows[0], rows[1]);
    let documented = table_after(&doc, header);
    assert_eq!(agree(&documented, &rows, header, &[2]), Ok(()));
    let edited = doc.replace("2.48", "2.47");
    let e = agree(&table_after(&edited, header), &rows, header, &[2]).unwrap_err();
    assert!(
        e.contains("row `y`, column `b`") && e.contains("2.47") && e.contains("2.48"),
        "{e}"
    );
    // The skipped column is the machine's: it may differ.
    let slower = doc.replace("0.8 |", "0.9 |");
    assert_eq!(
        agree(&table_after(&slower, header), &rows, header, &[2]),
        Ok(())
    );
}

/// `cdsim compare` of the shipped scenarios `names`: its table's header and rows.
fn compare(names: &[&str]) -> (String, Vec<String>) {
    let assets = cdsim_suite::assets().join("scenarios");
    let paths: Vec<_> = names
        .iter()
        .map(|n| assets.join(format!("{n}.toml")))
        .collect();
    let mut out = Vec::new();
    cdsim::studies::compare::compare_modes(&paths, None, &Registry::builtin(), &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_owned();
    (header, lines.skip(1).map(str::to_owned).collect())
}

#[test]
fn the_compare_tables_of_results_and_readme_are_the_command_s() {
    let (header, generated) = compare(&["hole_x", "hole_y", "hole_z"]);
    let header = header.as_str();
    let results = doc("docs/results.md");
    agree(&table_after(&results, header), &generated, header, &[]).unwrap_or_else(|e| {
        panic!("docs/results.md, the `cdsim compare` table: {e}; regenerate it with the command")
    });

    // The README's digest of the same runs: e_K of cds_cms, cms_only and the same-trace fixed
    // profile, the paper's, and the lateral peaks of cds_cms and fixed.
    let readme_header = "| scenario | e_K final cds_cms | cms_only | fixed (same trace) | the paper | peak lateral force cds_cms / fixed |";
    let row = |scenario: &str, mode: &str| -> Vec<String> {
        generated
            .iter()
            .map(|r| cells(r).into_iter().map(str::to_owned).collect::<Vec<_>>())
            .find(|c| c[0] == scenario && c[1].starts_with(mode))
            .unwrap_or_else(|| panic!("no {scenario} {mode} row"))
    };
    let digest: Vec<String> = ["hole_x", "hole_y", "hole_z"]
        .iter()
        .map(|s| {
            let paper = cdsim::scenario::paper::paper_e_k(s)
                .map_or("—".to_owned(), |p| format!("{:.0} %", 100.0 * p));
            format!(
                "| {s} | {} | {} | {} | {paper} | {} / {} N |",
                row(s, "cds_cms")[2],
                row(s, "cms_only")[2],
                row(s, "fixed")[2],
                row(s, "cds_cms")[6],
                row(s, "fixed")[6]
            )
        })
        .collect();
    let readme = doc("README.md");
    agree(
        &table_after(&readme, readme_header),
        &digest,
        readme_header,
        &[],
    )
    .unwrap_or_else(|e| {
        panic!("README.md, \"Results at a glance\": {e}; regenerate it from `cdsim compare`")
    });
}

#[test]
fn the_robots_compare_table_of_results_is_the_command_s() {
    let (header, generated) = compare(&["panda_hole_z", "xarm7_hole_z", "xarm7_panda_hole_z"]);
    let header = header.as_str();
    let results = doc("docs/results.md");
    let section = &results[results.find("## Robots").expect("a Robots section")..];
    agree(&table_after(section, header), &generated, header, &[]).unwrap_or_else(|e| {
        panic!("docs/results.md, \"Robots\": {e}; regenerate it with the `cdsim compare` it names")
    });
}

#[test]
fn the_nist_compare_table_of_results_is_the_command_s() {
    let names: Vec<String> = ["x", "y", "z"]
        .iter()
        .flat_map(|a| {
            cdsim::scenario::parts::NistPart::ALL
                .iter()
                .map(move |p| format!("nist/{}_{a}", p.name()))
        })
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let (header, generated) = compare(&names);
    let header = header.as_str();
    let results = doc("docs/results.md");
    let section = &results[results.find("## NIST task board").expect("a NIST section")..];
    agree(&table_after(section, header), &generated, header, &[]).unwrap_or_else(|e| {
        panic!(
            "docs/results.md, \"NIST task board\": {e}; regenerate it with the `cdsim compare` it names"
        )
    });
}

#[test]
fn the_convergence_table_of_physics_is_the_command_s() {
    let s = cdsim_suite::load("hole_z");
    let mut out = Vec::new();
    let rows = converge::run(&s, &Study::default(), &mut out, None).unwrap();
    let generated: Vec<String> = rows.iter().map(converge::Row::markdown).collect();
    let header = converge::HEADER.lines().next().unwrap();
    let wall = cells(header).len() - 1;
    agree(
        &table_after(&doc("docs/physics.md"), header),
        &generated,
        header,
        &[wall],
    )
    .unwrap_or_else(|e| {
        panic!(
            "docs/physics.md, the `cdsim converge` table: {e}; regenerate it with \
                 `cdsim converge assets/scenarios/hole_z.toml`"
        )
    });
}

#[test]
fn the_board_convergence_table_of_physics_is_the_command_s() {
    use converge::Knob;
    let s = cdsim_suite::load("nist/round_4_z");
    let mut study = Study::default();
    for (knob, values) in &mut study.axes {
        match knob {
            Knob::PredictionDistance => *values = vec![0.0002, 0.0005, 0.001, 0.002],
            Knob::ContactFrequency => *values = vec![240.0, 453.6, 907.0, 1814.0],
            _ => {}
        }
    }
    let mut out = Vec::new();
    let rows = converge::run(&s, &study, &mut out, None).unwrap();
    let generated: Vec<String> = rows.iter().map(converge::Row::markdown).collect();
    let header = converge::HEADER.lines().next().unwrap();
    let wall = cells(header).len() - 1;
    let physics = doc("docs/physics.md");
    let section = &physics[physics
        .find("## Contacts at the board's tolerances")
        .expect("a section on the board's tolerances")..];
    agree(&table_after(section, header), &generated, header, &[wall]).unwrap_or_else(|e| {
        panic!(
            "docs/physics.md, \"Contacts at the board's tolerances\": the `cdsim converge` table: \
             {e}; regenerate it with the command it names"
        )
    });
}
