"""MuJoCo as a cdsim plant: the same cell, the same loop, another engine.

    pip install './python[mujoco]'      # MuJoCo, the version pinned in pyproject.toml

    plant = cdsim.mujoco.MujocoPlant("assets/scenarios/hole_z.toml")
    summary = cdsim.run("assets/scenarios/hole_z.toml", plant=plant, record="out/hole_z.mujoco.rrd")

:class:`MujocoPlant` is a :class:`cdsim.Plant`: cdsim's loop, controller, events, metrics,
summary and recording run over it as over the rapier physics. Its model is generated, not
written by hand, from what the physics itself is built from (``_native.cell_description``: the
scenario's URDFs, the report of ``cdsim inspect --json`` and ``[physics]``):

- the arms from their URDFs (links, inertias, joint origins, axes and limits; primitive
  collision shapes), at the bases and the start posture the physics uses (the task's
  misalignment included), every body gravity-compensated exactly;
- the block's cuboids (the physical hole, its position and orientation error included) on arm
  A's flange, the peg (a cylinder, a capsule for a round tip, a box for a rectangular section;
  without the edge fillet) on arm B's, friction μ, the collision filter of ``physics::groups``;
- the command realised as rapier's is: each joint a spring of the command's stiffness towards
  ``q_cmd + (d/k)·q̇_cmd``, damped by d = 2ζ√(k m_ii(q)) with MuJoCo's own joint-space inertia,
  and ``tau_ff`` applied as a joint torque; MuJoCo integrates the damping implicitly
  (``implicitfast``);
- the contact softness of ``[physics]`` (natural frequency, damping ratio) as MuJoCo's
  ``solref``, the step small enough that MuJoCo does not stiffen it to its two-step floor;
- the wrench on the peg from its contacts, about the F/T sensor's face in its frame, averaged
  over the substeps, as cdsim's sensor reads it; and MuJoCo's own force/torque sensor at the same
  frame (:meth:`MujocoPlant.ft_sensor`), which also carries the peg's weight and inertia.

The differences that remain are stated in docs/physics.md ("A second engine").
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from os import fspath
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from . import _extra, _native, _overrides
from .errors import PlantError, ScenarioError

__all__ = ["MujocoPlant", "cell_description", "twin_xml", "probe_stiffness"]

#: physics::groups: a role's bit, and the roles it touches (symmetric, so MuJoCo's
#: contype/conaffinity "either way" rule realises it exactly).
BITS = {"arm_a": 1, "arm_b": 2, "block": 4, "peg": 8}
TOUCHES = {"arm_a": 2 | 8, "arm_b": 1 | 4, "block": 8 | 2, "peg": 4 | 1}
#: MuJoCo's constraint impedance, held constant at this value: the contact then behaves as the
#: spring-damper of ``solref`` (MuJoCo's default 0.9–0.95 would soften it further).
SOLIMP = "0.99 0.99 0.001 0.5 2"


def cell_description(scenario: Any, overrides: Optional[Mapping[str, Any]] = None) -> dict:
    """What the twin is generated from: ``inspect`` (``cdsim inspect --json`` at the run's start),
    ``physics`` (``[physics]``), ``contact_frequency_hz``, ``dt`` (the control tick, s) and
    ``arms`` (each arm's URDF, base and flange link)."""
    return json.loads(_native.cell_description(fspath(scenario), _overrides(overrides)))


def _fmt(v) -> str:
    return " ".join(f"{x:.12g}" for x in v)


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _quat(m: np.ndarray) -> list[float]:
    """w, x, y, z of a rotation matrix (Shepperd's method)."""
    t = np.trace(m)
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        return [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
    q = [0.0] * 4
    q[0] = (m[k, j] - m[j, k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (m[j, i] + m[i, j]) / s
    q[1 + k] = (m[k, i] + m[i, k]) / s
    return q


def _pose(t: np.ndarray) -> str:
    return f'pos="{_fmt(t[:3, 3])}" quat="{_fmt(_quat(t[:3, :3]))}"'


def _origin(el) -> np.ndarray:
    t = np.eye(4)
    o = el.find("origin") if el is not None else None
    if o is not None:
        t[:3, 3] = [float(x) for x in o.get("xyz", "0 0 0").split()]
        t[:3, :3] = _rpy(*[float(x) for x in o.get("rpy", "0 0 0").split()])
    return t


def _contact(role: str, mu: float) -> str:
    return f'contype="{BITS[role]}" conaffinity="{TOUCHES[role]}" friction="{mu} 0 0"'


def _geom(urdf: Path, link: str, geometry, role: str, t: np.ndarray, mu: float) -> str:
    g = list(geometry)[0]
    if g.tag in ("cylinder", "capsule"):
        kind, size = g.tag, f'{g.get("radius")} {0.5 * float(g.get("length"))}'
    elif g.tag == "sphere":
        kind, size = "sphere", g.get("radius")
    elif g.tag == "box":
        kind, size = "box", _fmt(0.5 * float(x) for x in g.get("size").split())
    else:
        raise ScenarioError(
            f"{urdf}: link {link!r} collides with a <{g.tag}>: the MuJoCo twin takes primitive "
            "collision shapes (box, cylinder, sphere, capsule) only"
        )
    return f'<geom type="{kind}" size="{size}" {_pose(t)} {_contact(role, mu)} group="3"/>'


def _arm(urdf: Path, prefix: str, role: str, t_world_base: np.ndarray, mu: float, flange_extra: str,
         base_link: str, flange_link: str) -> tuple[str, list[str]]:
    """The arm as nested MJCF bodies; returns the XML and its hinge joints' names, base first."""
    try:
        robot = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as e:
        raise ScenarioError(f"{urdf}: {e}") from e
    links = {link.get("name"): link for link in robot.findall("link")}
    children: dict[str, list] = {}
    for j in robot.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j)
    joints: list[str] = []

    def body(name: str, t_parent_body: np.ndarray, joint) -> str:
        link = links[name]
        out = [f'<body name="{prefix}{name}" {_pose(t_parent_body)} gravcomp="1">']
        if joint is not None and joint.get("type") in ("revolute", "continuous"):
            axis = joint.find("axis").get("xyz")
            lim = joint.find("limit")
            rng = (f'range="{lim.get("lower")} {lim.get("upper")}" limited="true"'
                   if lim is not None and joint.get("type") == "revolute" else 'limited="false"')
            out.append(f'<joint name="{prefix}{joint.get("name")}" type="hinge" axis="{axis}" {rng}/>')
            joints.append(prefix + joint.get("name"))
        elif joint is not None and joint.get("type") not in ("fixed", None):
            raise ScenarioError(f"{urdf}: joint {joint.get('name')!r} is {joint.get('type')}: the "
                                "MuJoCo twin takes revolute arms")
        inertial = link.find("inertial")
        if inertial is not None:
            i = inertial.find("inertia")
            g = {k: float(i.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
            t = _origin(inertial)
            local = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                              [g["ixz"], g["iyz"], g["izz"]]])
            r = t[:3, :3] @ local @ t[:3, :3].T  # MJCF's fullinertia is in the body frame
            full = [r[0, 0], r[1, 1], r[2, 2], r[0, 1], r[0, 2], r[1, 2]]
            out.append(f'<inertial pos="{_fmt(t[:3, 3])}" mass="{inertial.find("mass").get("value")}" '
                       f'fullinertia="{_fmt(full)}"/>')
        for c in link.findall("collision"):
            out.append(_geom(urdf, name, c.find("geometry"), role, _origin(c), mu))
        if name == flange_link:
            out.append(flange_extra)
        for j in children.get(name, []):
            out.append(body(j.find("child").get("link"), _origin(j), j))
        out.append("</body>")
        return "\n".join(out)

    if base_link not in links:
        raise ScenarioError(f"{urdf}: no link {base_link!r} (the scenario's base_link)")
    return body(base_link, t_world_base, None), joints


def _substeps(description: dict) -> int:
    """MuJoCo steps per control tick: enough that the contact's time constant is at least the two
    steps MuJoCo keeps it at (``refsafe``), so the contact is as soft as cdsim's, not softer."""
    timeconst = 1.0 / (2.0 * math.pi * description["contact_frequency_hz"])
    return max(1, math.ceil(2.0 * description["dt"] / timeconst - 1e-9))


def twin_xml(description: dict, substeps: Optional[int] = None, nativeccd: bool = False) -> str:
    """The MJCF of the cell of ``description`` (:func:`cell_description`), ``substeps`` MuJoCo
    steps per control tick (default: :func:`_substeps`). ``nativeccd``: MuJoCo's own convex
    collider instead of libccd's, which MuJoCo 3.3 made its default; on the block's cuboids it
    gives the peg's side wall a second contact at a cuboids' crease whose normal is 40–60° off
    the bore's, and the two pinch the peg (±15 N across, the insertion jams in all three paper
    runs; docs/physics.md, "A second engine"), so the twin keeps libccd."""
    report, physics = description["inspect"], description["physics"]
    geo = report["geometry"]
    mu = geo["friction"]
    peg = geo["peg"]
    if peg.get("half_section") is not None:  # a rectangular peg, its edges sharp here
        hx, hy = peg["half_section"]
        peg_geom = f'type="box" size="{hx} {hy} {peg["half_length"]}"'
    elif peg["tip"] == "flat":
        peg_geom = f'type="cylinder" size="{peg["radius"]} {peg["half_length"]}"'
    else:
        peg_geom = f'type="capsule" size="{peg["radius"]} {peg["half_length"] - peg["radius"]}"'
    peg_xml = (f'<body name="peg" gravcomp="1"><geom name="peg" {peg_geom} '
               f'{_pose(np.array(peg["T_flange_peg"]))} density="{geo["peg_density"]}" '
               f'{_contact("peg", mu)}/>'
               f'<site name="ft" {_pose(np.array(geo["T_flange_sensor"]))} size="0.005"/></body>')
    boxes = "\n".join(
        f'<geom name="block{i}" type="box" size="{_fmt(b["half_extents"])}" '
        f'{_pose(np.array(b["T_flange_box"]))} density="{geo["block_density"]}" {_contact("block", mu)}/>'
        for i, b in enumerate(geo["block"]))
    block_xml = f'<body name="block" gravcomp="1">{boxes}</body>'
    arms = []
    for arm, prefix, role, extra in (("a", "a_", "arm_a", block_xml), ("b", "b_", "arm_b", peg_xml)):
        a = description["arms"][0 if arm == "a" else 1]
        xml, joints = _arm(Path(a["urdf"]), prefix, role, np.array(report[f"T_world_base_{arm}"]), mu,
                           extra, a["base_link"], a["flange_link"])
        if len(joints) != 7:
            raise ScenarioError(f"{a['urdf']}: {len(joints)} movable joints below {a['base_link']!r}; "
                                "the MuJoCo twin takes a 7-joint arm")
        arms.append(xml)
    n = substeps or _substeps(description)
    h = description["dt"] / n
    timeconst = max(1.0 / (2.0 * math.pi * description["contact_frequency_hz"]), 2.0 * h)
    ccd = "enable" if nativeccd else "disable"
    return f"""<mujoco model="cdsim_twin">
  <compiler angle="radian" inertiafromgeom="auto" autolimits="true"/>
  <option timestep="{h!r}" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.81">
    <flag nativeccd="{ccd}"/>
  </option>
  <default><geom solref="{timeconst!r} {physics["contact_damping_ratio"]!r}" solimp="{SOLIMP}"/></default>
  <worldbody>
{arms[0]}
{arms[1]}
  </worldbody>
  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
  </sensor>
</mujoco>"""


def _homogeneous(pos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = xmat.reshape(3, 3)
    t[:3, 3] = pos
    return t


class MujocoPlant:
    """The cell of ``scenario`` (with ``overrides``, as :func:`cdsim.run` takes them) in MuJoCo, a
    :class:`cdsim.Plant`. ``substeps``: MuJoCo steps per control tick (default: as many as keep
    the contact as soft as cdsim's, 4 for the shipped parts at 1 ms). ``model`` and ``data`` are
    MuJoCo's own, ``xml`` the generated MJCF."""

    def __init__(self, scenario: Any, *, overrides: Optional[Mapping[str, Any]] = None,
                 substeps: Optional[int] = None, nativeccd: bool = False) -> None:
        self._mj = _extra("mujoco", "mujoco", "mujoco.MujocoPlant")
        mj = self._mj
        self.description = cell_description(scenario, overrides)
        self.substeps = substeps or _substeps(self.description)
        if self.substeps < 1:
            raise ScenarioError(f"substeps = {self.substeps}: at least 1")
        self.xml = twin_xml(self.description, self.substeps, nativeccd)
        self.model = mj.MjModel.from_xml_string(self.xml)
        self.data = mj.MjData(self.model)
        report = self.description["inspect"]
        self.dt = float(self.description["dt"])
        self.damping_ratio = float(self.description["physics"]["damping_ratio"])
        m = self.model
        self._qpos = np.array([m.jnt_qposadr[i] for i in range(m.njnt)])
        self._dof = np.array([m.jnt_dofadr[i] for i in range(m.njnt)])
        self._jnt = np.arange(m.njnt)
        # The joint-space inertia's diagonal in MuJoCo's CSR (lower triangle, a row's diagonal last).
        self._mdiag = (m.M_rowadr + m.M_rownnz - 1)[self._dof]
        self._flange = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, f"{p}_{a['flange_link']}")
                        for p, a in zip("ab", self.description["arms"])]
        self._peg = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "peg")
        self._peg_body = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "peg")
        self._site = mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, "ft")
        self.T_flange_obj = np.array(report["T_flange_obj"])
        self.T_flange_tool = np.array(report["T_flange_tool"])
        self.T_flange_sensor = np.array(report["geometry"]["T_flange_sensor"])
        self.q0 = np.array(report["arm_a"]["q"] + report["arm_b"]["q"])
        self._f6 = np.zeros(6)
        self.t = 0.0
        self.reset()
        self._check_flanges(report)

    def _check_flanges(self, report: dict) -> None:
        """The twin's flanges where cdsim's kinematics puts them (the URDF read the same way)."""
        for i, arm in enumerate("ab"):
            want = np.array(report[f"T_world_base_{arm}"]) @ np.array(report[f"arm_{arm}"]["T_base_flange"])
            got = self.flange(i)
            err = max(np.abs(got[:3, 3] - want[:3, 3]).max(), np.abs(got[:3, :3] - want[:3, :3]).max())
            if err > 1e-6:
                raise PlantError(f"MuJoCo twin: arm {arm.upper()}'s flange is {err:.2e} off cdsim's "
                                 "kinematics at the start: the URDF was read differently")

    def flange(self, arm: int) -> np.ndarray:
        """``T_world_flange`` of arm 0 (A) or 1 (B), as MuJoCo has it now."""
        b = self._flange[arm]
        return _homogeneous(self.data.xpos[b], self.data.xmat[b])

    def reset(self, q: Optional[np.ndarray] = None) -> dict:
        """The cell at rest at the run's start (or at joint angles ``q``), time 0."""
        mj = self._mj
        q = self.q0 if q is None else np.asarray(q, dtype=float)
        mj.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos] = q
        self.model.qpos_spring[self._qpos] = q
        self.model.jnt_stiffness[:] = 0.0
        self.model.dof_damping[:] = 0.0
        mj.mj_forward(self.model, self.data)
        self.t = 0.0
        self._wrench = np.zeros(6)
        return self._sample(self._contacts())

    def advance(self, command: Mapping[str, Any], dt: float) -> dict:
        """One control tick: the joint-impedance ``command`` as springs and damping for ``dt``."""
        mj, m, d = self._mj, self.model, self.data
        k = np.asarray(command["k_joint"], dtype=float)
        zeta = command.get("damping")
        zeta = self.damping_ratio if zeta is None else np.asarray(zeta, dtype=float)
        m_ii = d.M[self._mdiag]  # the joint-space inertia's diagonal at the last step's start
        damping = 2.0 * zeta * np.sqrt(k * m_ii)
        lead = np.divide(damping, k, out=np.zeros(14), where=k > 0) * np.asarray(command["qdot_cmd"], dtype=float)
        m.jnt_stiffness[self._jnt] = k
        m.qpos_spring[self._qpos] = np.asarray(command["q_cmd"], dtype=float) + lead
        m.dof_damping[self._dof] = damping
        d.qfrc_applied[self._dof] = np.asarray(command["tau_ff"], dtype=float)
        n = max(1, round(dt / m.opt.timestep))
        wrench = np.zeros(6)
        points = None
        for _ in range(n):
            mj.mj_step(m, d)
            points = self._contacts()
            wrench += self._wrench
        self._wrench = wrench / n
        self.t += dt
        if not np.all(np.isfinite(d.qpos)):
            raise PlantError(f"MuJoCo diverged at t = {self.t:.6f} s (a joint angle is not finite)")
        return self._sample(points)

    def _contacts(self) -> tuple:
        """The peg's contacts now: points, normals (hole into peg), forces on the peg (world), and
        penetrations; their wrench about the sensor's face in its frame into ``self._wrench``."""
        mj, m, d = self._mj, self.model, self.data
        pts, normals, forces, pens = [], [], [], []
        for i in range(d.ncon):
            c = d.contact[i]
            if self._peg not in (c.geom1, c.geom2) or c.efc_address < 0:
                continue
            mj.mj_contactForce(m, d, i, self._f6)
            frame = c.frame.reshape(3, 3)
            f = frame.T @ self._f6[:3]  # on geom2, world
            n = frame[0]
            if c.geom1 == self._peg:
                f, n = -f, -n
            pts.append(np.array(c.pos))
            normals.append(n)
            forces.append(f)
            pens.append(max(0.0, -c.dist))
        sensor = self.flange(1) @ self.T_flange_sensor
        if pts:
            p, f = np.array(pts), np.array(forces)
            f_world = f.sum(axis=0)
            tau_world = np.cross(p - sensor[:3, 3], f).sum(axis=0)
            r = sensor[:3, :3].T
            self._wrench = np.concatenate([r @ f_world, r @ tau_world])
        else:
            self._wrench = np.zeros(6)
        self._sensor = sensor
        return (np.array(pts).reshape(-1, 3), np.array(normals).reshape(-1, 3),
                np.array(forces).reshape(-1, 3), np.array(pens))

    def _sample(self, points: tuple) -> dict:
        d = self.data
        obj = self.flange(0) @ self.T_flange_obj
        tool = self.flange(1) @ self.T_flange_tool
        p, n, f, pen = points
        return {
            "t": self.t,
            "q": d.qpos[self._qpos].copy(),
            "qdot": d.qvel[self._dof].copy(),
            "T_world_obj": obj,
            "T_world_tool": tool,
            "wrench": self._wrench.copy(),
            "T_world_sensor": self._sensor,
            "contact_points": p,
            "contact_normals": n,
            "contact_forces": f,
            "contact_penetrations": pen,
        }

    def ft_sensor(self) -> np.ndarray:
        """MuJoCo's own force/torque sensor at the F/T sensor's face after the last step, as the
        wrench on the peg from what it touches (force then torque, the sensor's frame): the
        flange's wrench on the peg (what MuJoCo's sensor reads) negated and tared for the peg's
        weight, as a real sensor is tared. It differs from the contacts' wrench of the sample by
        the peg's inertia (and the sample's average over the substeps), which cdsim's sensor
        leaves out."""
        m, d = self.model, self.data
        a, b = m.sensor_adr[0], m.sensor_adr[1]
        site = d.site_xpos[self._site]
        r = d.site_xmat[self._site].reshape(3, 3)
        weight = m.body_mass[self._peg_body] * m.opt.gravity
        lever = d.xipos[self._peg_body] - site
        tare = np.concatenate([r.T @ weight, r.T @ np.cross(lever, weight)])
        return -np.concatenate([d.sensordata[a:a + 3], d.sensordata[b:b + 3]]) - tare

