"""Many cells at once: ``cdsim.VecEnv`` (Gymnasium's vector API) and ``cdsim.SimBatch``. Each
environment of a batch equals a single one with the same seed, bit for bit, whatever the batch's
size and thread count; autoreset is Gymnasium's NEXT_STEP; bad input is refused by name."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cdsim
import cdsim.gym
from conftest import scenario

SHORT = {"task.duration": 0.6, "task.hold": 0.1, "task.insertion_time": 0.4}


def single_run(action, seed, actions, i):
    """Environment ``i`` of a vector env as a single env would run it: reset with ``seed + i``,
    then the same actions, reset again (autoreset's NEXT_STEP) the step after an episode ends."""
    env = cdsim.gym.PegInHoleEnv(scenario("hole_z"), action=action, overrides=SHORT)
    obs, _ = env.reset(seed=seed + i)
    rows, again = [(obs, 0.0, False, False)], False
    for a in actions:
        if again:
            obs, _ = env.reset()
            rows.append((obs, 0.0, False, False))
            again = False
            continue
        obs, r, term, trunc, _ = env.step(a[i])
        rows.append((obs, r, term, trunc))
        again = term or trunc
    env.close()
    return rows


@pytest.mark.parametrize("action,threads", [("impedance", 1), ("impedance", 2), ("joint", 2)])
def test_each_environment_equals_a_single_one_bit_for_bit(action, threads):
    n, seed = 3, 40
    envs = cdsim.VecEnv(n, scenario("hole_z"), action=action, overrides=SHORT, threads=threads)
    assert envs.threads == threads
    rng = np.random.default_rng(7)
    # Long enough for every environment's episode to end (at 0.6 s) and start again.
    actions = rng.uniform(-1, 1, size=(75, n, envs.single_action_space.shape[0]))
    obs, _ = envs.reset(seed=seed)
    batch = [[(obs[i], 0.0, False, False)] for i in range(n)]
    ended = 0
    for a in actions:
        obs, r, term, trunc, _ = envs.step(a)
        ended += int(np.sum(term | trunc))
        for i in range(n):
            batch[i].append((obs[i], r[i], term[i], trunc[i]))
    envs.close()
    assert ended >= n, "every environment's episode ended and autoreset ran"
    for i in range(n):
        alone = single_run(action, seed, actions, i)
        assert len(alone) == len(batch[i])
        for k, (x, y) in enumerate(zip(alone, batch[i])):
            assert np.array_equal(x[0], y[0]), f"env {i}, step {k}: observation"
            assert x[1:] == tuple(v.item() if hasattr(v, "item") else v for v in y[1:]), f"env {i}, step {k}"


def test_a_sub_environment_passes_gymnasium_s_checker_and_the_spaces_batch():
    envs = cdsim.VecEnv(2, scenario("hole_z"), overrides=SHORT)
    one = cdsim.gym.PegInHoleEnv(scenario("hole_z"), overrides=SHORT)
    # A sub-environment is the same native core as this single env, a batch of one.
    check_env(one, skip_render_check=True)
    assert envs.single_observation_space == one.observation_space
    assert envs.single_action_space == one.action_space
    assert envs.observation_space.shape == (2, *one.observation_space.shape)
    obs, info = envs.reset(seed=1)
    assert obs.dtype == np.float32 and envs.observation_space.contains(obs)
    assert info["_depth"].all() and info["hole_position_error"].shape == (2, 2)
    obs, r, term, trunc, info = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs) and r.dtype == np.float64
    assert term.dtype == bool and trunc.dtype == bool
    envs.close()


