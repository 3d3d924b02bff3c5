"""A seeded random-policy episode of cdsim/PegInHole-v0 (both action spaces).
Usage: python random_episode.py [SCENARIO]"""

import sys

import gymnasium as gym

import cdsim.gym  # noqa: F401  (registers cdsim/PegInHole-v0)

scenario = sys.argv[1] if len(sys.argv) > 1 else "assets/scenarios/hole_z.toml"
for action in ("impedance", "joint"):
    env = gym.make("cdsim/PegInHole-v0", scenario=scenario, action=action,
                   overrides={"task.duration": 1.0, "task.hold": 0.2, "task.insertion_time": 0.7})
    obs, info = env.reset(seed=7)
    env.action_space.seed(7)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        total, steps = total + reward, steps + 1
        if terminated or truncated:
            break
    m = info["metrics"]
    print(f"{action}: {steps} steps, return {total:.3f}, depth {1e3 * info['depth']:.2f} mm, "
          f"peak contact {m['peak_contact_force_n']:.1f} N, {'terminated' if terminated else 'truncated'}")
    env.close()
