//! A check as JUnit XML, for CI.

use crate::studies::baseline::result::ScenarioCheck;

/// A JUnit report of a check that could not run: one test case in error.
pub(super) fn junit_error(message: &str) -> String {
    let m = xml_escape(message);
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"cdsim check\" tests=\"1\" failures=\"0\" errors=\"1\">\n  <testsuite name=\"cdsim check\" tests=\"1\" failures=\"0\" errors=\"1\">\n    <testcase classname=\"cdsim\" name=\"check\"><error message=\"{m}\" type=\"error\">{m}</error></testcase>\n  </testsuite>\n</testsuites>\n"
    )
}

/// `s` with the five characters XML and HTML reserve escaped.
pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// The checks as JUnit XML: a `testsuite` per scenario, a `testcase` per metric per mode
/// (`classname` `<scenario>.<mode>`), a `failure` with value, baseline and tolerance.
pub fn junit(checks: &[ScenarioCheck]) -> String {
    let total: usize = checks.iter().map(|c| c.rows.len()).sum();
    let failures: usize = checks
        .iter()
        .map(|c| c.rows.iter().filter(|r| !r.pass).count())
        .sum();
    let time: f64 = checks.iter().flat_map(|c| c.wall_time_s.values()).sum();
    let mut x = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"cdsim check\" tests=\"{total}\" failures=\"{failures}\" errors=\"0\" time=\"{time:.3}\">\n"
    );
    for c in checks {
        let fails = c.rows.iter().filter(|r| !r.pass).count();
        let t: f64 = c.wall_time_s.values().sum();
        x.push_str(&format!(
            "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{fails}\" errors=\"0\" skipped=\"0\" time=\"{t:.3}\">\n",
            xml_escape(&c.scenario),
            c.rows.len()
        ));
        if !c.changed_settings.is_empty() {
            x.push_str(&format!(
                "    <properties><property name=\"changed_settings\" value=\"{}\"/></properties>\n",
                xml_escape(&c.changed_settings.join(", "))
            ));
        }
        for r in &c.rows {
            let class = xml_escape(&format!("{}.{}", c.scenario, r.mode));
            let name = xml_escape(&r.metric);
            if r.pass {
                x.push_str(&format!(
                    "    <testcase classname=\"{class}\" name=\"{name}\" time=\"0\"/>\n"
                ));
            } else {
                let msg = xml_escape(&format!(
                    "{} = {} against the baseline {} (difference {:+}, tolerance {})",
                    r.metric,
                    r.now,
                    r.baseline,
                    r.now - r.baseline,
                    r.tolerance
                ));
                x.push_str(&format!(
                    "    <testcase classname=\"{class}\" name=\"{name}\" time=\"0\"><failure message=\"{msg}\" type=\"regression\">{msg}</failure></testcase>\n"
                ));
            }
        }
        x.push_str("  </testsuite>\n");
    }
    x.push_str("</testsuites>\n");
    x
}
