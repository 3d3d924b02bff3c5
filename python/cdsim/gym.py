"""Gymnasium environments of the peg-in-hole cell: ``cdsim/PegInHole-v0``, registered by
``import cdsim`` when Gymnasium is installed (the ``[gym]`` extra), and its vector form
:class:`PegInHoleVecEnv` (``cdsim.VecEnv``): N cells stepped together on Rust threads. Without
``scenario=`` they run the shipped hole_z, from any folder.

>>> import gymnasium as gym, cdsim                                         # doctest: +SKIP
>>> env = gym.make("cdsim/PegInHole-v0")                                  # doctest: +SKIP
>>> envs = cdsim.VecEnv(8)                                                # doctest: +SKIP
>>> envs = gym.make_vec("cdsim/PegInHole-v0", 8, vectorization_mode="vector_entry_point")  # doctest: +SKIP
"""

from __future__ import annotations

import json
from typing import Any, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import RunStopped, ScenarioError, StateError, _extra, _native, _overrides, _path, scenario_path
from .types import Summary

gymnasium = _extra("gymnasium", "gym", "gym")
from gymnasium import spaces  # noqa: E402
from gymnasium.vector import AutoresetMode, VectorEnv  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402

__all__ = ["PegInHoleEnv", "PegInHoleVecEnv"]

#: Insertion metrics of the run's summary that ``info["metrics"]`` carries at an episode's end
#: (each a key of :class:`cdsim.types.Summary`, checked here at import and read strictly).
METRICS = (
    "success",
    "insertion_depth_m",
    "max_insertion_depth_m",
    "time_to_insert_s",
    "first_contact_s",
    "jammed",
    "wedged",
    "peak_contact_force_n",
    "peak_lateral_force_n",
    "peak_axial_force_n",
    "mean_contact_force_n",
    "e_K_final",
)
_unknown = set(METRICS) - set(Summary.__required_keys__) - set(Summary.__optional_keys__)
if _unknown:
    raise ImportError(f"cdsim.gym: METRICS names keys no summary has: {sorted(_unknown)}")

_OBS = {name: slice(start, start + n) for name, start, n in _native.OBS_LAYOUT}
_INFO_FLOATS = ("t", "depth", "lateral", "tilt", "force_axial", "force_lateral")
_INFO_FLAGS = ("inserted", "jammed")


def _sensors(sensors: Any) -> dict:
    """``sensors=`` of the envs: ``None`` (exact), a preset's name or a list of them, or
    ``{"presets": [...], "randomise": {dotted path: (low, high)}}``."""
    if sensors is None:
        return {"presets": [], "randomise": {}, "active": False}
    if isinstance(sensors, str):
        sensors = {"presets": [sensors]}
    elif not isinstance(sensors, Mapping):
        sensors = {"presets": list(sensors)}
    unknown = set(sensors) - {"presets", "randomise"}
    if unknown:
        raise ScenarioError(f"sensors: unknown keys {sorted(unknown)}; the keys are presets, randomise")
    presets = sensors.get("presets", [])
    presets = [presets] if isinstance(presets, str) else [str(p) for p in presets]
    randomise = {}
    for path, bounds in dict(sensors.get("randomise", {})).items():
        if not (str(path).startswith("sensors.") or str(path).startswith("interface.")):
            raise ScenarioError(f"sensors.randomise: {path}: only [sensors] and [interface] fields are drawn per episode")
        try:
            lo, hi = bounds
        except (TypeError, ValueError):
            raise ScenarioError(f"sensors.randomise: {path}: expected (low, high), got {bounds!r}") from None
        if not lo <= hi:
            raise ScenarioError(f"sensors.randomise: {path}: low {lo} above high {hi}")
        randomise[str(path)] = (lo, hi)
    return {"presets": presets, "randomise": randomise, "active": True}


