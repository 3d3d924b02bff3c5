//! Contact-force regression: the shipped scenarios against assets/baselines, a deliberate physical
//! change caught, bit-identical reruns, and baseline files that cannot be trusted refused.

use cdsim::Error;
use cdsim::run::Summary;
use cdsim::studies::baseline;
use cdsim::studies::baseline::Entry;
use cdsim_controller::controller::Mode;

const CDS_CMS: Entry = Entry::Paper(Mode::CdsCms);

/// `name` against its baseline in every mode; the fresh runs' summaries.
fn check_scenario(name: &str) -> Vec<Summary> {
    let s = cdsim_suite::load(name);
    let file = baseline::baseline_path(&s.path, &s.spec().name);
    let base = baseline::load(&file, name).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(base.modes.len(), 3, "{name}: every mode has a baseline");
    let mut runs = Vec::new();
    for (mode, entry) in &base.modes {
        let now = baseline::run_entry(&s, mode, &Default::default()).unwrap();
        let rows = baseline::compare(mode, entry, &now);
        assert!(
            rows.iter().all(|r| r.pass),
            "{name}:\n{}",
            baseline::table(&rows)
        );
        runs.push(now);
    }
    runs
}

#[test]
fn hole_x_matches_its_baseline() {
    check_scenario("hole_x");
}

#[test]
fn hole_y_matches_its_baseline() {
    check_scenario("hole_y");
}

#[test]
fn hole_z_matches_its_baseline() {
    check_scenario("hole_z");
}

#[test]
fn panda_hole_z_matches_its_baseline() {
    check_scenario("panda_hole_z");
}

#[test]
fn xarm7_hole_z_matches_its_baseline() {
    check_scenario("xarm7_hole_z");
}

#[test]
fn xarm7_panda_hole_z_matches_its_baseline() {
    check_scenario("xarm7_panda_hole_z");
}

/// The NIST task board's parts (`assets/scenarios/nist/`), one test per hole axis; in every mode
/// the soft contact's deepest overlap stays below the stated quarter of the radial clearance
/// (docs/physics.md, "Contacts at the board's tolerances").
fn check_nist(axis: &str) {
    for part in cdsim::scenario::parts::NistPart::ALL {
        let name = format!("nist/{}_{axis}", part.name());
        for run in check_scenario(&name) {
            let p = run.physics.unwrap();
            assert!(
                p.peak_penetration_share < 0.25,
                "{name}: penetration {:.1} µm, {:.1} % of the radial clearance",
                1e6 * p.peak_penetration_m,
                100.0 * p.peak_penetration_share
            );
        }
    }
}

#[test]
fn nist_parts_along_x_match_their_baselines() {
    check_nist("x");
}

#[test]
fn nist_parts_along_y_match_their_baselines() {
    check_nist("y");
}

#[test]
fn nist_parts_along_z_match_their_baselines() {
    check_nist("z");
}

/// hole_z's cds_cms baseline, a fresh run of hole_z with `edit` applied, and the metrics of
/// that run past their tolerance.
fn check_edited(edit: (&str, toml::Value)) -> (baseline::ModeBaseline, Summary, Vec<String>) {
    let s = cdsim_suite::load("hole_z");
    let base = baseline::load(&baseline::baseline_path(&s.path, "hole_z"), "hole_z").unwrap();
    let s = cdsim_suite::edit(&s, &[edit]);
    let now = baseline::run_physics(&s, Mode::CdsCms).unwrap();
    let failed = baseline::compare(&CDS_CMS, &base.modes[&CDS_CMS], &now)
        .into_iter()
        .filter(|r| !r.pass)
        .map(|r| r.metric)
        .collect();
    (base.modes[&CDS_CMS].clone(), now, failed)
}

#[test]
fn doubled_friction_fails_the_check() {
    let friction = cdsim_suite::load("hole_z").spec().physics.friction;
    let (base, now, failed) = check_edited(("physics.friction", (2.0 * friction).into()));
    assert!(
        failed.iter().any(|m| m == "peak_axial_force_n"),
        "the check missed friction ×2: {failed:?}"
    );
    // The insertion's work is mostly wall friction, ∫ μ N d(depth): doubling μ about doubles it
    // (measured 3.0 → 5.9 mJ), and it is bounded by the peak axial force times the stroke.
    let base_work = base.metrics["insertion_work_j"].value;
    let p = now.physics.as_ref().unwrap();
    let ratio = p.insertion_work_j / base_work;
    assert!(
        (1.6..=2.4).contains(&ratio),
        "work × {ratio} for friction × 2"
    );
    assert!(
        p.insertion_work_j > 0.0
            && p.insertion_work_j <= p.peak_axial_force_n * p.max_insertion_depth_m,
        "{p:?}"
    );
}

