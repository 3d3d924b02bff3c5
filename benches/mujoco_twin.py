#!/usr/bin/env python3
"""A MuJoCo twin of a cdsim cell, timed in the same run as cdsim's criterion benches.

    python3 -m pip install './python[mujoco]'    # not part of the test command
    python3 benches/mujoco_twin.py [assets/scenarios/hole_z.toml] [--no-criterion]

The twin is ``cdsim.mujoco``'s (the model of ``MujocoPlant``, generated from the scenario's URDF
and the very boxes rapier gets: docs/physics.md, "A second engine"), here with one 1 ms step per
tick as cdsim's (1 kHz, 1 substep), where the plant takes as many as keep the contact as soft as
cdsim's (4 for this part); every joint a spring of the scenario's joint stiffness towards the held
posture, damped at ζ of ``[physics]`` with MuJoCo's own joint-space inertia.

Two states are timed, as ``benches/closed_loop.rs`` times cdsim's:
- free: the arms holding the scenario's start posture, the peg out of the hole;
- in contact: the posture of a cdsim run of the scenario driven 3 mm below the hole's bottom
  (``task.depth`` + 3 mm, no misalignment: the bench's world), held there and pressed down the
  hole axis with the 3 N cdsim's F/T sensor reads in that state.

It prints µs per simulated ms of both and their ratios to criterion's medians of
``physics_tick_free`` and ``physics_tick_in_contact`` (one tick = 1 simulated ms), run by this
script first (``--no-criterion`` reuses criterion's last estimates under the target dir).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
CDSIM = TARGET / "release" / "cdsim"

def pressed_posture(scenario: Path, toml_text: str, depth: float) -> list[float]:
    """The final joint angles of a cdsim run driven 3 mm below the hole's bottom."""
    text = re.sub(r'(?m)^urdf\s*=\s*"([^"]+)"',
                  lambda m: f'urdf = "{(scenario.parent / m.group(1)).resolve()}"', toml_text)
    edits = {"depth": depth + 0.003, "misalignment_offset": "[0.0, 0.0]",
             "misalignment_tilt": "[0.0, 0.0]"}
    task = re.search(r"(?ms)^\[task\].*?(?=^\[|\Z)", text)
    body = task.group(0)
    for k, v in edits.items():
        body, n = re.subn(rf"(?m)^{k}\s*=.*$", f"{k} = {v}", body)
        if n == 0:
            body = body.rstrip("\n") + f"\n{k} = {v}\n"
    text = text[:task.start()] + body + text[task.end():]
    with tempfile.TemporaryDirectory() as d:
        s = Path(d) / "pressed.toml"
        s.write_text(text)
        out = Path(d) / "summary.json"
        subprocess.run([str(CDSIM), "run", str(s), "--no-record", "--summary", str(out)],
                       check=True, capture_output=True)
        summary = json.loads(out.read_text())
    return summary["q_a_final"] + summary["q_b_final"]


def criterion_medians() -> dict[str, float]:
    out = {}
    for name in ("physics_tick_free", "physics_tick_in_contact"):
        f = TARGET / "criterion" / name / "new" / "estimates.json"
        out[name] = json.loads(f.read_text())["median"]["point_estimate"] / 1e3  # ns → µs
    return out


def time_steps(model, data, steps: int, push=None) -> tuple[float, float, float]:
    """µs per step (the median of 7 chunks: this kind of machine is noisy, as criterion's
    medians are); mean contacts and constraint rows per step."""
    import mujoco

    ncon = nefc = 0
    for _ in range(200):  # settle
        if push is not None:
            push(data)
        mujoco.mj_step(model, data)
    chunks, per = [], max(1, steps // 7)
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(per):
            if push is not None:
                push(data)
            mujoco.mj_step(model, data)
            ncon += data.ncon
            nefc += data.nefc
        chunks.append((time.perf_counter() - t0) / per * 1e6)
    n = 7 * per
    return float(np.median(chunks)), ncon / n, nefc / n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "assets/scenarios/hole_z.toml"))
    ap.add_argument("--no-criterion", action="store_true", help="reuse criterion's last estimates")
    ap.add_argument("--steps", type=int, default=4000, help="MuJoCo steps timed per state")
    ap.add_argument("--xml", help="also write the twin's MJCF here")
    args = ap.parse_args()
    try:
        import mujoco

        import cdsim
        import cdsim.mujoco
    except ImportError:
        print("cdsim.mujoco needs MuJoCo: python3 -m pip install './python[mujoco]'", file=sys.stderr)
        return 2
    import tomllib

    scenario = Path(args.scenario).resolve()
    text = scenario.read_text()
    spec = tomllib.loads(text)
    zeta = spec.get("physics", {}).get("damping_ratio", 0.7)

    if not args.no_criterion:
        subprocess.run(["cargo", "bench", "--bench", "closed_loop", "--", "physics_tick",
                        "--warm-up-time", "1", "--measurement-time", "3"], cwd=ROOT, check=True)
    elif not CDSIM.exists():
        subprocess.run(["cargo", "build", "--release", "--bin", "cdsim"], cwd=ROOT, check=True)
    ours = criterion_medians()

    # One MuJoCo step per cdsim tick (the plant's own default takes more: see the docstring).
    plant = cdsim.mujoco.MujocoPlant(scenario, substeps=1)
    if args.xml:
        Path(args.xml).write_text(plant.xml)
    model, data = plant.model, plant.data
    report = plant.description["inspect"]
    k = np.array(report["K_joint"])
    kinematics = cdsim.Kinematics(scenario)

    def hold(q: np.ndarray) -> None:
        """The cell at rest at q, held there by springs of stiffness k, damping 2ζ√(k m_ii(q));
        its object and tool where cdsim's kinematics puts them (the URDF read the same way)."""
        plant.reset(q)
        m = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m)
        model.jnt_stiffness[:] = k
        model.qpos_spring[:] = q
        model.dof_damping[:] = 2.0 * zeta * np.sqrt(k * np.diag(m))
        obj, tool = kinematics.frames(q)
        for name, want, got in (("object", obj, plant.flange(0) @ plant.T_flange_obj),
                                ("tool", tool, plant.flange(1) @ plant.T_flange_tool)):
            if np.abs(want - got).max() > 1e-6:
                raise SystemExit(f"the twin's {name} is {np.abs(want - got).max():.2e} off cdsim's: the twin is wrong")

    rows = []
    hold(plant.q0)
    rows.append(("free", ours["physics_tick_free"], *time_steps(model, data, args.steps)))

    depth = spec.get("task", {}).get("depth", 0.04)
    q_pressed = np.array(pressed_posture(scenario, text, depth))
    hold(q_pressed)
    into_hole = -kinematics.frames(q_pressed)[0][:3, 2]  # the hole runs along −z of Σ_obj
    peg_body = plant._peg_body

    def push(d):
        d.xfrc_applied[peg_body, :3] = 3.0 * into_hole

    rows.append(("in contact", ours["physics_tick_in_contact"], *time_steps(model, data, args.steps, push)))

    print(f"\nMuJoCo {mujoco.__version__} twin of {scenario.name} ({len(report['geometry']['block'])} block boxes), "
          f"1 simulated ms per step; cdsim: criterion medians")
    print("| state | cdsim (µs/ms) | MuJoCo (µs/ms) | ratio | MuJoCo contacts | MuJoCo constraint rows |")
    print("|---|---|---|---|---|---|")
    for name, ours_us, mj_us, ncon, nefc in rows:
        print(f"| {name} | {ours_us:.1f} | {mj_us:.1f} | {ours_us / mj_us:.2f}× | {ncon:.1f} | {nefc:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