def _pose_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """``[p_target − p; log(R_target Rᵀ)]``, as ``cdsim_controller::ik::pose_error``."""
    r = target[:3, :3] @ current[:3, :3].T
    angle = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(r) - 1.0))))
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    axis = w * (0.5 if angle < 1e-9 else angle / (2.0 * math.sin(angle)))
    return np.concatenate([target[:3, 3] - current[:3, 3], axis])


def probe_stiffness(scenario: Any, at_time: float, *, overrides: Optional[Mapping[str, Any]] = None,
                    force: float = 1.0, torque: float = 0.05, settle_s: float = 1.0,
                    average_s: float = 0.2, plant: Optional[MujocoPlant] = None) -> dict:
    """``cdsim probe-stiffness`` on both engines: the paper's controller run kinematically to
    ``at_time``, its posture and joint stiffness frozen, ± ``force`` (N) and ± ``torque`` (N·m)
    along each axis of Σ_obj applied between the flanges at the tool frame, the arms settled for
    ``settle_s`` and the relative displacement averaged over its last ``average_s``; the 6×6
    stiffness (Σ_obj) fitted from the central differences, as the Rust probe fits it. Returns
    rapier's probe (``K_meas``, ``K_c`` of Eq. 3, ``q``, ``K_joint``) with ``K_meas_mujoco`` and
    the relative Frobenius differences ``mujoco_vs_K_c`` and ``mujoco_vs_rapier``."""
    r = json.loads(_native.probe_stiffness(fspath(scenario), float(at_time), _overrides(overrides)))
    plant = plant or MujocoPlant(scenario, overrides=overrides)
    q, k = np.array(r["q"]), np.array(r["K_joint"])
    hold = {"q_cmd": q, "qdot_cmd": np.zeros(14), "k_joint": k, "tau_ff": np.zeros(14), "damping": None}
    steps = round(settle_s / plant.dt)
    average = max(1, round(average_s / plant.dt))
    x = np.zeros((6, 6))
    for axis in range(6):
        mean = []
        for sign in (1.0, -1.0):
            plant.reset(q)
            obj0, tool0 = plant.flange(0) @ plant.T_flange_obj, plant.flange(1) @ plant.T_flange_tool
            rest = np.linalg.inv(obj0) @ tool0
            w = np.zeros(6)
            w[axis] = sign * (force if axis < 3 else torque)
            f, tau = obj0[:3, :3] @ w[:3], obj0[:3, :3] @ w[3:]
            d = plant.data
            d.xfrc_applied[:] = 0.0
            for body, s in ((plant._flange[1], 1.0), (plant._flange[0], -1.0)):
                # xfrc_applied acts at the body's centre of mass; its lever is taken once, as rapier's
                # add_force_at_point takes it
                arm = tool0[:3, 3] - d.xipos[body]
                d.xfrc_applied[body, :3] = s * f
                d.xfrc_applied[body, 3:] = s * (tau + np.cross(arm, f))
            total = np.zeros(6)
            for step in range(steps):
                plant.advance(hold, plant.dt)
                if step >= steps - average:
                    obj, tool = plant.flange(0) @ plant.T_flange_obj, plant.flange(1) @ plant.T_flange_tool
                    total += _pose_error(np.linalg.inv(obj) @ tool, rest)
            mean.append(total / average)
        x[:, axis] = 0.5 * (mean[0] - mean[1])
    plant.data.xfrc_applied[:] = 0.0
    k_meas = np.diag([force] * 3 + [torque] * 3) @ np.linalg.inv(x)
    k_c, k_rapier = np.array(r["K_c"]), np.array(r["K_meas"])
    r["K_meas_mujoco"] = k_meas.tolist()
    r["mujoco_vs_K_c"] = float(np.linalg.norm(k_meas - k_c) / np.linalg.norm(k_c))
    r["mujoco_vs_rapier"] = float(np.linalg.norm(k_meas - k_rapier) / np.linalg.norm(k_rapier))
    return r
