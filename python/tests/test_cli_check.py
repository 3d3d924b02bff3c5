"""`cdsim check` for CI: its JUnit report read by a JUnit parser (junitparser), a metric per test
case, a regression as a failure with value, baseline and tolerance; `--json` the same rows."""

import json
import subprocess

from junitparser import Failure, JUnitXml

from conftest import ASSETS, scenario


def test_check_junit_passes_and_is_a_test_case_per_metric(cdsim_bin, tmp_path):
    xml = tmp_path / "check.xml"
    r = subprocess.run([cdsim_bin, "check", scenario("hole_z"), "--mode", "cds_cms", "--junit", str(xml),
                        "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["passed"] and report["scenarios"][0]["changed_settings"] == []
    suites = list(JUnitXml.fromfile(str(xml)))
    cases = [c for s in suites for c in s]
    assert len(cases) == len(report["scenarios"][0]["rows"]) >= 10
    assert all(c.is_passed for c in cases)
    assert {c.classname for c in cases} == {"hole_z.cds_cms"}


def test_a_regression_is_a_junit_failure_with_value_baseline_and_tolerance(cdsim_bin, tmp_path):
    # The friction doubled (0.4 → 0.8): the check's own catch test, with the field named.
    text = open(scenario("hole_z")).read().replace("friction = 0.4", "friction = 0.8")
    text = text.replace('urdf = "../urdf/', f'urdf = "{ASSETS}/urdf/')
    changed = tmp_path / "hole_z.toml"
    changed.write_text(text)
    xml = tmp_path / "check.xml"
    r = subprocess.run([cdsim_bin, "check", str(changed), "--baseline", str(ASSETS / "baselines/hole_z.json"),
                        "--mode", "cds_cms", "--allow-changed-scenario", "--junit", str(xml)],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "physics.friction" in r.stdout
    cases = [c for s in JUnitXml.fromfile(str(xml)) for c in s]
    failures = [c for c in cases if not c.is_passed]
    assert failures
    for c in failures:
        (f,) = [x for x in c.result if isinstance(x, Failure)]
        assert "against the baseline" in f.message and "tolerance" in f.message