class _Cells:
    """N environments' native side (``_native.EnvBatch``) and what the Python side adds: each
    environment's generator of hole position errors, its episode's end, the spaces."""

    def __init__(
        self,
        n: int,
        scenario: Optional[str],
        *,
        action: str = "impedance",
        control_period: float = 0.01,
        hole_position_error: Sequence[Tuple[float, float]] = ((-0.001, 0.001), (-0.001, 0.001)),
        max_step: float = 0.001,
        max_offset: float = 0.005,
        stiffness_range: Tuple[float, float] = (100.0, 5000.0),
        max_joint_step: float = 0.01,
        joint_stiffness_range: Tuple[float, float] = (10.0, 2000.0),
        force_limit: float = 20.0,
        progress_weight: float = 10.0,
        force_weight: float = 1.0,
        success_bonus: float = 10.0,
        overrides: Optional[dict] = None,
        sensors: Union[None, str, Sequence[str], Mapping[str, Any]] = None,
        record: Optional[str] = None,
        threads: Optional[int] = None,
    ) -> None:
        if scenario is None:
            scenario = scenario_path("hole_z")
        self.scenario = str(scenario)
        self.action_kind = action
        self.overrides = dict(overrides or {})
        self.sensors = _sensors(sensors)
        if self.sensors["presets"]:
            self.overrides["presets"] = list(self.sensors["presets"])
        self.hole_position_error = np.asarray(hole_position_error, dtype=np.float64)
        if self.hole_position_error.shape != (2, 2):
            raise ScenarioError("hole_position_error: ((low, high), (low, high)) in m, one per axis across the hole")
        params = {
            "action": action,
            "control_period": float(control_period),
            "max_step": float(max_step),
            "max_offset": float(max_offset),
            "stiffness_range": [float(v) for v in stiffness_range],
            "max_joint_step": float(max_joint_step),
            "joint_stiffness_range": [float(v) for v in joint_stiffness_range],
            "force_limit": float(force_limit),
            "progress_weight": float(progress_weight),
            "force_weight": float(force_weight),
            "success_bonus": float(success_bonus),
        }
        #: The parameters as given, by keyword (``stiffness_range``, ``success_bonus``, …).
        self.params = {k: tuple(v) if isinstance(v, list) else v for k, v in params.items() if k != "action"}
        self.native = _native.EnvBatch(
            self.scenario,
            n,
            json.dumps(params),
            overrides=_overrides(self.overrides),
            threads=threads,
            record=_path(record),
        )
        self.n = n
        self.ticks = self.native.ticks
        self.duration = self.native.duration
        self.hole_axis = self.native.hole_axis
        self.hole_depth = self.native.hole_depth
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.native.action_len,), dtype=np.float32)
        self.observation_space = spaces.Box(-10.0, 10.0, shape=(self.native.feature_len,), dtype=np.float32)
        self.ended = np.zeros(n, dtype=bool)
        self._every = np.ones(n, dtype=bool)
        self._every.flags.writeable = False

    def _arrays(self, features: bytes, obs: bytes) -> Tuple[np.ndarray, np.ndarray]:
        f = np.frombuffer(features, dtype=np.float32).reshape(self.n, -1)
        o = np.frombuffer(obs, dtype=np.float64).reshape(self.n, -1)
        return f, o

    def reset(self, index: Sequence[int], generators: Sequence[np.random.Generator]) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Starts environments ``index``, each drawing its hole position error from its
        generator; the features, observations and the errors drawn."""
        lo, hi = self.hole_position_error[:, 0], self.hole_position_error[:, 1]
        errors = np.array([g.uniform(lo, hi) for g in generators]).reshape(len(index), 2)
        # With `sensors=`: each episode's own sensor and link draws (after the hole error, so
        # that an env without sensors draws what it always did).
        per = [self._episode_sensors(g) for g in generators] if self.sensors["active"] else None
        f, o = self._arrays(*self.native.reset(list(index), [[float(a), float(b)] for a, b in errors], per))
        self.ended[list(index)] = False
        return f, o, errors

    def _episode_sensors(self, g: np.random.Generator) -> str:
        """One episode's overrides: fresh seeds of the sensors and the link, and each randomised
        field drawn uniformly in its range (an integer field among the integers)."""
        out: dict = {
            "sensors.seed": int(g.integers(0, 2**63 - 1)),
            "interface.seed": int(g.integers(0, 2**63 - 1)),
        }
        for path, (lo, hi) in self.sensors["randomise"].items():
            if isinstance(lo, (int, np.integer)) and isinstance(hi, (int, np.integer)):
                out[path] = int(g.integers(lo, hi, endpoint=True))
            else:
                out[path] = float(g.uniform(lo, hi))
        return json.dumps(out)

    def step(self, actions: np.ndarray, active: np.ndarray):
        actions = np.ascontiguousarray(actions, dtype=np.float64).reshape(self.n, -1)
        if actions.shape[1] != self.action_space.shape[0]:
            raise ValueError(f"actions: {actions.shape[1]} per environment, expected {self.action_space.shape[0]}")
        f, o, reward, term, trunc, stopped = self.native.step(actions.tobytes(), np.asarray(active, dtype=bool).tolist())
        f, o = self._arrays(f, o)
        term, trunc = np.array(term, dtype=bool), np.array(trunc, dtype=bool)
        for i in np.flatnonzero(stopped) if any(stopped) else ():
            summary = json.loads(self.native.summary(int(i)))
            raise RunStopped(f"environment {i}: the run stopped early: {summary['stop']}", summary)
        self.ended |= term | trunc
        return f, o, np.array(reward, dtype=np.float64), term, trunc

    def info(self, o: np.ndarray, i: int) -> dict:
        row = o[i]
        info: dict = {k: float(row[_OBS[k].start]) for k in _INFO_FLOATS}
        info.update({k: bool(row[_OBS[k].start] != 0.0) for k in _INFO_FLAGS})
        return info

    def infos(self, o: np.ndarray) -> dict:
        """:meth:`info` of every environment as ``SyncVectorEnv`` batches it: an array per key,
        with its ``_key`` mask (all true; one read-only array shared by the keys)."""
        out: dict = {}
        for k in _INFO_FLOATS:
            out[k], out["_" + k] = o[:, _OBS[k].start].copy(), self._every
        for k in _INFO_FLAGS:
            out[k], out["_" + k] = o[:, _OBS[k].start] != 0.0, self._every
        return out

    def metrics(self, i: int) -> dict:
        summary = json.loads(self.native.summary(i))
        return {k: summary[k] for k in METRICS}


class PegInHoleEnv(gymnasium.Env):
    """Insert the peg held by arm B into the hole of the object held by arm A, in the rapier
    physics of cdsim (the same run as ``cdsim run``: joint impedance at ζ = 0.7, gravity
    compensated, friction and F/T sensing at the peg).

    **Time.** An env step is ``control_period`` seconds (default 10 ms): a whole number of the
    scenario's control ticks (1 ms), each with the command the action set. A coarser tick trades
    force accuracy for speed: ``overrides={"controller.rate_hz": 500.0}`` is robosuite's 2 ms
    step (what it moves: ``cdsim converge``'s tick-rate rows, docs/physics.md).

    **Actions** (``action=`` at ``make`` time), ``Box(-1, 1)``:

    - ``"impedance"`` (6,): ``[Δ along, Δ across₁, Δ across₂, k along, k across₁, k across₂]``.
      The first three move the tip's target by up to ``max_step`` (m) per env step from the
      task's insertion trajectory, in Σ_obj: *along* is into the hole, *across* the other two
      axes of Σ_obj in order; the offset is kept within ``max_offset``. The last three choose the
      desired translational stiffness on those axes, log-uniformly in ``stiffness_range`` (N/m);
      the rotational part stays the scenario's. The paper's CDS controller realises them
      underneath (CMS and the null space): the policy learns *which* stiffness, not how.
    - ``"joint"`` (28,): 14 rest-angle increments (up to ``max_joint_step`` rad per env step,
      from the previous rest angles, the start's at reset) and 14 joint stiffnesses
      (log-uniformly in ``joint_stiffness_range``, N·m/rad) of arm A then arm B.

    **Observation** (float32, each scaled to about [-1, 1]): the tip against the physical hole —
    depth / hole depth, lateral offset / 5 mm, tilt / 0.05 rad; the contact force along the
    hole axis and across it / ``force_limit``; the F/T force / ``force_limit`` and torque / 2 N·m
    (sensor frame); the time / duration; then for ``"impedance"`` the target offset /
    ``max_offset`` (3) and log(k / 1000 N/m) (3), for ``"joint"`` q / π (14) and
    log(k / 100 N·m/rad) (14).

    **Reward** per env step: ``progress_weight`` × the depth gained / hole depth, minus
    ``force_weight`` × (|contact force| − ``force_limit``)₊ / ``force_limit``, plus
    ``success_bonus`` on the step the insertion completes.

    **Episode.** ``terminated`` when the insertion completes or jams (the run's events, the same
    as ``cdsim run`` reports), ``truncated`` at the scenario's duration. ``info``: the tip's depth,
    lateral offset and tilt, contact forces, ``inserted``, ``jammed``, ``t``; at the episode's end
    also ``metrics``, the run summary's insertion metrics (:data:`METRICS`).

    **Reset.** ``reset(seed=…)`` draws the hole's position error across its axis
    (``task.hole_position_error``) uniformly in ``hole_position_error`` (m, per axis) from the
    env's generator: the uncertainty the policy meets.

    **Sensors.** ``sensors=`` makes the loop read what a robot reads (``[sensors]`` and
    ``[interface]``, docs/reference.md): a preset's name or a list (``"lwr4_fri"``,
    ``["lwr4_fri", "ati_mini45"]``), or ``{"presets": [...], "randomise": {"sensors.force.noise":
    (0.0, 0.1), "interface.latency": (0, 3)}}``: each episode then draws fresh sensor and link
    seeds and every randomised field uniformly in its range (integers for integer bounds) from
    the env's generator, after the hole error. The paper's controller underneath reads them, and
    the F/T features are the sensor's reading; the tip and contact-force features stay the
    simulator's truth (privileged: a real cell has no such sensor).
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: Optional[str] = None, **kwargs: Any) -> None:
        self._cells = _Cells(1, scenario, threads=1, **kwargs)
        c = self._cells
        self.scenario, self.action_kind, self.overrides = c.scenario, c.action_kind, c.overrides
        self.ticks, self.duration, self.hole_axis, self.hole_depth = c.ticks, c.duration, c.hole_axis, c.hole_depth
        self.action_space, self.observation_space = c.action_space, c.observation_space
        self.hole_position_error = c.hole_position_error
        for k, v in c.params.items():
            setattr(self, k, v)
        self._started = False

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        f, o, errors = self._cells.reset([0], [self.np_random])
        self._started = True
        info = self._cells.info(o, 0)
        info["hole_position_error"] = errors[0]
        return f[0].copy(), info

    def step(self, action):
        if not self._started or self._cells.ended[0]:
            raise StateError("call reset() first: the episode has ended")
        action = np.asarray(action, dtype=np.float64).reshape(1, -1)
        if action.shape[1:] != self.action_space.shape:
            from . import CommandError

            raise CommandError(f"action: shape {action.shape[1:]}, expected {self.action_space.shape}")
        f, o, reward, term, trunc = self._cells.step(action, np.ones(1, dtype=bool))
        info = self._cells.info(o, 0)
        if term[0] or trunc[0]:
            info["metrics"] = self._cells.metrics(0)
        return f[0].copy(), float(reward[0]), bool(term[0]), bool(trunc[0]), info

    def close(self):
        self._cells.native.close()
        self._started = False


