"""Every example under examples/python runs (as a user would, from the repository root)."""

import subprocess
import sys

from conftest import ROOT, scenario


def run(*args):
    r = subprocess.run([sys.executable, *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_fixed_stiffness():
    assert "fixed 400" in run("examples/python/fixed_stiffness.py")


def test_paper_gain():
    out = run("examples/python/paper_gain.py")
    assert "k_ps = 1.0" in out and "python loop" in out


def test_random_episode():
    out = run("examples/python/random_episode.py")
    assert "impedance:" in out and "joint:" in out


def test_read_sweep(cdsim_bin, tmp_path):
    import subprocess as sp

    sp.run([cdsim_bin, "sweep", str(ROOT / "assets/sweeps/smoke.toml"), "--out", str(tmp_path / "s")],
           check=True, capture_output=True)
    sp.run([cdsim_bin, "run", scenario("hole_z"), "--out", str(tmp_path / "r.rrd")], check=True,
           capture_output=True)
    out = run("examples/python/read_sweep.py", tmp_path / "s", tmp_path / "r.rrd")
    assert "cds_cms" in out and "ticks" in out