#[test]
fn halved_clearance_fails_the_check() {
    let clearance = cdsim_suite::load("hole_z").spec().hole.clearance;
    let (_, _, failed) = check_edited(("hole.clearance", (0.5 * clearance).into()));
    // 0.2 mm instead of 0.4 mm: the peg stalls in the bore (measured at 36.3 of 40 mm).
    let has = |m: &str| failed.iter().any(|f| f == m);
    assert!(
        has("success") && has("contact_impulse_ns"),
        "the check missed a halved clearance: {failed:?}"
    );
}

#[test]
fn same_scenario_twice_gives_bit_identical_physics_summaries() {
    let s = cdsim_suite::load("hole_y");
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    let a = strip(serde_json::to_value(baseline::run_physics(&s, Mode::CdsCms).unwrap()).unwrap());
    let b = strip(serde_json::to_value(baseline::run_physics(&s, Mode::CdsCms).unwrap()).unwrap());
    assert_eq!(a, b);
}

#[test]
fn untrustworthy_baselines_say_how_to_rebless() {
    let dir = tempfile::tempdir().unwrap();
    let missing = baseline::load(&dir.path().join("none.json"), "x.toml").unwrap_err();
    assert!(matches!(missing, Error::Baseline { .. }));
    assert!(missing.to_string().contains("no baseline"), "{missing}");
    assert!(
        missing.to_string().contains("cdsim bless x.toml"),
        "{missing}"
    );

    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{ \"format\": 1, ").unwrap();
    let e = baseline::load(&bad, "x.toml").unwrap_err();
    assert!(
        matches!(e, Error::Baseline { .. })
            && e.to_string().contains("malformed")
            && e.to_string().contains("re-bless"),
        "{e}"
    );

    let shipped = cdsim_suite::assets().join("baselines/hole_z.json");
    let text = std::fs::read_to_string(shipped)
        .unwrap()
        .replacen(rapier3d_version(), "0.35.0", 1);
    let other = dir.path().join("other.json");
    std::fs::write(&other, text).unwrap();
    let e = baseline::load(&other, "x.toml").unwrap_err();
    assert!(matches!(e, Error::Baseline { .. }), "{e}");
    assert!(
        e.to_string().contains("rapier 0.35.0") && e.to_string().contains("re-bless"),
        "{e}"
    );
}

fn rapier3d_version() -> &'static str {
    // The version the baselines record is the locked one.
    let lock = include_str!("../Cargo.lock");
    let at = lock.find("name = \"rapier3d\"\nversion = \"").unwrap()
        + "name = \"rapier3d\"\nversion = \"".len();
    let v = &lock[at..at + lock[at..].find('"').unwrap()];
    Box::leak(v.to_owned().into_boxed_str())
}

#[test]
fn baselines_record_the_locked_rapier_version() {
    for (name, _) in cdsim_suite::SHIPPED {
        let s = cdsim_suite::load(name);
        let base = baseline::load(&baseline::baseline_path(&s.path, name), name).unwrap();
        assert_eq!(base.rapier_version, rapier3d_version());
    }
}

#[test]
fn a_float_level_change_of_representation_stays_within_tolerance() {
    // The same physics in units of 1/1024 m instead of millimetres rounds differently everywhere:
    // the tolerances must absorb that (measured: at most 30 % of a tolerance, on hole_y cds_cms),
    // while friction × 2 moves peak forces past them (doubled_friction_fails_the_check).
    let s = cdsim_suite::load("hole_y");
    let base = baseline::load(&baseline::baseline_path(&s.path, "hole_y"), "hole_y").unwrap();
    let s = cdsim_suite::edit(&s, &[("physics.length_unit", 1024.0.into())]);
    let now = baseline::run_physics(&s, Mode::CdsCms).unwrap();
    let rows = baseline::compare(&CDS_CMS, &base.modes[&CDS_CMS], &now);
    assert!(rows.iter().all(|r| r.pass), "{}", baseline::table(&rows));
    // It is a real perturbation, not the same numbers.
    assert!(rows.iter().any(|r| r.now.to_bits() != r.baseline.to_bits()));
}

/// An edit of a baseline file's JSON.
type Edit = fn(&mut serde_json::Value);

