"""MuJoCo under cdsim's loop (`cdsim.mujoco.MujocoPlant`): the same run, summary and recording as
the rapier physics; before contact both engines hold the start and follow the approach within the
tolerances stated in docs/physics.md ("A second engine"), Eq. 3's probe measures the same
stiffness on both, and MuJoCo's own F/T sensor reads what the contacts' wrench says."""

import numpy as np
import pytest

import cdsim
import cdsim.mujoco
from conftest import SHORT, scenario

#: Before the first contact, MuJoCo against rapier under the same controller (hole_z, measured
#: 2026-12-22: 3.2e-4 rad and 1.3e-5 m): every joint angle, and the tool's position in Σ_obj.
JOINT_TOLERANCE = 1e-3
TOOL_TOLERANCE = 5e-5
#: Eq. 3's probe, relative Frobenius difference (measured 0.13 % to rapier's and to K_c).
PROBE_TOLERANCE = 5e-3


def test_hole_z_on_mujoco_gives_the_summary_of_a_rapier_run_and_a_recording(tmp_path):
    p = scenario("hole_z")
    rrd = tmp_path / "hole_z.mujoco.rrd"
    mujoco = cdsim.run(p, plant=cdsim.mujoco.MujocoPlant(p), record=rrd)
    rapier = cdsim.run(p)
    assert mujoco["plant"] == "external" and set(mujoco) == set(rapier)
    assert mujoco["steps"] == rapier["steps"] == 8000
    # The same insertion on both engines: inserted, within 20 ms of each other.
    assert mujoco["success"] and rapier["success"]
    assert abs(mujoco["time_to_insert_s"] - rapier["time_to_insert_s"]) < 0.02
    assert mujoco["peak_axial_force_n"] > 1.0 and mujoco["peak_contact_force_n"] > 1.0
    forces = cdsim.read_recording(rrd, contents="/metrics/**")
    assert forces.num_rows > 100


def test_before_contact_both_engines_hold_the_start_and_follow_the_approach():
    p = scenario("hole_z")
    first_contact = cdsim.run(p)["first_contact_s"]
    plants = ("physics", cdsim.mujoco.MujocoPlant(p))
    sims = [cdsim.Sim(p, plant=plant) for plant in plants]
    controllers = [cdsim.PaperController(p) for _ in plants]
    obs = [s.reset() for s in sims]
    worst = {"hold": [0.0, 0.0], "approach": [0.0, 0.0]}
    while True:
        obs = [s.step(c.tick(o)) for s, c, o in zip(sims, controllers, obs)]
        if any(o["in_contact"] for o in obs):
            break
        phase = worst["hold" if obs[0]["t"] < 4.0 else "approach"]
        tool = [np.linalg.solve(o["T_world_obj"], o["T_world_tool"])[:3, 3] for o in obs]
        phase[0] = max(phase[0], np.abs(obs[0]["q"] - obs[1]["q"]).max())
        phase[1] = max(phase[1], np.linalg.norm(tool[0] - tool[1]))
    for s in sims:
        s.close()
    # MuJoCo's sharp-edged cylinder meets the chamfer 9 ms before rapier's filleted one.
    assert first_contact - 0.015 < obs[0]["t"] <= first_contact, (obs[0]["t"], first_contact)
    for phase, (dq, dx) in worst.items():
        assert dq < JOINT_TOLERANCE, f"{phase}: joints {dq:.2e} rad apart"
        assert dx < TOOL_TOLERANCE, f"{phase}: the tool {dx:.2e} m apart in Σ_obj"
    # The approach moved the peg to the mouth (the comparison is not of two resting cells).
    assert obs[0]["depth"] > -0.002, obs[0]["depth"]


def test_eq3_probe_measures_the_same_stiffness_on_both_engines():
    r = cdsim.mujoco.probe_stiffness(scenario("hole_z"), 3.0)
    assert r["relative_error"] < PROBE_TOLERANCE  # rapier against Eq. 3
    assert r["mujoco_vs_K_c"] < PROBE_TOLERANCE
    assert r["mujoco_vs_rapier"] < PROBE_TOLERANCE
    k = np.array(r["K_meas_mujoco"])
    assert k[2, 2] > 4 * k[0, 0]  # the shaped stiffness: stiff along the hole (z), soft across


def test_mujoco_s_own_ft_sensor_reads_the_contacts_wrench_of_a_pressed_peg():
    # SHORT's 8 mm hole, driven 3 mm below its bottom, and the last command then held 0.3 s:
    # the peg pressed and at rest, so the peg's inertia is out of MuJoCo's sensor reading.
    p = scenario("hole_z")
    overrides = {**SHORT, "task.depth": 0.011}
    plant = cdsim.mujoco.MujocoPlant(p, overrides=overrides)
    with cdsim.Sim(p, plant=plant, overrides=overrides) as sim:
        controller = cdsim.PaperController(p, overrides=overrides)
        obs = sim.reset()
        while not obs["done"]:
            command = controller.tick(obs)
            obs = sim.step(command)
    hold = {**{k: command[k] for k in ("q_cmd", "k_joint", "tau_ff")}, "qdot_cmd": np.zeros(14), "damping": None}
    for _ in range(300):
        sample = plant.advance(hold, plant.dt)
    contacts, sensor = sample["wrench"], plant.ft_sensor()
    assert contacts[2] < -2.0, contacts  # pressed along the hole (−z of the sensor's Σ_T)
    assert np.abs(sensor[:3] - contacts[:3]).max() < 0.01, (sensor, contacts)
    assert np.abs(sensor[3:] - contacts[3:]).max() < 1e-3, (sensor, contacts)


def test_a_mesh_collision_is_refused_naming_the_file_and_the_link(tmp_path):
    import xml.etree.ElementTree as ET

    description = cdsim.mujoco.cell_description(scenario("hole_z"))
    tree = ET.parse(description["arms"][0]["urdf"])
    link = next(l for l in tree.getroot().iter("link") if l.find("collision") is not None)
    geometry = link.find("collision").find("geometry")
    for shape in list(geometry):
        geometry.remove(shape)
    ET.SubElement(geometry, "mesh", filename="link.stl")
    urdf = tmp_path / "arm.urdf"
    tree.write(urdf)
    description["arms"][0]["urdf"] = str(urdf)
    with pytest.raises(cdsim.ScenarioError, match=rf"arm\.urdf: link '{link.get('name')}' collides with a <mesh>"):
        cdsim.mujoco.twin_xml(description)


def test_the_description_places_the_sensor_at_the_peg_s_base():
    d = cdsim.mujoco.cell_description(scenario("hole_z"))
    report = d["inspect"]
    geometry = report["geometry"]
    shift = np.eye(4)
    shift[2, 3] = -0.08  # hole_z's peg: 80 mm from the sensor's face to the tip (Σ_T)
    assert np.allclose(geometry["T_flange_sensor"], np.array(report["T_flange_tool"]) @ shift, atol=1e-12)
    assert len(geometry["block"]) == 97 and geometry["peg"]["radius"] == 0.01
    assert d["dt"] == 0.001 and d["contact_frequency_hz"] == 240.0
