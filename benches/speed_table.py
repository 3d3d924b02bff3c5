#!/usr/bin/env python3
"""cdsim's speed beside MuJoCo's and robosuite's, measured side by side in one run on this
machine (a benchmark script, not a test; absolute times do not carry between machines, ratios
do). One command:

    python3 benches/speed_table.py [--capsule ../shared/bench/mujoco-twin] [--seconds 10]
                                   [--no-criterion] [--no-robosuite] [--json PATH]

It prints one Markdown table (and writes it as JSON with ``--json PATH``):

- the free and in-contact physics tick (criterion medians of ``benches/closed_loop.rs``) against
  the project's MuJoCo twin (``benches/mujoco_twin.py``, the same 97 boxes and cylinder peg) and,
  with ``--capsule``, the cheaper capsule-in-33-boxes model a MuJoCo user would write first;
- the paper's controller tick (``benches/controller_tick.rs``, cds_cms: from a fresh copy, and
  ticked along the task as the loop ticks it) against that model's free step;
- a whole 8 s hole_z run (``cdsim run --no-record``, best of 3);
- environment steps a second of ``cdsim.VecEnv`` (impedance actions, 10 ms, seeded random
  actions) for 1, 2, … environments up to this machine's cores and for 2× and 4× as many, each
  count's speed-up (the median of the rounds' own ratios, and the ratio of the medians), and
  the *lockstep bound* up to the cores: the speed-up if a batched step lasted as long as its
  slowest environment's step (drawn from one environment's step times) and nothing else cost;
- robosuite 1.5.2's TwoArmPegInHole (two Pandas, OSC at 20 Hz) stepped with random actions, in
  its own venv under ``~/.cache/cdsim-robosuite`` that this script makes (robosuite needs mujoco
  3.3.x; nothing of it reaches the test command), in environment steps and simulated seconds a
  second; cdsim's one environment against it, at the paper's 1 ms tick and at robosuite's own
  2 ms step (``controller.rate_hz = 500``; what that tick moves: ``cdsim converge``'s tick-rate
  rows, docs/physics.md).

Needs ``pip install ./python[gym] mujoco`` in the running Python and the Rust toolchain.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
HOLE_Z = ROOT / "assets" / "scenarios" / "hole_z.toml"
ROBOSUITE_VENV = Path.home() / ".cache" / "cdsim-robosuite"
# robosuite's MuJoCo step (2 ms) as cdsim's tick: the like-for-like rate beside the paper's 1 kHz.
ROBOSUITE_TICK_HZ = 500.0

ROBOSUITE_PROBE = r"""
import json, sys, time
import numpy as np
import robosuite as suite
seconds = float(sys.argv[1])
env = suite.make("TwoArmPegInHole", robots=["Panda", "Panda"], has_renderer=False,
                 has_offscreen_renderer=False, use_camera_obs=False, control_freq=20,
                 horizon=10**9, ignore_done=True)
env.reset()
rng = np.random.default_rng(0)
low, high = env.action_spec
for _ in range(20):
    env.step(rng.uniform(low, high))
n, t0 = 0, time.perf_counter()
while time.perf_counter() - t0 < seconds:
    env.step(rng.uniform(low, high))
    n += 1
wall = time.perf_counter() - t0
print(json.dumps({"steps_per_s": n / wall, "control_freq": env.control_freq,
                  "robosuite": suite.__version__}))
"""


def criterion(name: str) -> float:
    """criterion's last median of bench ``name`` (µs)."""
    f = TARGET / "criterion" / name / "new" / "estimates.json"
    return json.loads(f.read_text())["median"]["point_estimate"] / 1e3


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    print("$", " ".join(str(c) for c in cmd), file=sys.stderr, flush=True)
    return subprocess.run(cmd, check=True, **kw)


def benches(again: bool) -> dict[str, float]:
    """criterion's medians of the two physics ticks and the paper's tick (µs), run first unless
    ``again`` is false (then its last estimates under the target dir)."""
    if again:
        run(["cargo", "bench", "--bench", "closed_loop", "--", "^physics_tick_(free|in_contact)$",
             "--warm-up-time", "1", "--measurement-time", "4"], cwd=ROOT)
        run(["cargo", "bench", "--bench", "controller_tick", "--", "cds_cms",
             "--warm-up-time", "1", "--measurement-time", "4"], cwd=ROOT)
    return {
        "free": criterion("physics_tick_free"),
        "contact": criterion("physics_tick_in_contact"),
        # criterion's folder of the bench id "controller_tick/cds_cms".
        "controller": criterion("controller_tick_cds_cms"),
        "controller_in_loop": criterion("controller_tick_in_loop_cds_cms"),
    }