#[test]
fn baselines_that_compare_nothing_or_pass_anything_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let shipped: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(cdsim_suite::assets().join("baselines/hole_z.json")).unwrap(),
    )
    .unwrap();
    let edits: [(&str, Edit); 6] = [
        ("no modes", |v| v["modes"] = serde_json::json!({})),
        ("unknown mode", |v| {
            let m = v["modes"]["cds_cms"].clone();
            v["modes"] = serde_json::json!({ "cds": m });
        }),
        ("no metrics", |v| {
            v["modes"]["cds_cms"]["metrics"] = serde_json::json!({})
        }),
        ("huge tolerance", |v| {
            v["modes"]["cds_cms"]["metrics"]["peak_axial_force_n"]["tolerance"] =
                serde_json::json!(1e12)
        }),
        ("a spread and tolerance made to pass anything", |v| {
            let m = &mut v["modes"]["cds_cms"]["metrics"]["peak_axial_force_n"];
            let floor = m["floor"].as_f64().unwrap();
            m["spread"] = serde_json::json!(1e6);
            m["tolerance"] = serde_json::json!(2e6 + floor);
        }),
        ("old format", |v| v["format"] = serde_json::json!(1)),
    ];
    for (what, edit) in edits {
        let mut v = shipped.clone();
        edit(&mut v);
        let p = dir.path().join("b.json");
        std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
        let e = baseline::load(&p, "x.toml").unwrap_err();
        assert!(e.to_string().contains("malformed baseline"), "{what}: {e}");
    }
    // A misspelt mode of the paper's controller is refused by name, not read as a controller
    // kind of its own.
    let mut v = shipped.clone();
    let m = v["modes"]["cms_only"].clone();
    v["modes"]["cms_onyl"] = m;
    let p = dir.path().join("misspelt.json");
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    let e = baseline::load(&p, "x.toml").unwrap_err().to_string();
    assert!(
        e.contains("modes.cms_onyl") && e.contains("cds_cms, cms_only, fixed"),
        "{e}"
    );
    // The shipped one is fine.
    let p = dir.path().join("ok.json");
    std::fs::write(&p, serde_json::to_string(&shipped).unwrap()).unwrap();
    assert!(baseline::load(&p, "x.toml").is_ok());
}

/// Every pinned metric of every shipped baseline catches a 20 % change either way, through the
/// check itself: each mode's fresh run with one metric scaled fails on that metric alone.
#[test]
fn a_20_percent_change_of_any_pinned_metric_fails_the_check() {
    let mut checked = 0;
    for (name, _) in cdsim_suite::SHIPPED {
        let s = cdsim_suite::load(name);
        let base = baseline::load(&baseline::baseline_path(&s.path, name), name).unwrap();
        for (mode, entry) in &base.modes {
            let now = baseline::run_entry(&s, mode, &Default::default()).unwrap();
            let json = serde_json::to_value(&now).unwrap();
            for (metric, m) in &entry.metrics {
                if m.value.is_nan() || m.value == 0.0 {
                    continue;
                }
                assert!(m.note.is_none(), "{name} {mode} {metric}: {:?}", m.note);
                for factor in [1.2, 0.8] {
                    let mut v = json.clone();
                    let slot = match metric.as_str() {
                        "k_cms1_final" => &mut v["k_cms_final"][0],
                        "k_cms2_final" => &mut v["k_cms_final"][1],
                        key => &mut v[key],
                    };
                    let x = slot
                        .as_f64()
                        .unwrap_or_else(|| panic!("{metric} not in the summary"));
                    *slot = serde_json::json!(x * factor);
                    let changed: cdsim::metrics::summary::Summary =
                        serde_json::from_value(v).unwrap();
                    let failed: Vec<String> = baseline::compare(mode, entry, &changed)
                        .into_iter()
                        .filter(|r| !r.pass)
                        .map(|r| r.metric)
                        .collect();
                    assert!(
                        failed.len() == 1 && &failed[0] == metric,
                        "{name} {mode} {metric} × {factor}: failed {failed:?}"
                    );
                    checked += 1;
                }
            }
        }
    }
    // 9 entries of 12 metrics, less the few left unpinned with their reason (hole_x cms_only's
    // chaotic peaks): most of the baselines' metrics are pinned and tested here.
    let unpinned: usize = cdsim_suite::SHIPPED
        .iter()
        .map(|(name, _)| {
            let s = cdsim_suite::load(name);
            let b = baseline::load(&baseline::baseline_path(&s.path, name), name).unwrap();
            b.modes.values().map(|m| m.unpinned.len()).sum::<usize>()
        })
        .sum();
    assert!(unpinned <= 6, "{unpinned} metrics unpinned");
    assert_eq!(checked, 2 * (9 * 12 - unpinned), "{checked}");
}
