"""The paper's controller with one gain changed, from Python: the same scenario twice, the
second with the null-space gain k_ps halved through an override, and a Python loop of
PaperController.tick + Sim.step beside cdsim.run (the same numbers: the same code underneath).
Usage: python paper_gain.py [SCENARIO]"""

import sys

import cdsim

scenario = sys.argv[1] if len(sys.argv) > 1 else "assets/scenarios/hole_z.toml"
short = {"task.duration": 2.0, "task.hold": 0.3, "task.insertion_time": 1.5}

for k_ps in (2.0, 1.0):
    s = cdsim.run(scenario, overrides={**short, "controller.k_ps": k_ps})
    print(f"k_ps = {k_ps}: e_K {100 * s['e_K_initial']:.1f} % → {100 * s['e_K_final']:.1f} %, "
          f"success {s['success']}")

# The same run as a Python loop: tick the paper's controller, step the cell.
with cdsim.Sim(scenario, overrides=short) as sim:
    controller = cdsim.PaperController(scenario, overrides=short)
    obs = sim.reset()
    while not obs["done"]:
        obs = sim.step(controller.tick(obs))
    looped = sim.summary()
print(f"python loop: e_K_final {100 * looped['e_K_final']:.4f} % (cdsim.run with k_ps = 2: same)")
