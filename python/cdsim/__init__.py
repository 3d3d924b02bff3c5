"""cdsim from Python: the dual-arm CDS peg-in-hole testbed, built from the same Rust code as the
``cdsim`` command line (no second physics, no second copy of any metric).

Frames and units are the CLI's: SI throughout; ``T_world_obj`` and ``T_world_tool`` are 4×4
homogeneous transforms of the object frame Σ_obj and the tool (peg tip) frame Σ_T in the world;
a wrench is ``[force; torque]`` in the F/T sensor's frame; joints are ordered arm A (the object)
then arm B (the peg), 7 each.

>>> import cdsim
>>> summary = cdsim.run("assets/scenarios/hole_z.toml")              # doctest: +SKIP
>>> with cdsim.Sim("assets/scenarios/hole_z.toml") as sim:             # doctest: +SKIP
...     obs = sim.reset()
...     controller = cdsim.PaperController("assets/scenarios/hole_z.toml")
...     while not obs["done"]:
...         obs = sim.step(controller.tick(obs))
"""

from __future__ import annotations

import json
from os import PathLike, fspath
from typing import Any, Callable, Mapping, Optional, Union

import numpy as np

from . import _native

__all__ = [
    "run",
    "Sim",
    "PaperController",
    "read_recording",
    "read_results",
    "JOINTS",
    "VERSION",
]

#: Joints of the cell: arm A's 7, then arm B's 7.
JOINTS = 14
#: The version of cdsim (and of rapier) underneath.
VERSION: str = _native.VERSION

Path = Union[str, "PathLike[str]"]
Obs = dict
Command = Mapping[str, Any]

# The packed layouts of the native module, as offsets (checked against it at import).
_OBS = {name: (start, n) for name, start, n in _native.OBS_LAYOUT}
_CMD = {name: (start, n) for name, start, n in _native.CMD_LAYOUT}
assert _OBS["q"] == (1, 14) and _OBS["wrench"] == (61, 6) and _OBS["jammed"] == (74, 1)
assert _CMD["k_joint"] == (28, 14) and _CMD["damping"] == (57, 14) and _native.CMD_LEN == 71


def _obs(raw: bytes, done: bool) -> Obs:
    """The observation dict of a packed buffer: one copy, then views into it (so that a
    controller given this dict back reads it without packing it again)."""
    v = np.frombuffer(raw, dtype=np.float64).copy()
    x = v.tolist()  # the scalars as Python floats, in one call
    return {
        "t": x[0],
        "q": v[1:15],
        "qdot": v[15:29],
        "T_world_obj": v[29:45].reshape(4, 4),
        "T_world_tool": v[45:61].reshape(4, 4),
        "wrench": None if x[61] != x[61] else v[61:67],  # NaN: no F/T sensor (kinematic plant)
        "depth": x[67],
        "lateral": x[68],
        "tilt": x[69],
        "force_axial": x[70],
        "force_lateral": x[71],
        "in_contact": x[72] != 0.0,
        "inserted": x[73] != 0.0,
        "jammed": x[74] != 0.0,
        "done": done,
    }


def _pack_obs(obs: Obs) -> bytes:
    """An observation dict back to its packed form (what the paper's controller reads of it:
    t, q, qdot, wrench). A dict from :class:`Sim` is its buffer as is, edits in place included."""
    q = obs["q"]
    buf = getattr(q, "base", None)
    w = obs.get("wrench")
    if (
        isinstance(buf, np.ndarray)
        and buf.shape == (_native.OBS_LEN,)
        and obs["qdot"].base is buf
        and (w is None or getattr(w, "base", None) is buf)
        and obs["t"] == buf[0]
    ):
        return buf.tobytes()
    v = np.zeros(_native.OBS_LEN)
    v[0] = float(obs["t"])
    for key, (start, n) in (("q", (1, 14)), ("qdot", (15, 14))):
        x = np.asarray(obs[key], dtype=np.float64)
        if x.shape != (n,):
            raise ValueError(f"obs[{key!r}]: shape {x.shape}, expected ({n},)")
        v[start : start + n] = x
    if w is None:
        v[61:67] = np.nan
    else:
        x = np.asarray(w, dtype=np.float64)
        if x.shape != (6,):
            raise ValueError(f"obs['wrench']: shape {x.shape}, expected (6,)")
        v[61:67] = x
    return v.tobytes()


_COMMAND_KEYS = {"q_cmd", "qdot_cmd", "k_joint", "tau_ff", "damping", "diagnostics", "e_K", "K_c", "k_cms"}
_VECTORS = (("q_cmd", 0, False), ("qdot_cmd", 14, True), ("k_joint", 28, False), ("tau_ff", 42, True))


