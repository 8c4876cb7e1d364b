"""The controller interface (agents.control.controllers, made by name)."""

import numpy as np
import pytest

import rover_soil_env  # noqa: F401

pytest.importorskip("stable_baselines3")

from agents.control.controllers import CLASSICAL, Controller
from agents.training.policies import make_controller


def test_controller_interface(env):
    for name in CLASSICAL:
        ctl = make_controller(name)
        assert isinstance(ctl, Controller)
        obs, _ = env.reset(seed=0)
        ctl.reset(env.unwrapped.config)
        for _ in range(60):
            a = ctl.act(obs)
            assert a.shape == (1,) and a.dtype == np.float32 and -1 <= a[0] <= 1  # independent: the action space
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break
    assert make_controller("passive-undamped").env_overrides == {"damping_ratio": 0.0}
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid")
    with pytest.raises(ValueError, match="bad parameters"):
        make_controller("pump", {"pump": {"gain": 3}})
    with pytest.raises(ValueError, match="no trained model"):
        make_controller("ppo:/nonexistent")
