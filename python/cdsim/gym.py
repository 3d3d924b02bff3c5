"""A Gymnasium environment of the peg-in-hole cell: ``cdsim/PegInHole-v0``, registered by
``import cdsim`` when Gymnasium is installed (the ``[gym]`` extra). Without ``scenario=`` it runs
the shipped hole_z, from any folder.

>>> import gymnasium as gym, cdsim                                         # doctest: +SKIP
>>> env = gym.make("cdsim/PegInHole-v0")                                  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any, Optional, Sequence, Tuple

import numpy as np

from . import CommandError, PaperController, ScenarioError, Sim, StateError, _extra, scenario_path
from .types import Summary

gymnasium = _extra("gymnasium", "gym", "gym")
from gymnasium import spaces  # noqa: E402

__all__ = ["PegInHoleEnv"]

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


class PegInHoleEnv(gymnasium.Env):
    """Insert the peg held by arm B into the hole of the object held by arm A, in the rapier
    physics of cdsim (the same run as ``cdsim run``: joint impedance at ζ = 0.7, gravity
    compensated, friction and F/T sensing at the peg).

    **Time.** An env step is ``control_period`` seconds (default 10 ms): a whole number of the
    scenario's control ticks (1 ms), each with the command the action set.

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
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Optional[str] = None,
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
        record: Optional[str] = None,
    ) -> None:
        if scenario is None:
            scenario = scenario_path("hole_z")
        if action not in ("impedance", "joint"):
            raise ScenarioError(f"action={action!r}: 'impedance' or 'joint'")
        self.scenario = str(scenario)
        self.action_kind = action
        self.overrides = dict(overrides or {})
        self.record = record
        self.hole_position_error = np.asarray(hole_position_error, dtype=np.float64)
        if self.hole_position_error.shape != (2, 2):
            raise ScenarioError("hole_position_error: ((low, high), (low, high)) in m, one per axis across the hole")
        probe = Sim(self.scenario, overrides=self.overrides)
        self.dt = probe.dt
        ticks = control_period / self.dt
        if abs(ticks - round(ticks)) > 1e-9 or round(ticks) < 1:
            raise ScenarioError(f"control_period={control_period}: a whole number of {self.dt} s ticks")
        self.ticks = int(round(ticks))
        self.duration = probe.duration
        self.hole_axis = probe.hole_axis
        self.hole_depth = probe.hole_depth
        probe.close()
        self.max_step = max_step
        self.max_offset = max_offset
        self.stiffness_range = stiffness_range
        self.max_joint_step = max_joint_step
        self.joint_stiffness_range = joint_stiffness_range
        self.force_limit = force_limit
        self.progress_weight = progress_weight
        self.force_weight = force_weight
        self.success_bonus = success_bonus
        # Σ_obj axes: along (into the hole: −axis), then the two across in order.
        axes = [self.hole_axis] + [a for a in range(3) if a != self.hole_axis]
        self._basis = np.zeros((3, 3))
        self._basis[axes[0], 0] = -1.0
        self._basis[axes[1], 1] = 1.0
        self._basis[axes[2], 2] = 1.0
        n = 6 if action == "impedance" else 28
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        m = 12 + (6 if action == "impedance" else 28)
        self.observation_space = spaces.Box(-10.0, 10.0, shape=(m,), dtype=np.float32)
        self._sim: Optional[Sim] = None

    @staticmethod
    def _log_scale(u: np.ndarray, lo: float, hi: float) -> np.ndarray:
        return lo * (hi / lo) ** ((np.clip(u, -1.0, 1.0) + 1.0) / 2.0)

    def _features(self, obs: dict) -> np.ndarray:
        w = obs["wrench"]
        f = np.zeros(6) if w is None else np.asarray(w)
        base = [
            obs["depth"] / self.hole_depth,
            obs["lateral"] / 0.005,
            obs["tilt"] / 0.05,
            obs["force_axial"] / self.force_limit,
            obs["force_lateral"] / self.force_limit,
            *(f[:3] / self.force_limit),
            *(f[3:] / 2.0),
            obs["t"] / self.duration,
        ]
        if self.action_kind == "impedance":
            extra = [*(self._offset / self.max_offset), *np.log(self._k / 1000.0)]
        else:
            extra = [*(obs["q"] / np.pi), *np.log(self._k_joint / 100.0)]
        return np.clip(np.asarray(base + extra, dtype=np.float32), -10.0, 10.0)

    def _info(self, obs: dict) -> dict:
        return {
            key: obs[key]
            for key in ("t", "depth", "lateral", "tilt", "force_axial", "force_lateral", "inserted", "jammed")
        }

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if self._sim is not None:
            self._sim.close()
        lo, hi = self.hole_position_error[:, 0], self.hole_position_error[:, 1]
        error = self.np_random.uniform(lo, hi)
        overrides = dict(self.overrides)
        overrides["task.hole_position_error"] = [float(error[0]), float(error[1])]
        self._sim = Sim(self.scenario, overrides=overrides, record=self.record)
        self._controller = PaperController(self.scenario, overrides=overrides)
        self._obs = self._sim.reset()
        self._offset = np.zeros(3)
        k = self._controller.k_desired
        self._k = np.array([k[i, i] for i in np.argmax(np.abs(self._basis), axis=0)])
        self._q_cmd = np.array(self._obs["q"])
        if self.action_kind == "joint":
            # The start's joint stiffness, as the paper's controller would command it first.
            start = PaperController(self.scenario, overrides=overrides).tick(self._obs)
            self._k_joint = np.array(start["k_joint"])
        self._depth = self._obs["depth"]
        self._ended = False
        info = self._info(self._obs)
        info["hole_position_error"] = error
        return self._features(self._obs), info

    def _command(self, action: np.ndarray) -> Optional[dict]:
        """The joint command of the env step (``None``: the paper's controller each tick)."""
        if self.action_kind == "impedance":
            self._offset = np.clip(self._offset + self.max_step * action[:3], -self.max_offset, self.max_offset)
            self._controller.set_target_offset(self._basis @ self._offset)
            self._k = self._log_scale(action[3:], *self.stiffness_range)
            k_obj = np.abs(self._basis) @ self._k
            self._controller.set_translational_stiffness(k_obj)
            return None
        self._q_cmd = self._q_cmd + self.max_joint_step * action[:14]
        self._k_joint = self._log_scale(action[14:], *self.joint_stiffness_range)
        return {"q_cmd": self._q_cmd, "k_joint": self._k_joint}

    def step(self, action):
        if self._sim is None or self._ended:
            raise StateError("call reset() first: the episode has ended")
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != self.action_space.shape:
            raise CommandError(f"action: shape {action.shape}, expected {self.action_space.shape}")
        if not np.all(np.isfinite(action)):
            raise CommandError(f"action: not finite: {action}")
        command = self._command(action)
        obs = self._obs
        for _ in range(self.ticks):
            obs = self._sim.step(command if command is not None else self._controller.tick(obs))
            if obs["done"] or obs["inserted"] or obs["jammed"]:
                break
        self._obs = obs
        force = float(np.hypot(obs["force_axial"], obs["force_lateral"]))
        reward = self.progress_weight * (obs["depth"] - self._depth) / self.hole_depth
        reward -= self.force_weight * max(0.0, force - self.force_limit) / self.force_limit
        self._depth = obs["depth"]
        terminated = bool(obs["inserted"] or obs["jammed"])
        if obs["inserted"]:
            reward += self.success_bonus
        truncated = bool(obs["done"]) and not terminated
        info = self._info(obs)
        if terminated or truncated:
            self._ended = True
            self._sim.close()
            summary = self._sim.summary()
            info["metrics"] = {k: summary[k] for k in METRICS}  # type: ignore[literal-required]
        return self._features(obs), float(reward), terminated, truncated, info

    def close(self):
        if self._sim is not None:
            self._sim.close()
            self._sim = None


if "cdsim/PegInHole-v0" not in gymnasium.registry:
    gymnasium.register(id="cdsim/PegInHole-v0", entry_point="cdsim.gym:PegInHoleEnv")
