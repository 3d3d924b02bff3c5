#!/usr/bin/env python3
"""A MuJoCo twin of a cdsim cell, timed in the same run as cdsim's criterion benches.

    python3 -m pip install mujoco numpy          # not part of the test command
    python3 benches/mujoco_twin.py [assets/scenarios/hole_z.toml] [--no-criterion]

The twin is generated, not hand-written: the arms from the scenario's URDF (links, inertias,
primitive collision shapes, joint origins, axes and limits), placed as ``cdsim inspect --json``
places them; the peg (a cylinder, like ours, without the 0.5 mm fillet) and the block's cuboids
from that report's ``geometry`` (the very boxes rapier gets, in the flange frames); every body
gravity-compensated; every joint a spring of the scenario's joint stiffness towards the held
posture, damped at ζ of ``[physics]`` with MuJoCo's own joint-space inertia (KUKA's joint
impedance, as cdsim builds it); friction μ; a 1 ms step (cdsim's tick: 1 kHz, 1 substep);
``implicitfast``. Collision filtering mirrors ``physics::groups`` (arm A / arm B / block / peg).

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
import math
import os
import re
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
CDSIM = TARGET / "release" / "cdsim"

# physics::groups: a role's bit, and the roles it touches (symmetric, so MuJoCo's
# contype/conaffinity "either way" rule realises it exactly).
BITS = {"arm_a": 1, "arm_b": 2, "block": 4, "peg": 8}
TOUCHES = {"arm_a": 2 | 8, "arm_b": 1 | 4, "block": 8 | 2, "peg": 4 | 1}


def fmt(v) -> str:
    return " ".join(f"{x:.10g}" for x in v)


def rpy_to_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def matrix_to_quat(m: np.ndarray) -> list[float]:
    """w, x, y, z of a rotation matrix (Shepperd's method)."""
    t = np.trace(m)
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0] * 4
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    return q


def pose_attrs(t: np.ndarray) -> str:
    return f'pos="{fmt(t[:3, 3])}" quat="{fmt(matrix_to_quat(t[:3, :3]))}"'


def origin(el) -> np.ndarray:
    t = np.eye(4)
    o = el.find("origin") if el is not None else None
    if o is not None:
        t[:3, 3] = [float(x) for x in o.get("xyz", "0 0 0").split()]
        t[:3, :3] = rpy_to_matrix(*[float(x) for x in o.get("rpy", "0 0 0").split()])
    return t


def geom_xml(geometry, role: str, t: np.ndarray, mu: float) -> str:
    g = list(geometry)[0]
    if g.tag in ("cylinder", "capsule"):
        size = f'{g.get("radius")} {0.5 * float(g.get("length"))}'
    elif g.tag == "sphere":
        size = g.get("radius")
    elif g.tag == "box":
        size = fmt(0.5 * float(x) for x in g.get("size").split())
    else:
        raise SystemExit(f"the URDF's {g.tag} collision shape has no MuJoCo twin here")
    tag = {"sphere": "sphere"}.get(g.tag, g.tag)
    return (f'<geom type="{tag}" size="{size}" {pose_attrs(t)} contype="{BITS[role]}" '
            f'conaffinity="{TOUCHES[role]}" friction="{mu} 0.005 0.0001" group="3"/>')


def arm_xml(urdf: Path, prefix: str, role: str, t_world_base: np.ndarray, mu: float,
            flange_extra: str, base_link: str, flange_link: str) -> tuple[str, list[str]]:
    """The arm as nested MJCF bodies; returns the XML and the names of its revolute joints."""
    robot = ET.parse(urdf).getroot()
    links = {l.get("name"): l for l in robot.findall("link")}
    children: dict[str, list] = {}
    for j in robot.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j)
    joints: list[str] = []

    def body(name: str, t_parent_body: np.ndarray, joint) -> str:
        link = links[name]
        out = [f'<body name="{prefix}{name}" {pose_attrs(t_parent_body)} gravcomp="1">']
        if joint is not None and joint.get("type") in ("revolute", "continuous"):
            axis = joint.find("axis").get("xyz")
            lim = joint.find("limit")
            rng = (f'range="{lim.get("lower")} {lim.get("upper")}" limited="true"'
                   if lim is not None and joint.get("type") == "revolute" else "")
            out.append(f'<joint name="{prefix}{joint.get("name")}" type="hinge" axis="{axis}" {rng}/>')
            joints.append(prefix + joint.get("name"))
        inertial = link.find("inertial")
        if inertial is not None:
            i = inertial.find("inertia")
            g = {k: float(i.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
            t = origin(inertial)
            local = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                              [g["ixz"], g["iyz"], g["izz"]]])
            r = t[:3, :3] @ local @ t[:3, :3].T  # MJCF's fullinertia is in the body frame
            full = [r[0, 0], r[1, 1], r[2, 2], r[0, 1], r[0, 2], r[1, 2]]
            out.append(f'<inertial pos="{fmt(t[:3, 3])}" mass="{inertial.find("mass").get("value")}" '
                       f'fullinertia="{fmt(full)}"/>')
        for c in link.findall("collision"):
            out.append(geom_xml(c.find("geometry"), role, origin(c), mu))
        if name == flange_link:
            out.append(flange_extra)
        for j in children.get(name, []):
            out.append(body(j.find("child").get("link"), origin(j), j))
        out.append("</body>")
        return "\n".join(out)

    return body(base_link, t_world_base, None), joints


