"""The speed table's lockstep bound (benches/speed_table.py) on step times whose answer is known
in closed form."""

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
