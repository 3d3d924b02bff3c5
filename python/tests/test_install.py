"""The package as a user installs it: a fresh venv, ``pip install ./python[gym]``, then from a
folder outside the repository the shipped scenario runs and ``gym.make`` needs no path. The
build is the tests' own (``CARGO_TARGET_DIR`` is passed through), so only the wheel is made
again. Set ``CDSIM_SKIP_INSTALL_TEST=1`` to skip it on a machine without PyPI."""

import os
import subprocess
import sys
import textwrap

import pytest

from conftest import ROOT

SCRIPT = textwrap.dedent(
    """
    import json, os, sys
    import cdsim, gymnasium as gym
    assert not os.path.exists(os.path.join(os.getcwd(), "assets")), "run from outside the repo"
    assert "site-packages" in cdsim.__file__, cdsim.__file__
    s = cdsim.run(cdsim.scenario_path("hole_z"))
    env = gym.make("cdsim/PegInHole-v0")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    env.close()
    print(json.dumps({"steps": s["steps"], "stop": s["stop"]["kind"], "success": s["success"],
                      "obs": len(obs)}))
    """
)


@pytest.mark.skipif(os.environ.get("CDSIM_SKIP_INSTALL_TEST") == "1", reason="asked to skip")
def test_a_fresh_venv_outside_the_repository_runs_hole_z_and_the_env(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = str(venv / "bin" / "python")
    env = dict(os.environ)
    env.setdefault("CARGO_TARGET_DIR", str(ROOT / "target"))
    pip = subprocess.run(
        [python, "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
         f"{ROOT / 'python'}[gym]"],
        capture_output=True, text=True, env=env, cwd=tmp_path,
    )
    assert pip.returncode == 0, pip.stderr[-3000:]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = subprocess.run([python, "-c", SCRIPT], capture_output=True, text=True, cwd=elsewhere,
                         env={**env, "CDSIM_ASSETS": str(tmp_path / "cache")})
    assert out.returncode == 0, out.stderr[-3000:]
    assert '"steps": 8000' in out.stdout and '"stop": "completed"' in out.stdout, out.stdout
    assert '"success": true' in out.stdout, out.stdout
