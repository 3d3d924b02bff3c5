"""A fixed-stiffness controller in a few lines: hold the start posture's joints stiff and slide
the peg's rest angles along the joint-space direction the paper's controller would take, but
with one constant joint stiffness — no CDS, no CMS. Usage: python fixed_stiffness.py [SCENARIO]"""

import sys

import numpy as np

import cdsim

scenario = sys.argv[1] if len(sys.argv) > 1 else "assets/scenarios/hole_z.toml"
paper = cdsim.PaperController(scenario)  # only its rest angles: where the task wants the joints
K = np.full(cdsim.JOINTS, 400.0)  # N·m/rad, every joint


def fixed(obs):
    command = paper.tick(obs)
    return {"q_cmd": command["q_cmd"], "k_joint": K}


summary = cdsim.run(scenario, controller=fixed, overrides={"task.duration": 2.0, "task.hold": 0.3,
                                                            "task.insertion_time": 1.5})
print(f"fixed {K[0]:.0f} N·m/rad: depth {1e3 * summary['max_insertion_depth_m']:.2f} mm, "
      f"peak contact {summary['peak_contact_force_n']:.1f} N, e_K {100 * summary['e_K_final']:.1f} %")
