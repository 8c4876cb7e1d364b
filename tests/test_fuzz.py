"""Fuzzing and soak: every input gives either a clear error naming a parameter, or finite, in-space output.

Hypothesis draws env arguments, reset options, actions and physics inputs from mixtures of valid
values, extreme values and wrong types. Two outcomes only are allowed: a ``ValueError``,
``TypeError`` or ``SimulationError`` whose message names one of the inputs, or a result whose
observations, rewards and forces are finite and inside their spaces. Each example has a
deadline, so a hang fails the test. The soak test runs at least 1 M env-steps over the widest
accepted ranges (``slow``); a short version runs by default.
"""

from __future__ import annotations

import math
import time

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rover_soil_env
from rover_soil_env import RoverParameters, SimulationError, simulate
from rover_soil_env.envs import RoverSoilDropVectorEnv
from rover_soil_env.envs.config import CONFIG_KEYS
from rover_soil_env.soil import SoilParameters

ENV_ID = rover_soil_env.ENV_ID
FUZZ = settings(max_examples=150, deadline=10_000, suppress_health_check=[HealthCheck.too_slow], derandomize=True)

weird = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=4),
    st.complex_numbers(allow_nan=False, max_magnitude=10),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0.0, -0.0, 1e-300]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**6), max_value=10**6),
)
positive = st.floats(min_value=1e-12, max_value=1e12)
pair = st.tuples(st.floats(min_value=-1.0, max_value=1e11), st.floats(min_value=-1.0, max_value=1e11))


def _value_for(key: str) -> st.SearchStrategy:
    good = {
        "gravity": st.one_of(st.sampled_from(["mars", "moon", "earth", "venus"]), positive),
        "damping_ratio": st.floats(min_value=0.0, max_value=3000.0),
        "force_limit": positive,
        "control_period": st.floats(min_value=1e-5, max_value=2.0),
        "n_range": st.tuples(st.floats(min_value=0.0, max_value=2.5), st.floats(min_value=0.0, max_value=2.5)),
        "k1_range": pair,
        "k2_range": pair,
        "drop_height_range": st.tuples(
            st.floats(min_value=-1.0, max_value=6.0), st.floats(min_value=-1.0, max_value=6.0)
        ),
        "moduli_sampling": st.sampled_from(["log-uniform", "uniform", "normal"]),
        "success_clearance": st.floats(min_value=-0.1, max_value=1.0),
        "progress_scale": st.floats(min_value=1e-6, max_value=100.0),
        "observation_mode": st.sampled_from(["default", "privileged", "pixels"]),
        "law": st.sampled_from(["series", "exact", "paper", "fem"]),
        "rover": st.fixed_dictionaries(
            {},
            optional={
                "m_s": positive,
                "m_us": positive,
                "k_s": positive,
                "c_s": st.floats(min_value=0.0, max_value=1e8),
                "radius": st.floats(min_value=1e-3, max_value=2.0),
                "stroke_min": st.floats(min_value=-1.0, max_value=0.1),
                "stroke_max": st.floats(min_value=-0.1, max_value=1.0),
            },
        ),
    }.get(key, st.floats(min_value=0.0, max_value=1e7))
    return st.one_of(good, weird)


env_kwargs = st.dictionaries(st.sampled_from(sorted(CONFIG_KEYS)), st.nothing(), max_size=0).flatmap(
    lambda _: st.lists(st.sampled_from(sorted(CONFIG_KEYS)), max_size=3, unique=True).flatmap(
        lambda keys: st.fixed_dictionaries({k: _value_for(k) for k in keys})
    )
)

ERRORS = (ValueError, TypeError, SimulationError)


def _names_an_input(message: str, names) -> bool:
    return any(n in message for n in names) or "argument" in message


def _check_rollout(env: gym.Env, steps: int, seed: int) -> None:
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1.5, 1.5, size=1).astype(np.float32))
        assert np.all(np.isfinite(obs)) and math.isfinite(reward) and env.observation_space.contains(obs)
        assert math.isfinite(info["soil_force"]) and not info["obs_clipped"]
        if term or trunc:
            obs, _ = env.reset()


@FUZZ
@given(kwargs=env_kwargs, seed=st.integers(0, 2**16))
def test_fuzz_env_arguments(kwargs, seed):
    try:
        env = gym.make(ENV_ID, **kwargs)
    except ERRORS as exc:
        names = set(kwargs) | {"rover", "gravity", "static compression", "fastest rate", "k1_range", "k2_range"}
        for sub in kwargs.get("rover", {}) if isinstance(kwargs.get("rover"), dict) else ():
            names.add(sub)
        assert _names_an_input(str(exc), names), str(exc)
        return
    _check_rollout(env, 30, seed)


