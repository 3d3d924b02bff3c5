"""The speed table's lockstep bound and paired speed-up (benches/speed_table.py) on inputs whose
answer is known in closed form."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def speed_table():
    spec = importlib.util.spec_from_file_location("speed_table", ROOT / "benches" / "speed_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_equal_steps_scale_with_the_environments():
    bound = speed_table().lockstep_bound
    assert bound([4e-4] * 10, 2) == pytest.approx(2.0)
    assert bound([4e-4] * 10, 8) == pytest.approx(8.0)


def test_unequal_steps_wait_for_the_slowest():
    # Steps of 1 or 3 ms, equally often: a pair's slower step is 3 ms three times in four, so
    # E[max] = 2.5 ms against a mean of 2 ms, and two environments give 2 · 2 / 2.5 = 1.6×.
    bound = speed_table().lockstep_bound
    assert bound([1e-3, 3e-3] * 50, 2) == pytest.approx(1.6, abs=0.01)
    # Three of them: E[max] = 3 − 2 / 8 = 2.75 ms, 3 · 2 / 2.75 = 2.18×.
    assert bound([1e-3, 3e-3] * 50, 3) == pytest.approx(6 / 2.75, abs=0.01)


def test_the_speed_up_pairs_each_round_with_its_own_single_environment():
    speedup = speed_table().paired_speedup
    # Two environments give 1.8× one in every round; the VM runs at half speed in some rounds.
    one = [1000, 1000, 1000, 500, 500]
    assert speedup([1800, 1800, 1800, 900, 900], one) == pytest.approx(1.8)
    # The slowdown comes one round earlier for the pair than for the single environment (a
    # round measures the counts one after another): the ratio of the medians reads 900 / 1000 =
    # 0.9×, the rounds' own ratios 1.8, 1.8, 0.9, 1.8, 1.8.
    two = [1800, 1800, 900, 900, 900]
    assert sorted(two)[2] / sorted(one)[2] == pytest.approx(0.9)
    assert speedup(two, one) == pytest.approx(1.8)