def test_autoreset_is_next_step_and_the_episode_s_metrics_come_with_its_end():
    envs = cdsim.VecEnv(2, scenario("hole_z"), overrides={**SHORT, "task.duration": 0.05})
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    envs.reset(seed=3)
    a = np.zeros((2, 6))
    for _ in range(5):
        obs, r, term, trunc, info = envs.step(a)
    assert trunc.all() and not term.any()
    assert info["_metrics"].all() and set(info["metrics"]) >= {"success", "_success"}
    obs, r, term, trunc, info = envs.step(a)
    # The step after the end resets: reward 0, neither flag, the start's time and a new draw.
    assert (r == 0).all() and not (term | trunc).any()
    assert (info["t"] == 0).all() and info["_hole_position_error"].all()
    envs.close()


def test_make_vec_finds_the_vector_entry_point():
    envs = gym.make_vec("cdsim/PegInHole-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        scenario=scenario("hole_z"), overrides=SHORT)
    assert isinstance(envs.unwrapped, cdsim.gym.PegInHoleVecEnv) and envs.num_envs == 2
    envs.close()


def test_bad_batches_and_actions_are_refused_by_name():
    with pytest.raises(cdsim.ScenarioError, match="num_envs=0"):
        cdsim.VecEnv(0, scenario("hole_z"))
    with pytest.raises(cdsim.ScenarioError, match="threads = 0"):
        cdsim.VecEnv(2, scenario("hole_z"), threads=0)
    with pytest.raises(cdsim.ScenarioError, match="action=\"torque\": 'impedance' or 'joint'"):
        cdsim.VecEnv(2, scenario("hole_z"), action="torque")
    with pytest.raises(cdsim.ScenarioError, match="max_step=-1"):
        cdsim.VecEnv(2, scenario("hole_z"), max_step=-1.0)
    envs = cdsim.VecEnv(2, scenario("hole_z"), overrides=SHORT)
    with pytest.raises(cdsim.StateError, match="reset"):
        envs.step(np.zeros((2, 6)))
    envs.reset(seed=0)
    with pytest.raises(cdsim.CommandError, match="shape"):
        envs.step(np.zeros((3, 6)))
    bad = np.zeros((2, 6))
    bad[1, 4] = np.nan
    with pytest.raises(cdsim.CommandError, match=r"env 1: action\[4\]"):
        envs.step(bad)
    envs.close()


def test_a_sim_batch_run_equals_a_single_sim_bit_for_bit():
    frictions = [0.2, 0.5, 0.9]
    path = scenario("hole_z")
    with cdsim.SimBatch(path, 3, overrides=SHORT, threads=2) as batch:
        obs = batch.reset(overrides=[{"physics.friction": f} for f in frictions])
        assert obs["q"].shape == (3, 14) and obs["T_world_tool"].shape == (3, 4, 4)
        start = np.array(obs["q"])
        k = np.linspace(200.0, 400.0, 3)[:, None].repeat(14, 1)
        rows = [obs["T_world_tool"].copy()]
        for _ in range(50):
            obs = batch.step({"q_cmd": start, "k_joint": k})
            rows.append(obs["T_world_tool"].copy())
        assert not obs["done"].any()
    for i, f in enumerate(frictions):
        with cdsim.Sim(path, overrides={**SHORT, "physics.friction": f}) as sim:
            o = sim.reset()
            assert np.array_equal(o["T_world_tool"], rows[0][i])
            for t in range(50):
                o = sim.step({"q_cmd": start[i], "k_joint": k[i]})
                assert np.array_equal(o["T_world_tool"], rows[t + 1][i]), f"run {i}, tick {t}"


def test_a_sim_batch_refuses_a_bad_command_naming_the_run():
    with cdsim.SimBatch(scenario("hole_z"), 2, overrides=SHORT) as batch:
        obs = batch.reset()
        k = np.full((2, 14), 300.0)
        k[1, 3] = -1.0
        with pytest.raises(cdsim.CommandError, match="run 1"):
            batch.step({"q_cmd": obs["q"], "k_joint": k})
        with pytest.raises(cdsim.CommandError, match=r"shape \(1, 14\)"):
            batch.step({"q_cmd": obs["q"][:1], "k_joint": k[:1]})