def twin() -> dict[str, float]:
    """The project's twin: its table's MuJoCo column, µs per simulated ms."""
    out = run([sys.executable, str(ROOT / "benches" / "mujoco_twin.py"), "--no-criterion"],
              cwd=ROOT, capture_output=True, text=True).stdout
    rows = dict(re.findall(r"^\| (free|in contact) \| [\d.]+ \| ([\d.]+) \|", out, re.M))
    return {"free": float(rows["free"]), "contact": float(rows["in contact"])}


def capsule(folder: Path) -> dict[str, float]:
    """The capsule model's dt = 1 ms rows, µs per simulated ms."""
    out = Path("/tmp/cdsim_capsule.json")
    run([sys.executable, str(folder / "bench_cell.py"), "--out", str(out)], capture_output=True)
    r = json.loads(out.read_text())
    return {"free": r["free dt=1ms"]["us_per_sim_ms"], "contact": r["contact dt=1ms"]["us_per_sim_ms"]}


def whole_run() -> float:
    """A whole 8 s hole_z run, best of 3 (s)."""
    cdsim_bin = TARGET / "release" / "cdsim"
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        run([str(cdsim_bin), "run", str(HOLE_Z), "--no-record", "--summary", "/tmp/cdsim_speed.json"],
            capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def env_steps(n: int, seconds: float, times: list | None = None, tick_hz: float | None = None) -> float:
    """``cdsim.VecEnv`` of ``n`` environments: environment steps a second (and, into ``times``,
    each step's wall time in seconds), at the scenario's tick or at ``tick_hz``."""
    import cdsim

    overrides = {"controller.rate_hz": tick_hz} if tick_hz else None
    envs = cdsim.VecEnv(n, str(HOLE_Z), overrides=overrides)
    envs.reset(seed=0)
    # Uniform random actions drawn as the robosuite probe draws its own (Box.sample's own cost,
    # ~0.1 ms a call, would be the policy's, not the simulator's).
    rng = np.random.default_rng(0)
    shape = envs.action_space.shape
    for _ in range(10):
        envs.step(rng.uniform(-1.0, 1.0, shape))
    k, t0 = 0, time.perf_counter()
    while (t := time.perf_counter()) - t0 < seconds:
        envs.step(rng.uniform(-1.0, 1.0, shape))
        if times is not None:
            times.append(time.perf_counter() - t)
        k += 1
    rate = k * n / (time.perf_counter() - t0)
    envs.close()
    return rate


def lockstep_bound(times: list, n: int, draws: int = 200_000) -> float:
    """The speed-up of ``n`` environments on ``n`` cores if a batched step lasted exactly as long
    as the slowest of ``n`` independent single-environment steps (drawn from ``times``) and
    nothing else cost: what stepping in lockstep allows, whatever the threads do."""
    t = np.asarray(times)
    rng = np.random.default_rng(0)
    slowest = np.max(rng.choice(t, size=(draws, n)), axis=1)
    return float(n * t.mean() / slowest.mean())


def paired_speedup(turns: list, one: list) -> float:
    """``n`` environments against one, as the median over rounds of each round's own ratio: a
    round measures every count within seconds, so the VM's drift between rounds (±10 % on a
    shared VM) cancels, where a ratio of the two medians would keep it."""
    return float(np.median(np.asarray(turns) / np.asarray(one)))


def robosuite(seconds: float) -> dict:
    py = ROBOSUITE_VENV / "bin" / "python"
    if not py.exists():
        run([sys.executable, "-m", "venv", str(ROBOSUITE_VENV)])
        run([str(py), "-m", "pip", "install", "--quiet", "robosuite==1.5.2", "mujoco==3.3.*", "numpy"])
    out = run([str(py), "-c", ROBOSUITE_PROBE, str(seconds)], capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--capsule", type=Path, default=ROOT.parent / "shared" / "bench" / "mujoco-twin",
                    help="the capsule model's folder (bench_cell.py); skipped if absent")
    ap.add_argument("--seconds", type=float, default=10.0, help="wall time per environment count")
    ap.add_argument("--max-envs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--rounds", type=int, default=5, help="turns of the environment counts")
    ap.add_argument("--no-robosuite", action="store_true")
    ap.add_argument("--no-criterion", action="store_true", help="reuse criterion's last estimates")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()

    ours = benches(not a.no_criterion)
    mj = twin()
    cap = capsule(a.capsule) if (a.capsule / "bench_cell.py").exists() else None
    run8 = whole_run()
    counts = sorted({1, *range(2, a.max_envs + 1, max(1, a.max_envs // 4))} | {a.max_envs})
    # More environments than cores as well (their threads: one per core), where a step no longer
    # waits for its slowest environment alone.
    counts += [2 * a.max_envs, 4 * a.max_envs]
    # The counts in turn, `--rounds` times: a shared VM's speed drifts within a minute by more
    # than the differences measured here, so each count's rate is the median of its rounds and
    # its speed-up the median of the rounds' own ratios (`paired_speedup`).
    runs: dict[int, list[float]] = {n: [] for n in counts}
    one_env_steps: list[float] = []
    coarse: list[float] = []
    for _ in range(a.rounds):
        for n in counts:
            runs[n].append(env_steps(n, a.seconds / a.rounds, one_env_steps if n == 1 else None))
        coarse.append(env_steps(1, a.seconds / a.rounds, tick_hz=ROBOSUITE_TICK_HZ))
    rates = {n: float(np.median(r)) for n, r in runs.items()}
    coarse_rate = float(np.median(coarse))
    rs = None if a.no_robosuite else robosuite(a.seconds)

    rows = [
        ("free tick (µs per simulated ms)", ours["free"], mj["free"], cap and cap["free"]),
        ("in-contact tick (µs per simulated ms)", ours["contact"], mj["contact"], cap and cap["contact"]),
        ("the paper's controller tick, cds_cms (µs) vs the free step", ours["controller"], mj["free"],
         cap and cap["free"]),
        ("the same, ticked along the task in a loop (µs) vs the free step", ours["controller_in_loop"],
         mj["free"], cap and cap["free"]),
    ]
    print(f"\n{time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, one run of benches/speed_table.py\n")
    print("| measure | cdsim | project twin (MuJoCo) | ratio | capsule model (MuJoCo) | ratio |")
    print("|---|---|---|---|---|---|")
    for name, x, t, c in rows:
        cap_cells = f"{c:.1f} | {x / c:.2f}×" if c else "– | –"
        print(f"| {name} | {x:.1f} | {t:.1f} | {x / t:.2f}× | {cap_cells} |")
    print(f"\nA whole 8 s hole_z run (cdsim run --no-record, best of 3): {run8:.2f} s\n")
    bounds = {n: lockstep_bound(one_env_steps, n) for n in counts if 1 < n <= a.max_envs}
    speedups = {n: paired_speedup(runs[n], runs[1]) for n in counts}
    print(f"| environments | env steps/s (median of {a.rounds} turns) | × one (median of the rounds' "
          "ratios) | ratio of the medians | lockstep bound | simulated s per s | turns |")
    print("|---|---|---|---|---|---|---|")
    for n, r in rates.items():
        turns = " ".join(f"{x:.0f}" for x in runs[n])
        bound = f"{bounds[n]:.2f}×" if n in bounds else "–"
        print(f"| {n} | {r:.0f} | {speedups[n]:.2f}× | {r / rates[1]:.2f}× | {bound} | {r * 0.01:.1f} | "
              f"{turns} |")
    t1 = np.asarray(one_env_steps) * 1e6
    print(f"\nOne environment's steps (µs): median {np.median(t1):.0f}, mean {t1.mean():.0f}, "
          f"90th percentile {np.percentile(t1, 90):.0f}, 99th {np.percentile(t1, 99):.0f}. The lockstep "
          "bound: the speed-up if a batched step took as long as the slowest of its environments' "
          "steps, drawn independently from these, and nothing else.")
    if rs:
        sim_s = rs["steps_per_s"] / rs["control_freq"]
        ours_s = rates[1] * 0.01
        print(f"\nrobosuite {rs['robosuite']} TwoArmPegInHole, random actions: {rs['steps_per_s']:.1f} env steps/s, "
              f"{sim_s:.2f} simulated s per s; one cdsim environment: {rates[1] / rs['steps_per_s']:.0f}× its steps, "
              f"{ours_s / sim_s:.1f}× its simulated time; at robosuite's own 2 ms step "
              f"({coarse_rate:.0f} env steps/s, median of {a.rounds} turns): {coarse_rate * 0.01 / sim_s:.1f}× "
              "its simulated time")
    if a.json:
        a.json.write_text(json.dumps({"ticks": ours, "twin": mj, "capsule": cap, "run_8s": run8,
                                      "env_steps": rates, "env_steps_turns": runs, "speedup": speedups,
                                      "lockstep_bound": bounds, "robosuite": rs,
                                      "env_steps_robosuite_tick": {"tick_hz": ROBOSUITE_TICK_HZ,
                                                                   "steps_per_s": coarse_rate,
                                                                   "turns": coarse}}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
