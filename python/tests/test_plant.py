"""A plant written in Python (`cdsim.Plant`) under cdsim's loop: the kinematic plant written again
in NumPy gives the same summary as the built-in one, and a sample that is not one ends the run
naming the field and the time, with the summary and the recording kept."""

import numpy as np
import pytest

import cdsim
from conftest import SHORT, scenario


class NumpyKinematic:
    """The built-in kinematic plant again: the joints are where they are told to be."""

    def __init__(self, path, overrides=None):
        self.kin = cdsim.Kinematics(path, overrides=overrides)

    def sample(self, q, qdot):
        obj, tool = self.kin.frames(q)
        return {"t": self.t, "q": q, "qdot": qdot, "T_world_obj": obj, "T_world_tool": tool}

    def reset(self):
        self.t = 0.0
        return self.sample(self.kin.q0, np.zeros(14))

    def advance(self, command, dt):
        self.t += dt
        return self.sample(command["q_cmd"], command["qdot_cmd"])


class Spoiled(NumpyKinematic):
    """The NumPy kinematic plant whose sample is spoiled by `spoil` from `at` seconds on."""

    def __init__(self, path, spoil, at=0.05):
        super().__init__(path, overrides=SHORT)
        self.spoil, self.at = spoil, at

    def advance(self, command, dt):
        s = super().advance(command, dt)
        if self.t >= self.at - 1e-12:
            self.spoil(s)
        return s


def comparable(s):
    # The plant's name is the plant's own; everything else is the run's.
    return {k: v for k, v in s.items() if k not in ("timing", "plant")}


def test_a_python_kinematic_plant_gives_the_built_in_one_s_summary():
    p = scenario("hole_z")
    built_in = cdsim.run(p, plant="kinematic")
    python = cdsim.run(p, plant=NumpyKinematic(p))
    assert python["plant"] == "external" and built_in["plant"] == "kinematic"
    assert set(python) == set(built_in)
    assert comparable(python) == comparable(built_in)
    assert python["steps"] == 8000 and python["e_K_final"] < python["e_K_initial"]


def test_a_python_plant_steps_under_sim_with_the_paper_controller(tmp_path):
    p = scenario("hole_z")
    rrd = tmp_path / "r.rrd"
    with cdsim.Sim(p, plant=NumpyKinematic(p, SHORT), overrides=SHORT, record=rrd) as sim:
        controller = cdsim.PaperController(p, overrides=SHORT)
        obs = sim.reset()
        assert obs["wrench"] is None and obs["t"] == 0.0
        while not obs["done"]:
            obs = sim.step(controller.tick(obs))
        s = sim.summary()
    reference = cdsim.run(p, plant="kinematic", overrides=SHORT)
    assert s["plant"] == "external" and s["steps"] == reference["steps"]
    assert s["e_K_final"] == reference["e_K_final"]
    assert cdsim.read_recording(rrd, contents="/metrics/**").num_rows > 0


def scaled(s):
    s["T_world_tool"] = s["T_world_tool"] @ np.diag([1.01, 1.0, 1.0, 1.0])


def nan_qdot(s):
    s["qdot"] = np.array(s["qdot"], dtype=float)
    s["qdot"][3] = np.nan


def short_q(s):
    s["q"] = s["q"][:13]


def late(s):
    s["t"] += 0.001


def contact_without_sensor_pose(s):
    s["wrench"] = np.zeros(6)


@pytest.mark.parametrize(
    "spoil, message",
    [
        (short_q, r"sample\['q'\]: shape \(13,\), expected \(14,\)"),
        (nan_qdot, r"qdot\[3\] is NaN, not a finite number"),
        (scaled, r"T_world_tool: not a rotation"),
        (late, r"t is 0\.051000 s where the loop is at 0\.050000 s"),
        (contact_without_sensor_pose, r"sample\['T_world_sensor'\] is missing"),
    ],
)
def test_a_malformed_sample_ends_the_run_naming_the_field_and_the_time(spoil, message, tmp_path):
    p = scenario("hole_z")
    rrd = tmp_path / "r.rrd"
    with pytest.raises(cdsim.RunStopped, match=message) as e:
        cdsim.run(p, plant=Spoiled(p, spoil), overrides=SHORT, record=rrd)
    assert "plant at t = 0.0490 s" in str(e.value) and "advance() at t = 0.050000 s" in str(e.value)
    summary = e.value.summary
    assert summary["stop"]["kind"] == "failed" and summary["stop"]["during"] == "plant"
    assert summary["steps"] == 49
    assert cdsim.read_recording(rrd, contents="/metrics/**").num_rows >= 4


def test_a_plant_that_is_not_one_is_refused_at_the_start():
    p = scenario("hole_z")
    with pytest.raises(cdsim.PlantError, match=r"object has no reset\(\)"):
        cdsim.run(p, plant=object())

    class BadStart(NumpyKinematic):
        def reset(self):
            s = super().reset()
            s["T_world_obj"] = np.eye(3)
            return s

    with pytest.raises(cdsim.PlantError, match=r"reset\(\) at t = 0\.000000 s: sample\['T_world_obj'\]"):
        cdsim.run(p, plant=BadStart(p))

    class Raises(NumpyKinematic):
        def advance(self, command, dt):
            raise ZeroDivisionError("the engine failed")

    with pytest.raises(cdsim.RunStopped, match="ZeroDivisionError: the engine failed") as e:
        cdsim.run(p, plant=Raises(p), overrides=SHORT)
    assert e.value.summary["steps"] == 0


def test_contact_points_reach_the_metrics():
    """A plant with contact sensing: its F/T wrench and contact points are what the metrics
    read (the peg pressed by a constant 5 N along the world's −z from 0.5 s on)."""
    p = scenario("hole_z")

    class Pressed(NumpyKinematic):
        # A plant with contact sensing says so from its first sample on.
        def reset(self):
            return self.sensed(super().reset())

        def advance(self, command, dt):
            return self.sensed(super().advance(command, dt))

        def sensed(self, s):
            tool = s["T_world_tool"]
            s["T_world_sensor"] = tool
            force_world = np.array([0.0, 0.0, -5.0]) if self.t > 0.5 else np.zeros(3)
            s["wrench"] = np.concatenate([tool[:3, :3].T @ force_world, np.zeros(3)])
            k = 1 if self.t > 0.5 else 0
            s["contact_points"] = np.tile(tool[:3, 3], (k, 1))
            s["contact_normals"] = np.tile([0.0, 0.0, 1.0], (k, 1))
            s["contact_forces"] = np.tile(force_world, (k, 1))
            s["contact_penetrations"] = np.zeros(k)
            return s

    s = cdsim.run(p, plant=Pressed(p), overrides=SHORT)
    assert s["plant"] == "external"
    assert s["first_contact_s"] == pytest.approx(0.501, abs=0.0015)
    # The summary's peaks are of the filtered reading (docs/reference.md), which settles on 5 N.
    assert s["peak_ft_force_n"] == pytest.approx(5.0, rel=1e-6)
    assert s["peak_contact_force_n"] == pytest.approx(5.0, rel=1e-6)
