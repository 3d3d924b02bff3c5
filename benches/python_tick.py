"""The cost of Python in the loop (a benchmark script, not a test): the same run of hole_z,
once as `cdsim.run` (the Rust loop) and once as a Python loop of `PaperController.tick` +
`Sim.step`, on both plants; the overhead per tick is the difference over the ticks. Then the
Gymnasium environment's steps per second at its 10 ms control period, both action spaces.
Best of `--repeat` runs each. Usage: python benches/python_tick.py [--repeat N]"""

import argparse
import time

import numpy as np

import cdsim

P = "assets/scenarios/hole_z.toml"


def best(f, repeat):
    return min(f() for _ in range(repeat))


def rust(plant):
    t = time.perf_counter()
    cdsim.run(P, plant=plant)
    return time.perf_counter() - t


def python(plant):
    with cdsim.Sim(P, plant=plant) as sim:
        controller = cdsim.PaperController(P)
        obs = sim.reset()
        t = time.perf_counter()
        while not obs["done"]:
            obs = sim.step(controller.tick(obs))
        return time.perf_counter() - t


def env_steps(action, repeat):
    import gymnasium as gym

    import cdsim.gym  # noqa: F401

    def once():
        env = gym.make("cdsim/PegInHole-v0", scenario=P, action=action)
        env.reset(seed=0)
        env.action_space.seed(0)
        n, t = 0, time.perf_counter()
        while True:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            n += 1
            if terminated or truncated:
                break
        return -n / (time.perf_counter() - t)

    return -best(once, repeat)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    ticks = cdsim.Sim(P).steps
    for plant in ("kinematic", "physics"):
        r, p = best(lambda: rust(plant), a.repeat), best(lambda: python(plant), a.repeat)
        print(f"{plant:9s}: Rust loop {1e6 * r / ticks:7.1f} µs/tick, Python loop {1e6 * p / ticks:7.1f} "
              f"µs/tick, overhead {1e6 * (p - r) / ticks:5.1f} µs/tick")
    for action in ("impedance", "joint"):
        print(f"env {action:9s}: {env_steps(action, a.repeat):6.0f} steps/s (10 ms each, random policy)")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
