#!/usr/bin/env python3
"""The same runs on two engines: rapier (cdsim's physics) and MuJoCo (``cdsim.mujoco.MujocoPlant``)
under the same loop, controller and metrics.

    python3 -m pip install './python[mujoco]' matplotlib     # not part of the test command
    python3 benches/compare_engines.py [--out docs/engines] [--draws 8] [--jobs 2]

1. The paper's three scenarios (hole_x, hole_y, hole_z) in its three modes (cds_cms, cms_only,
   fixed), each on both engines: the summary metrics, and the F/T force of each run against time
   (``forces_<scenario>.png``, both engines overlaid).
2. A fixed subset of the uncertainty study (``assets/sweeps/uncertainty.toml``): its 3 frictions
   × 3 clearances × ``--draws`` draws of the hole's position error (U[0, 2] mm along x of Σ_obj)
   and tilt (U[0, 10] mrad about x), drawn from a seeded generator (seed 2026), for its three
   strategies (cds_cms, cms_only, isotropic) on both engines: per case success, insertion time,
   peak lateral and axial force, insertion work (``cases.csv``); per strategy the success rate
   on each engine with its 95 % Wilson interval and the paired difference (MuJoCo − rapier) with
   its 95 % interval (``agreement.md``, which docs/physics.md quotes).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "assets/scenarios/hole_z.toml"
PAPER = ("hole_x", "hole_y", "hole_z")
MODES = ("cds_cms", "cms_only", "fixed")
# assets/sweeps/uncertainty.toml, written out: its [set], [grid] and [[variant]]s.
BASE = {"task.hole_position_error": [0.0, 0.0], "task.hole_orientation_error": [0.0, 0.0]}
FRICTIONS = (0.2, 0.4, 0.8)
CLEARANCES = (0.0001, 0.0002, 0.0004)
STRATEGIES = {
    "cds_cms": {"controller.mode": "cds_cms"},
    "cms_only": {"controller.mode": "cms_only"},
    "isotropic": {"controller.mode": "cds_cms", "stiffness.translational": [1000.0, 1000.0, 1000.0]},
}
METRICS = ("success", "time_to_insert_s", "peak_lateral_force_n", "peak_axial_force_n", "insertion_work_j")


def cases(draws: int, seed: int = 2026) -> list[dict]:
    rng = np.random.default_rng(seed)
    out = []
    for mu in FRICTIONS:
        for c in CLEARANCES:
            for _ in range(draws):
                out.append({"physics.friction": mu, "hole.clearance": c,
                            "task.hole_position_error[0]": float(rng.uniform(0.0, 0.002)),
                            "task.hole_orientation_error[0]": float(rng.uniform(0.0, 0.01))})
    return out


def run_case(job: tuple) -> dict:
    """One run: (engine, scenario path, overrides) → its metrics (a run that stops early is a
    failure with its reason)."""
    import cdsim
    import cdsim.mujoco

    engine, path, overrides = job
    t0 = time.perf_counter()
    plant = cdsim.mujoco.MujocoPlant(path, overrides=overrides) if engine == "mujoco" else "physics"
    try:
        s = cdsim.run(path, overrides=overrides, plant=plant)
        stop = "completed"
    except cdsim.RunStopped as e:
        s, stop = e.summary, e.summary["stop"]["kind"]
    row = {k: s.get(k) for k in METRICS}
    row.update(engine=engine, stop=stop, wall_s=time.perf_counter() - t0, jammed=s.get("jammed"),
               depth_m=s.get("insertion_depth_m"))
    return row


def paper_run(job: tuple) -> dict:
    """A paper run stepped in Python to keep its force at every tick."""
    import cdsim
    import cdsim.mujoco

    engine, name, mode = job
    path = cdsim.scenario_path(name)
    overrides = {"controller.mode": mode}
    plant = cdsim.mujoco.MujocoPlant(path, overrides=overrides) if engine == "mujoco" else "physics"
    t, fa, fl = [], [], []
    with cdsim.Sim(path, plant=plant, overrides=overrides) as sim:
        controller = cdsim.PaperController(path, overrides=overrides)
        obs = sim.reset()
        while not obs["done"]:
            obs = sim.step(controller.tick(obs))
            t.append(obs["t"])
            fa.append(obs["force_axial"])
            fl.append(obs["force_lateral"])
        s = sim.summary()
    row = {k: s.get(k) for k in METRICS}
    row.update(engine=engine, scenario=name, mode=mode, e_K_final=s["e_K_final"],
               first_contact_s=s.get("first_contact_s"), t=t, axial=fa, lateral=fl)
    return row


def paired(a: np.ndarray, b: np.ndarray, z: float = 1.96) -> tuple[float, float, float]:
    """Mean of b − a over paired cases with its normal 95 % interval."""
    d = b.astype(float) - a.astype(float)
    m = d.mean()
    h = z * d.std(ddof=1) / math.sqrt(len(d)) if len(d) > 1 else math.nan
    return m, m - h, m + h


def fmt(v, digits=3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def figure(rows: list[dict], name: str, out: Path) -> None:
    import matplotlib

    matplotlib.use("agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for r in rows:
        if r["scenario"] != name or r["mode"] != "cds_cms":
            continue
        style = "-" if r["engine"] == "rapier" else "--"
        t = np.array(r["t"])
        keep = t >= 5.0
        axes[0].plot(t[keep], np.array(r["axial"])[keep], style, label=r["engine"], lw=1)
        axes[1].plot(t[keep], np.array(r["lateral"])[keep], style, label=r["engine"], lw=1)
    axes[0].set_ylabel("axial force (N)")
    axes[1].set_ylabel("lateral force (N)")
    axes[1].set_xlabel("time (s)")
    axes[0].set_title(f"{name}, cds_cms: the F/T sensor's force on both engines")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out / f"forces_{name}.png", dpi=90)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs/engines"))
    ap.add_argument("--draws", type=int, default=8, help="draws per friction × clearance cell")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--reuse", action="store_true", help="tabulate the last run's raw.json again")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import cdsim
    import mujoco

    grid = cases(args.draws)
    labels = [s for s in STRATEGIES for _ in grid for _ in ("rapier", "mujoco")]
    jobs = [(e, str(SCENARIO), {**BASE, **case, **STRATEGIES[s]})
            for s in STRATEGIES for case in grid for e in ("rapier", "mujoco")]
    raw = out / "raw.json"  # every run's metrics and the paper runs' forces, for --reuse
    if args.reuse:
        paper, results, wall = json.loads(raw.read_text())
    else:
        t0 = time.perf_counter()
        with ProcessPoolExecutor(args.jobs) as pool:
            paper = list(pool.map(paper_run, [(e, n, m) for n in PAPER for m in MODES for e in ("rapier", "mujoco")]))
            results = list(pool.map(run_case, jobs, chunksize=1))
        wall = time.perf_counter() - t0
        raw.write_text(json.dumps([paper, results, wall]))
    for name in PAPER:
        figure(paper, name, out)

    with open(out / "cases.csv", "w", newline="") as f:
        w = csv.writer(f)
        keys = list(grid[0])
        w.writerow(["strategy", *keys, "engine", *METRICS, "stop", "jammed", "depth_m"])
        for s, (e, _, o), r in zip(labels, jobs, results):
            w.writerow([s, *(o[k] for k in keys), e, *(r[m] for m in METRICS), r["stop"], r["jammed"], r["depth_m"]])

    lines = [f"Made by `python3 benches/compare_engines.py` ({cdsim._native.VERSION}, MuJoCo "
             f"{mujoco.__version__}, {len(paper) + len(results)} runs, {wall / 60:.1f} min on {args.jobs} cores).", ""]
    lines += ["**The paper's runs** (insertion time s, peak axial and lateral force N, insertion work mJ, "
              "final e_K), rapier / MuJoCo:", "",
              "| scenario | mode | inserted | time to insert | first contact | peak axial | peak lateral | work | e_K final |",
              "|---|---|---|---|---|---|---|---|---|"]
    for n in PAPER:
        for m in MODES:
            a, b = (next(r for r in paper if r["scenario"] == n and r["mode"] == m and r["engine"] == e)
                    for e in ("rapier", "mujoco"))
            work = (lambda r: None if r["insertion_work_j"] is None else 1e3 * r["insertion_work_j"])
            lines.append(
                f"| {n} | {m} | {fmt(a['success'])} / {fmt(b['success'])} | {fmt(a['time_to_insert_s'], 4)} / "
                f"{fmt(b['time_to_insert_s'], 4)} | {fmt(a['first_contact_s'], 4)} / {fmt(b['first_contact_s'], 4)} | "
                f"{fmt(a['peak_axial_force_n'])} / {fmt(b['peak_axial_force_n'])} | "
                f"{fmt(a['peak_lateral_force_n'])} / {fmt(b['peak_lateral_force_n'])} | "
                f"{fmt(work(a))} / {fmt(work(b))} | {fmt(a['e_K_final'])} / {fmt(b['e_K_final'])} |")
    lines += ["", f"**The uncertainty subset** ({len(grid)} cases per strategy: 3 frictions × 3 clearances × "
              f"{args.draws} draws), success on each engine with its 95 % Wilson interval, the paired difference "
              "MuJoCo − rapier with its 95 % interval, and the cases on which the engines disagree:", "",
              "| strategy | rapier success | MuJoCo success | paired difference | disagree (rapier only / MuJoCo only) | "
              "median peak lateral N (rapier / MuJoCo) | median peak axial N | median time to insert s |",
              "|---|---|---|---|---|---|---|---|"]
    per = {}
    for s in STRATEGIES:
        idx = [i for i, (label, (e, _, _)) in enumerate(zip(labels, jobs)) if label == s and e == "rapier"]
        ra = [results[i] for i in idx]
        mu = [results[i + 1] for i in idx]
        a = np.array([bool(r["success"]) for r in ra])
        b = np.array([bool(r["success"]) for r in mu])
        per[s] = (a, b)
        n = len(a)
        lo_a, hi_a = cdsim.wilson_interval(int(a.sum()), n)
        lo_b, hi_b = cdsim.wilson_interval(int(b.sum()), n)
        d, lo, hi = paired(a, b)

        def med(rows, key):
            v = [r[key] for r in rows if r[key] is not None]
            return float(np.median(v)) if v else None

        lines.append(
            f"| {s} | {a.mean():.0%} [{lo_a:.0%}, {hi_a:.0%}] | {b.mean():.0%} [{lo_b:.0%}, {hi_b:.0%}] | "
            f"{d:+.0%} [{lo:+.0%}, {hi:+.0%}] | {int((a & ~b).sum())} / {int((b & ~a).sum())} | "
            f"{fmt(med(ra, 'peak_lateral_force_n'))} / {fmt(med(mu, 'peak_lateral_force_n'))} | "
            f"{fmt(med(ra, 'peak_axial_force_n'))} / {fmt(med(mu, 'peak_axial_force_n'))} | "
            f"{fmt(med(ra, 'time_to_insert_s'), 4)} / {fmt(med(mu, 'time_to_insert_s'), 4)} |")
    lines += ["", "CDS's advantage (success of cds_cms minus another strategy, paired over the same cases, 95 % "
              "interval), on each engine:", "", "| against | rapier | MuJoCo |", "|---|---|---|"]
    for other in ("cms_only", "isotropic"):
        cells = []
        for k in (0, 1):
            d, lo, hi = paired(per[other][k], per["cds_cms"][k])
            cells.append(f"{d:+.0%} [{lo:+.0%}, {hi:+.0%}]")
        lines.append(f"| {other} | {cells[0]} | {cells[1]} |")
    (out / "agreement.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
