"""The evaluation's scenario sets (agents.control.scenarios)."""

import numpy as np
import pytest

import rover_soil_env  # noqa: F401

pytest.importorskip("stable_baselines3")

from agents.control.scenarios import scenario_set


def test_scenario_set_fixed_and_distinct_from_training(env):
    a = scenario_set(5, 2024)
    b = scenario_set(5, 2024)
    c = scenario_set(5, 2025)
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and not any(
        np.array_equal(x, y) for x, y in zip(a[:4], c[:4])
    )
    _, info = env.reset(seed=2024)
    assert info["soil_k2"] != a.k2[0]
