"""Tuning the classical controllers (agents.training.tune)."""

import pytest

import rover_soil_env  # noqa: F401

pytest.importorskip("stable_baselines3")


def test_pump_beats_passive_on_training_scenarios():
    """The classical controllers do something: more pull-outs than the passive rover.

    Regression value (measured here: pump 80.0 %, passive 23.3 % on 30 training scenarios, seed 1000).
    """
    from agents.training.tune import score

    passive = score("passive", {}, 30, 1000, {})[0]
    pump = score("pump", {"push": 1.0, "pull": 1.0, "margin": 0.01}, 30, 1000, {})[0]
    assert pump > passive + 0.3