def _pack_command(command: Command) -> bytes:
    """A command dict (``q_cmd``, ``k_joint``; optional ``qdot_cmd``, ``damping``, ``tau_ff``) in
    its packed form. Shapes are checked here, values (NaN, a negative stiffness, a torque past
    the effort limit, a damping ratio outside [0, 2]) on the Rust side, which names the key, the
    joint and the value; either raises ``ValueError``."""
    if type(command) is not dict and not isinstance(command, Mapping):
        raise ValueError(f"a command is a dict of arrays, got {type(command).__name__}")
    q = command.get("q_cmd")
    buf = getattr(q, "base", None)
    damping = command.get("damping")
    if (
        # A command from PaperController.tick: views of one buffer (edits in place included).
        isinstance(buf, np.ndarray)
        and buf.shape == (_native.CMD_LEN,)
        and getattr(command.get("k_joint"), "base", None) is buf
        and getattr(command.get("qdot_cmd"), "base", None) is buf
        and getattr(command.get("tau_ff"), "base", None) is buf
        and (damping is None or getattr(damping, "base", None) is buf)
    ):
        if damping is None and buf[56] != 0.0:
            buf = buf.copy()
            buf[56] = 0.0
        return buf.tobytes()
    unknown = set(command) - _COMMAND_KEYS
    if unknown:
        raise ValueError(f"command: unknown key(s) {sorted(unknown)}")
    buf = np.zeros(_native.CMD_LEN)
    for key, start, optional in _VECTORS + (("damping", 57, True),):
        x = command.get(key)
        if x is None:
            if optional:
                continue
            raise ValueError(f"command[{key!r}] is missing: give {JOINTS} values")
        x = np.asarray(x, dtype=np.float64)
        if x.shape == () and optional:
            x = np.full(JOINTS, float(x))
        if x.shape != (JOINTS,):
            raise ValueError(f"command[{key!r}]: shape {x.shape}, expected ({JOINTS},)")
        buf[start : start + JOINTS] = x
    buf[56] = 0.0 if damping is None else 1.0
    return buf.tobytes()


def _overrides(overrides: Optional[Mapping[str, Any]]) -> Optional[str]:
    if overrides is None:
        return None
    if not isinstance(overrides, Mapping):
        raise ValueError("overrides: a dict of dotted path → value, e.g. {'physics.friction': 0.8}")

    def plain(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, (np.floating, np.integer)):
            return v.item()
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    return json.dumps({str(k): plain(v) for k, v in overrides.items()})


def _path(p: Optional[Path]) -> Optional[str]:
    return None if p is None else fspath(p)


def run(
    scenario_path: Path,
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    controller: Optional[Callable[[Obs], Command]] = None,
    record: Optional[Path] = None,
    plant: str = "physics",
) -> dict:
    """``cdsim run``: the scenario (with ``overrides``, dotted paths as in sweep files) to its
    end; the summary, as ``cdsim run --summary`` writes it. ``controller`` ``None`` runs the
    scenario's own; a callable ``obs -> command dict`` runs instead, once per control tick
    (a command with ``"diagnostics"`` from :meth:`PaperController.tick` reports them).
    ``record``: an ``.rrd`` path. A controller that raises ends the run with its exception,
    whose ``summary`` attribute holds the summary so far; Ctrl-C raises ``KeyboardInterrupt``
    with the recording closed."""
    callback = None
    if controller is not None:
        if not callable(controller):
            raise ValueError("controller: a callable obs -> command dict, or None")

        def callback(raw: bytes):
            command = controller(_obs(raw, False))
            diagnostics = command.get("diagnostics") if isinstance(command, Mapping) else None
            return _pack_command(command), diagnostics

    try:
        text = _native.run(
            fspath(scenario_path),
            overrides=_overrides(overrides),
            controller=callback,
            record=_path(record),
            plant=plant,
        )
    except BaseException as e:
        if isinstance(getattr(e, "summary", None), str):
            e.summary = json.loads(e.summary)
        raise
    return json.loads(text)