def cell_xml(scenario: dict, report: dict, urdf: Path, dt: float, contact_hz: float) -> str:
    geo = report["geometry"]
    mu = geo["friction"]
    peg = geo["peg"]
    if peg["tip"] != "flat":
        raise SystemExit("the twin models the flat peg (a cylinder); this scenario's tip is round")
    peg_xml = (f'<body name="peg" gravcomp="1"><geom type="cylinder" size="{peg["radius"]} {peg["half_length"]}" '
               f'{pose_attrs(np.array(peg["T_flange_peg"]))} density="{geo["peg_density"]}" '
               f'contype="{BITS["peg"]}" conaffinity="{TOUCHES["peg"]}" friction="{mu} 0.005 0.0001"/></body>')
    boxes = "\n".join(
        f'<geom type="box" size="{fmt(b["half_extents"])}" {pose_attrs(np.array(b["T_flange_box"]))} '
        f'density="{geo["block_density"]}" contype="{BITS["block"]}" conaffinity="{TOUCHES["block"]}" '
        f'friction="{mu} 0.005 0.0001"/>'
        for b in geo["block"])
    block_xml = f'<body name="block" gravcomp="1">{boxes}</body>'
    cell = scenario["cell"]
    base, flange = cell.get("base_link", "lwr_base_link"), cell.get("flange_link", "lwr_flange")
    arm_a, _ = arm_xml(urdf, "a_", "arm_a", np.array(report["T_world_base_a"]), mu, block_xml, base, flange)
    arm_b, _ = arm_xml(urdf, "b_", "arm_b", np.array(report["T_world_base_b"]), mu, peg_xml, base, flange)
    # cdsim's contact softness (`physics.contact_frequency_hz`, ζ 1) as MuJoCo's time constant,
    # which MuJoCo keeps ≥ 2 steps.
    timeconst = max(1.0 / (2.0 * math.pi * contact_hz), 2.0 * dt)
    return f"""<mujoco model="cdsim_twin">
  <compiler angle="radian" inertiafromgeom="auto"/>
  <option timestep="{dt}" integrator="implicitfast" gravity="0 0 -9.81"/>
  <default><geom solref="{timeconst} 1"/></default>
  <worldbody>
{arm_a}
{arm_b}
  </worldbody>
</mujoco>"""


def inspect(scenario: Path, q: list[float] | None = None) -> dict:
    cmd = [str(CDSIM), "inspect", str(scenario), "--json"]
    if q is not None:
        cmd += ["--q-a", *map(str, q[:7]), "--q-b", *map(str, q[7:])]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)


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
    except ImportError:
        print("mujoco is not installed: python3 -m pip install mujoco", file=sys.stderr)
        return 2
    import tomllib

    scenario = Path(args.scenario).resolve()
    text = scenario.read_text()
    spec = tomllib.loads(text)
    physics = spec.get("physics", {})
    zeta = physics.get("damping_ratio", 0.7)
    contact_hz = physics.get("contact_frequency_hz", 240.0)
    dt = 1e-3 / physics.get("substeps", 1)

    if not args.no_criterion:
        subprocess.run(["cargo", "bench", "--bench", "closed_loop", "--", "physics_tick",
                        "--warm-up-time", "1", "--measurement-time", "3"], cwd=ROOT, check=True)
    elif not CDSIM.exists():
        subprocess.run(["cargo", "build", "--release", "--bin", "cdsim"], cwd=ROOT, check=True)
    ours = criterion_medians()

    report = inspect(scenario)
    urdf = (scenario.parent / spec["cell"]["urdf"]).resolve()
    xml = cell_xml(spec, report, urdf, dt, contact_hz)
    if args.xml:
        Path(args.xml).write_text(xml)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    k = np.array(report["K_joint"])
    assert model.njnt == 14, f"{model.njnt} joints"

    def hold(q: np.ndarray) -> None:
        """Springs of stiffness k towards q, damping 2ζ√(k m_ii(q))."""
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        m = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m)
        model.jnt_stiffness[:] = k
        model.qpos_spring[:] = q
        model.dof_damping[:] = 2.0 * zeta * np.sqrt(k * np.diag(m))

    def check_flanges(r: dict) -> None:
        """The twin's flanges where cdsim's kinematics puts them (the URDF read the same way)."""
        for arm in ("a", "b"):
            t = np.array(r[f"T_world_base_{arm}"]) @ np.array(r[f"arm_{arm}"]["T_base_flange"])
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{arm}_{flange}")
            err = np.linalg.norm(data.xpos[body] - t[:3, 3])
            rot = np.linalg.norm(data.xmat[body].reshape(3, 3) - t[:3, :3])
            if err > 1e-6 or rot > 1e-6:
                raise SystemExit(f"arm {arm}'s flange is {err:.2e} m / {rot:.2e} off cdsim's: the twin is wrong")

    flange = spec["cell"].get("flange_link", "lwr_flange")
    rows = []
    q_free = np.array(report["arm_a"]["q"] + report["arm_b"]["q"])
    hold(q_free)
    check_flanges(report)
    rows.append(("free", ours["physics_tick_free"], *time_steps(model, data, args.steps)))

    depth = spec.get("task", {}).get("depth", 0.04)
    q_pressed = np.array(pressed_posture(scenario, text, depth))
    at = inspect(scenario, list(q_pressed))
    hold(q_pressed)
    check_flanges(at)
    into_hole = -np.array(at["T_world_obj"])[:3, 2]  # the hole runs along −z of Σ_obj
    peg_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "peg")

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