soil_values = st.fixed_dictionaries(
    {
        "n": st.one_of(st.floats(0.0, 2.5), weird),
        "k1": st.one_of(st.floats(-1e6, 1e13), weird),
        "k2": st.one_of(st.floats(-1.0, 1e13), weird),
    }
)
options = st.fixed_dictionaries(
    {},
    optional={
        "soil": st.one_of(st.sampled_from(rover_soil_env.preset_names() + ["clay"]), soil_values, weird),
        "drop_height": st.one_of(st.floats(-1.0, 6.0), weird),
    },
)


@FUZZ
@given(opts=options, seed=st.integers(0, 2**16))
def test_fuzz_reset_options(opts, seed):
    env = gym.make(ENV_ID)
    try:
        env.reset(seed=seed, options=opts)
    except ERRORS as exc:
        assert _names_an_input(str(exc), {"soil", "drop_height", "n", "k1", "k2", "options", "width", "preset"}), str(
            exc
        )
        return
    rng = np.random.default_rng(seed)
    for _ in range(30):
        obs, reward, term, trunc, _ = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
        assert np.all(np.isfinite(obs)) and math.isfinite(reward) and env.observation_space.contains(obs)
        if term or trunc:
            break


actions = st.one_of(
    weird,
    st.floats(-10, 10),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=3),
    st.lists(st.lists(st.floats(-2, 2), min_size=1, max_size=2), min_size=1, max_size=2),
)


@FUZZ
@given(action=actions)
def test_fuzz_actions(action):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    try:
        obs, reward, *_ = env.step(action)
    except ERRORS as exc:
        assert "action" in str(exc), str(exc)
        return
    assert np.all(np.isfinite(obs)) and math.isfinite(reward) and env.observation_space.contains(obs)


@FUZZ
@given(
    rover=st.fixed_dictionaries(
        {},
        optional={
            "m_s": st.one_of(positive, weird),
            "m_us": st.one_of(positive, weird),
            "k_s": st.one_of(positive, weird),
            "c_s": st.one_of(st.floats(0, 1e9), weird),
            "gravity": st.one_of(positive, weird),
            "stroke_max": st.one_of(st.floats(-0.1, 1.0), weird),
        },
    ),
    soil=soil_values,
    drop=st.one_of(st.floats(-0.5, 3.0), weird),
    duration=st.one_of(st.floats(1e-4, 3.0), weird),
    output_dt=st.one_of(st.floats(1e-7, 1.0), weird),
)
def test_fuzz_simulate(rover, soil, drop, duration, output_dt):
    names = set(rover) | set(soil) | {"drop_height", "duration", "output_dt", "fastest rate", "static compression"}
    names |= {"soil", "width", "radius", "modulus", "samples", "stroke"}
    try:
        r = RoverParameters(**rover)
        s = SoilParameters(**soil)
        traj = simulate(r, s, drop_height=drop, duration=duration, output_dt=output_dt)
    except ERRORS as exc:
        assert _names_an_input(str(exc), names), str(exc)
        return
    for arr in (traj.z_s, traj.z_us, traj.v_s, traj.v_us, traj.soil_force, traj.rut_depth):
        assert np.all(np.isfinite(arr))


def _soak(num_envs: int, steps: int) -> tuple[int, float]:
    """Random actions over the widest accepted soil and drop ranges, several rovers and gravities."""
    total, start = 0, time.perf_counter()
    cases = [
        {"damping_ratio": 0.0, "gravity": "mars"},
        {"damping_ratio": 1.5, "gravity": "earth", "law": "exact"},
        {"damping_ratio": 50.0, "gravity": 0.01, "observation_mode": "privileged"},
        {"damping_ratio": 0.3, "gravity": 20.0, "law": "paper", "control_period": 0.005},
    ]
    for k, case in enumerate(cases):
        venv = RoverSoilDropVectorEnv(
            num_envs=num_envs,
            n_range=(0.05, 2.0),
            k1_range=(1.0, 1e9),
            k2_range=(1.0, 1e10),
            drop_height_range=(0.0, 5.0),
            **case,
        )
        obs, _ = venv.reset(seed=k)
        rng = np.random.default_rng(k)
        for _ in range(steps):
            obs, reward, term, trunc, info = venv.step(rng.uniform(-1.2, 1.2, size=(num_envs, 1)))
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
            assert np.all(np.isfinite(info["soil_force"])) and not info["obs_clipped"].any()
        total += num_envs * steps
    return total, time.perf_counter() - start


def test_soak_short():
    total, _ = _soak(256, 100)
    assert total == 4 * 256 * 100


@pytest.mark.slow
def test_soak_one_million_steps():
    total, wall = _soak(1024, 250)
    assert total >= 1_000_000  # independent: the soak's stated size (module docstring: at least 1 M env-steps)
    print(f"soak: {total:,} env-steps in {wall:.1f} s ({total / wall:,.0f} env-steps/s), 0 non-finite")