class Sim:
    """One run of a scenario stepped a control tick at a time: ``reset() -> obs``,
    ``step(command) -> obs`` until ``obs["done"]``, ``summary()``.

    ``obs``: ``t`` (s), ``q``, ``qdot`` (14,), ``T_world_obj``, ``T_world_tool`` (4, 4), ``wrench``
    (6,: force then torque, F/T sensor frame; ``None`` on the kinematic plant), the tip against
    the hole (``depth`` below the mouth, ``lateral`` off the axis, m; ``tilt``, rad), the contact
    force on the peg along the hole axis (``force_axial``, + out of the hole) and across it
    (``force_lateral``), N, flags ``in_contact``, ``inserted`` and ``jammed`` (the run's events so
    far), and ``done``. ``command``: ``q_cmd`` and ``k_joint`` (14,), optional ``qdot_cmd``,
    ``damping`` (ratio ζ per joint) and ``tau_ff`` (N·m) — the joint-impedance interface.
    """

    def __init__(
        self,
        scenario_path: Path,
        *,
        plant: str = "physics",
        overrides: Optional[Mapping[str, Any]] = None,
        record: Optional[Path] = None,
    ) -> None:
        self._sim = _native.Sim(
            fspath(scenario_path), plant=plant, overrides=_overrides(overrides), record=_path(record)
        )
        self.scenario_path = fspath(scenario_path)

    @property
    def dt(self) -> float:
        """The control period (s)."""
        return self._sim.dt

    @property
    def steps(self) -> int:
        """Control ticks in the scenario's duration."""
        return self._sim.steps

    def reset(self, seed: Optional[int] = None) -> Obs:
        """Starts the run from the scenario's start (ending one that is going); the first
        observation. The simulation is deterministic: ``seed`` is accepted for the Gymnasium
        convention and changes nothing (vary the scenario with ``overrides``)."""
        del seed
        return _obs(self._sim.reset(), False)

    def step(self, command: Command) -> Obs:
        """One control tick of ``command``; the observation after it. Raises ``RuntimeError``
        once the run has ended, or when it stops early (then ``summary()`` says why)."""
        packed = _pack_command(command)  # a Mapping, or a ValueError
        raw, done = self._sim.step(packed, command.get("diagnostics"))
        return _obs(raw, done)

    def summary(self) -> dict:
        """The summary of the run that ended (as ``cdsim run --summary``)."""
        return json.loads(self._sim.summary())

    def close(self) -> None:
        """Ends the run at this tick, keeping its summary and recording."""
        self._sim.close()

    def __enter__(self) -> "Sim":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class PaperController:
    """Ajoudani et al.'s CDS/CMS controller on the scenario's task (``mode``: ``"cds_cms"``,
    ``"cms_only"`` or ``"cds_only"``; ``None``: the scenario's), for a loop written in Python.
    ``tick(obs)`` returns the command dict with the controller's ``e_K``, ``K_c`` (6×6, Σ_obj),
    ``k_cms`` and ``diagnostics`` (handed back to :meth:`Sim.step` so the run reports them)."""

    def __init__(
        self,
        scenario_path: Path,
        *,
        mode: Optional[str] = None,
        overrides: Optional[Mapping[str, Any]] = None,
    ) -> None:
        self._c = _native.PaperController(fspath(scenario_path), mode=mode, overrides=_overrides(overrides))

    @property
    def mode(self) -> str:
        return self._c.mode

    def tick(self, obs: Obs) -> dict:
        raw, d = self._c.tick(_pack_obs(obs))
        v = np.frombuffer(raw, dtype=np.float64).copy()
        return {
            "q_cmd": v[0:14],
            "qdot_cmd": v[14:28],
            "k_joint": v[28:42],
            "tau_ff": v[42:56],
            "damping": v[57:71] if v[56] else None,
            "e_K": d.e_K,
            "K_c": np.frombuffer(d.K_c, dtype=np.float64).reshape(6, 6),
            "k_cms": d.k_cms,
            "diagnostics": d,
        }

    @property
    def k_desired(self) -> np.ndarray:
        """K_des in Σ_obj (6×6)."""
        return np.array(self._c.k_desired()).reshape(6, 6)

    def set_k_desired(self, k: np.ndarray) -> None:
        """Replaces K_des (6×6, Σ_obj; symmetric positive definite)."""
        k = np.asarray(k, dtype=np.float64)
        if k.shape != (6, 6):
            raise ValueError(f"K_des: shape {k.shape}, expected (6, 6)")
        self._c.set_k_desired(k.reshape(-1).tolist())

    def set_translational_stiffness(self, k_xyz: np.ndarray) -> None:
        """K_des's translational diagonal (N/m, Σ_obj), its rotational part kept."""
        k = self.k_desired
        x = np.asarray(k_xyz, dtype=np.float64)
        if x.shape != (3,):
            raise ValueError(f"k_xyz: shape {x.shape}, expected (3,)")
        k[:3, :3] = np.diag(x)
        k[:3, 3:] = 0.0
        k[3:, :3] = 0.0
        self.set_k_desired(k)

    def set_target_offset(self, offset: np.ndarray) -> None:
        """Shifts the tool's target from the task's trajectory by ``offset`` (Σ_obj, m)."""
        x = np.asarray(offset, dtype=np.float64).reshape(-1)
        if x.shape != (3,):
            raise ValueError(f"offset: shape {x.shape}, expected (3,)")
        self._c.set_target_offset([float(v) for v in x])


def read_recording(path: Path, *, index: str = "sim_time", contents: str = "/**"):
    """A recording's time series as a ``pyarrow.Table``: one row per ``index`` value (``sim_time``
    or ``step``), a column per entity and component (``/metrics/e_K:Scalars:scalars``, …), read
    by rerun's own reader of the version cdsim writes (``rerun-sdk[datafusion]==0.36``, the
    ``[rerun]`` extra), through a local server on loopback. E.g.
    ``read_recording("out/hole_z.rrd", contents="/metrics/**")``."""
    import rerun as rr

    with rr.server.Server(host="127.0.0.1", datasets={"run": [fspath(path)]}) as server:
        dataset = server.client().get_dataset("run")
        return dataset.filter_contents([contents]).reader(index=index).to_arrow_table()


def read_results(sweep_dir: Path):
    """A sweep's ``results.parquet`` as a pandas DataFrame (one line: ``pandas.read_parquet``)."""
    import pandas as pd

    return pd.read_parquet(fspath(sweep_dir) + "/results.parquet")