class PegInHoleVecEnv(VectorEnv):
    """``num_envs`` :class:`PegInHoleEnv` cells stepped together (``cdsim.VecEnv``), with
    Gymnasium's vector API: ``reset(seed=s)`` seeds environment i with ``s + i``, ``step`` takes
    a ``(num_envs, …)`` action array and returns batched features, rewards, ``terminated`` and
    ``truncated``, and ``info`` as ``SyncVectorEnv`` gives it (each key with its ``_key`` mask).
    Autoreset is Gymnasium's default, ``NEXT_STEP``: the step after an episode ends resets that
    environment (its action ignored, reward 0). Each step runs every environment's control ticks
    on ``threads`` Rust threads (default: one per environment, at most one per core) with the GIL
    released, and writes the features into one array.

    Environment i's numbers equal a single :class:`PegInHoleEnv`'s reset with seed ``s + i`` and
    given the same actions, bit for bit, whatever ``num_envs`` and ``threads``. The keyword
    arguments are :class:`PegInHoleEnv`'s, for every environment, plus ``threads``."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, scenario: Optional[str] = None, *, threads: Optional[int] = None, **kwargs: Any) -> None:
        if int(num_envs) < 1:
            raise ScenarioError(f"num_envs={num_envs}: at least 1")
        self.num_envs = int(num_envs)
        self._cells = _Cells(self.num_envs, scenario, threads=threads, **kwargs)
        c = self._cells
        self.scenario, self.action_kind = c.scenario, c.action_kind
        self.ticks, self.duration = c.ticks, c.duration
        self.threads = c.native.threads
        self.single_action_space, self.single_observation_space = c.action_space, c.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._generators: list = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    def reset(self, *, seed: Optional[Any] = None, options: Optional[dict] = None):
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ScenarioError(f"seed: {len(seeds)} seeds for {self.num_envs} environments")
        for i, s in enumerate(seeds):
            if s is not None or self._generators[i] is None:
                self._generators[i], _ = gymnasium.utils.seeding.np_random(s)
        index = list(range(self.num_envs))
        f, o, errors = self._cells.reset(index, self._generators)
        self._autoreset[:] = False
        self._started = True
        infos = self._cells.infos(o)
        infos["hole_position_error"], infos["_hole_position_error"] = errors, np.ones(self.num_envs, dtype=bool)
        return f.copy(), infos

    def step(self, actions):
        if not self._started:
            raise StateError("call reset() first")
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, *self.single_action_space.shape):
            from . import CommandError

            raise CommandError(f"actions: shape {actions.shape}, expected {(self.num_envs, *self.single_action_space.shape)}")
        again = np.flatnonzero(self._autoreset)
        errors = None
        if again.size:
            _, _, errors = self._cells.reset(list(again), [self._generators[i] for i in again])
        active = ~self._autoreset
        f, o, reward, term, trunc = self._cells.step(actions, active)
        infos = self._cells.infos(o)
        for i in np.flatnonzero(active & (term | trunc)):
            infos = self._add_info(infos, {"metrics": self._cells.metrics(int(i))}, int(i))
        for k, i in enumerate(again):
            infos = self._add_info(infos, {"hole_position_error": errors[k]}, int(i))
        self._autoreset = active & (term | trunc)
        return f.copy(), reward, term, trunc, infos

    def close_extras(self, **kwargs: Any) -> None:
        self._cells.native.close()


if "cdsim/PegInHole-v0" not in gymnasium.registry:
    gymnasium.register(
        id="cdsim/PegInHole-v0",
        entry_point="cdsim.gym:PegInHoleEnv",
        vector_entry_point="cdsim.gym:PegInHoleVecEnv",
    )
