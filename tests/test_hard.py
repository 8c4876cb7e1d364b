"""The hard tier, RoverSoilDropHard-v0 (rover_soil_env.envs.hard, .rover_soil_drop_hard): its
checkers, the actuator's delay, lag and budget against closed forms, the per-rover physics of a
batch, the noise, and that an ideal variant without noise is RoverSoilDrop-v0."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rover_soil_env  # noqa: F401
from rover_soil_env.dynamics import RoverParameters
from rover_soil_env.envs import RoverBatch
from rover_soil_env.envs.config import EnvConfig
from rover_soil_env.envs.hard import Actuator, HardRanges, RoverVariant, SensorNoise, sample_variants
from rover_soil_env.envs.spec import ENV_ID, HARD_ENV_ID


def test_the_hard_env_passes_the_checkers_and_is_seeded():
    env = gym.make(HARD_ENV_ID)
    check_env(env.unwrapped)
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3.check_env(gym.make(HARD_ENV_ID), warn=True)
    runs = []
    for _ in range(2):
        e = gym.make(HARD_ENV_ID)
        obs, info = e.reset(seed=5)
        seq = [obs]
        for t in range(60):
            obs, *_ = e.step(np.array([math.sin(t / 5)], dtype=np.float32))
            seq.append(obs)
        runs.append((np.array(seq), info))
    assert np.array_equal(runs[0][0], runs[1][0])  # the same seed, the same machine: the same episode
    r = HardRanges()
    info = runs[0][1]
    for key, (lo, hi) in (
        ("rover_m_s", r.body_mass_range),
        ("rover_damping_ratio", r.damping_ratio_range),
        ("gravity", r.gravity_range),
        ("actuator_lag", r.actuator_lag_range),
        ("energy_budget", r.energy_budget_range),
        ("soil_n", r.n_range),
        ("soil_k2", r.k2_range),
    ):
        assert lo <= info[key] <= hi, key


def test_variants_cover_their_ranges_and_are_valid_rovers():
    ranges = HardRanges()
    vs = sample_variants(np.random.default_rng(0), 400, ranges, RoverParameters())
    zeta = np.array([v.damping_ratio for v in vs])
    delay = np.array([v.delay for v in vs])
    freq = np.array([math.sqrt(v.rover.k_s / v.rover.m_s) / (2 * math.pi) for v in vs])
    assert set(delay.tolist()) == {0, 1, 2}
    assert zeta.min() < 0.02 and zeta.max() > 0.48
    assert freq.min() >= 2.0 - 1e-9 and freq.max() <= 4.0 + 1e-9
    for v in vs:
        # independent: c_s = 2 zeta sqrt(k_s m_s) by definition; the wheel is the default rover's
        assert v.rover.c_s == pytest.approx(2 * v.damping_ratio * math.sqrt(v.rover.k_s * v.rover.m_s))
        assert v.rover.radius == RoverParameters().radius and v.rover.width == RoverParameters().width


def test_actuator_delay_lag_and_budget_against_closed_forms():
    dt, tau = 0.02, 0.03
    variants = [
        RoverVariant(RoverParameters(), 0.3, 0.0, 2, math.inf),  # delay 2, no lag
        RoverVariant(RoverParameters(), 0.3, tau, 0, math.inf),  # lag, no delay
        RoverVariant(RoverParameters(), 0.3, 0.0, 0, 5.0),  # a 5 J budget
    ]
    act = Actuator(3, dt)
    act.reset([0, 1, 2], variants)
    commands = np.array([0.1, 0.5, -0.3, 0.7, 0.2])
    alpha = 1 - math.exp(-dt / tau)
    work = np.zeros(3)
    for k, c in enumerate(commands):
        work[2] = 2.0 * k  # the work done before the period [J]
        out = act.applied(np.full(3, c), np.ones(3, dtype=bool), work)
        # independent: the command of two periods ago (0 before the first)
        assert out[0] == (commands[k - 2] if k >= 2 else 0.0)
        # independent: the first-order step response of a constant command: 1 - (1 - alpha)^(k+1)
        if k == 0:
            assert out[1] == pytest.approx(c * alpha)
        # independent: the budget is spent once the work reaches 5 J (at k = 3: 6 J >= 5 J)
        assert out[2] == (c if 2.0 * k < 5.0 else 0.0)
    constant = Actuator(1, dt)
    constant.reset([0], [variants[1]])
    outs = [constant.applied(np.ones(1), np.ones(1, dtype=bool), np.zeros(1))[0] for _ in range(6)]
    assert outs == pytest.approx([1 - (1 - alpha) ** (k + 1) for k in range(6)], rel=1e-12)


def test_an_ideal_variant_without_noise_is_the_default_env():
    """The hard tier's layers (per-rover constants, actuator, noise) on the default rover with an ideal
    actuator and no noise give RoverSoilDrop-v0's episode (the same machine: the same bits)."""
    cfg = EnvConfig()
    ideal = RoverVariant(cfg.rover, cfg.damping_ratio, 0.0, 0, math.inf)
    quiet = SensorNoise(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    hard = gym.make(HARD_ENV_ID, noise=quiet).unwrapped
    plain = gym.make(ENV_ID).unwrapped
    soil = {"n": 0.8, "k1": 2.0e3, "k2": 1.0e6}
    o1, _ = hard.reset(seed=0, options={"soil": soil, "drop_height": 0.3, "variant": ideal})
    o2, _ = plain.reset(seed=0, options={"soil": soil, "drop_height": 0.3})
    assert np.array_equal(o1, o2)
    for t in range(250):
        a = np.array([0.8 * math.sin(t / 4)], dtype=np.float32)
        o1, r1, d1, _, i1 = hard.step(a)
        o2, r2, d2, _, i2 = plain.step(a)
        assert np.array_equal(o1, o2) and r1 == r2 and d1 == d2, t
        assert i1["actuator_work"] == i2["actuator_work"]
        if d1:
            break


def test_a_batch_of_different_rovers_steps_each_as_its_own_config():
    variants = sample_variants(np.random.default_rng(3), 3, HardRanges(), RoverParameters())
    cfg = EnvConfig()
    batch = RoverBatch(cfg, 3, num_threads=1)
    n, k1, k2, h = np.full(3, 0.9), np.full(3, 3e3), np.full(3, 2e6), np.array([0.1, 0.25, 0.4])
    ideal = [RoverVariant(v.rover, v.damping_ratio) for v in variants]
    batch.reset(np.arange(3), n, k1, k2, h, ideal)
    actions = np.linspace(-0.5, 0.5, 3)
    for _ in range(40):
        batch.step(actions, np.ones(3, dtype=bool))
    for i, v in enumerate(ideal):
        own = RoverBatch(
            EnvConfig(
                rover=v.rover.with_(gravity=3.71),
                gravity=v.rover.gravity,
                damping_ratio=v.damping_ratio,
                force_limit=v.rover.force_limit,
            ),
            1,
            num_threads=1,
        )
        own.reset(np.zeros(1, dtype=np.int64), n[i : i + 1], k1[i : i + 1], k2[i : i + 1], h[i : i + 1])
        for _ in range(40):
            own.step(actions[i : i + 1], np.ones(1, dtype=bool))
        # independent: the same rover as the only rover of its own configuration; round-off only
        assert batch.y[i] == pytest.approx(own.y[0], rel=1e-12, abs=1e-15)
        assert batch.obs[i] == pytest.approx(own.obs[0], rel=1e-12, abs=1e-15)


def test_noise_has_its_stated_sds_and_leaves_the_command_alone():
    noise = SensorNoise()
    lo, hi = np.full(7, -1e9), np.full(7, 1e9)
    obs = np.zeros((20000, 7))
    out = noise.apply(obs, np.random.default_rng(0), lo, hi)
    sd = out.std(axis=0)
    # independent: the SDs as stated, within the sampling error of 20,000 draws (about 1 %)
    assert sd[:5] == pytest.approx([1e-4, 7e-3, 1e-3, 5.9e-3, 2e-3], rel=0.03)
    assert out[:, 5].mean() == pytest.approx(0.01, abs=0.003) and np.all(out[:, 6] == 0.0)


def test_bad_hard_tier_arguments_name_the_parameter():
    with pytest.raises(ValueError, match=r"damping_ratio_range must satisfy 0 <= low <= high <= 1"):
        HardRanges(damping_ratio_range=(0.0, 2.0))
    with pytest.raises(ValueError, match=r"delay_range must be integers"):
        HardRanges(delay_range=(0, 1.5))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"body_mass_range\[0\] must be finite"):
        HardRanges(body_mass_range=(float("nan"), 40.0))
    with pytest.raises(ValueError, match=r"wheel_depth noise SD must be >= 0"):
        SensorNoise(wheel_depth=-1.0)
    with pytest.raises(ValueError, match=r"draws \['damping_ratio'\] per episode"):
        gym.make(HARD_ENV_ID, damping_ratio=0.3)
    env = gym.make(HARD_ENV_ID)
    with pytest.raises(ValueError, match=r"unknown reset option"):
        env.reset(options={"rover": 1})
    with pytest.raises(ValueError, match="action must be finite"):
        env.reset(seed=0)
        env.step(np.array([np.nan], dtype=np.float32))


def test_hard_scenario_sets_round_trip_through_labels(tmp_path):
    from agents.control.scenarios import repeat, row, scenario_set, take
    from agents.evaluation.labels import Labels, load_labels, save_labels, scenario_recipe
    from rover_soil_env.envs.hard import VARIANT_FIELDS

    a = scenario_set(5, 11, tier=HARD_ENV_ID)
    b = scenario_set(5, 11, tier=HARD_ENV_ID)
    assert a.variant is not None and a.variant.shape == (5, len(VARIANT_FIELDS))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))  # the same recipe: the same set, here
    assert scenario_set(5, 11).variant is None  # RoverSoilDrop-v0's sets have none
    assert take(a, np.array([3, 1])).variant.tolist() == a.variant[[3, 1]].tolist()
    assert repeat(a, np.array([0, 2, 0, 1, 0])).variant.shape == (3, len(VARIANT_FIELDS))
    assert np.array_equal(row(a, 2).variant, a.variant[2])
    recipe = scenario_recipe(5, 11, tier=HARD_ENV_ID)
    results = [
        {
            "success": False,
            "buried": False,
            "ret": -1.0,
            "task_return": -1.0,
            "task_cost": 5.0,
            "steps": 250,
            "time": 5.0,
            "energy": 0.0,
            "clearance_shortfall": 0.01,
            "cm_shortfall": 0.0,
        }
        for _ in range(5)
    ]
    labels = Labels(recipe, a, np.zeros((5, 250), dtype=np.float32), results, {}, {})
    save_labels(labels, tmp_path, "hard")
    back = load_labels(tmp_path, "hard")
    assert back is not None and back.matches(recipe, a, {})
    assert back.mismatch(recipe, scenario_set(5, 11), {}) is not None  # a set without variants is another set
    other = a._replace(variant=a.variant * (1 + 1e-6))
    assert "variant" in (back.mismatch(recipe, other, {}) or "")


def test_play_on_hard_scenarios_uses_each_variant_and_its_noise():
    from agents.control.rollout import open_loop, play
    from agents.control.scenarios import scenario_set, take

    scen = scenario_set(6, 4, tier=HARD_ENV_ID)
    cfg = EnvConfig()
    plans = np.tile(np.sin(np.arange(250) / 6.0), (6, 1)).astype(np.float32)
    whole = play(cfg, scen, open_loop(plans)).outcome
    for i in range(6):  # each scenario alone: the same episode (its own rover and actuator)
        one = play(cfg, take(scen, np.array([i])), open_loop(plans[i : i + 1])).outcome
        assert one.ret[0] == pytest.approx(whole.ret[0 + i], rel=1e-12, abs=1e-12)
    undamped = play(cfg, scen, open_loop(np.zeros((6, 1))), damping_ratio=0.0).outcome
    damped = play(cfg, scen, open_loop(np.zeros((6, 1)))).outcome
    assert not np.array_equal(undamped.ret, damped.ret)  # the reference's damping is overridden
    seen = []

    def watch(t, obs, live):
        seen.append(obs.copy())
        return np.zeros(6)

    play(cfg, scen, watch, max_steps=3, noise=SensorNoise(), noise_seed=1)
    play(cfg, scen, watch, max_steps=3)
    noisy, clean = np.array(seen[:3]), np.array(seen[3:])
    assert not np.array_equal(noisy[:, :, :5], clean[:, :, :5]) and np.array_equal(noisy[:, :, 6], clean[:, :, 6])


def test_evaluate_on_the_hard_tier_writes_its_scores(tmp_path, capsys):
    import csv

    from agents.evaluation.evaluate import main

    out = tmp_path / "hard"
    code = main(
        ["--env", HARD_ENV_ID, "--controllers", "passive", "pump", "oracle", "--no-progress", "--out", str(out)]
    )
    assert code == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert {r["suspension"] for r in rows} == {"hard"}
    for r in rows:
        for name in ("swc", "swe", "swt"):
            lo, x, hi = (float(r[f"{name}{s}"]) for s in ("_lo", "", "_hi"))
            assert 0.0 <= lo <= x <= hi <= 1.0
    assert "shipped plans" in (out / "results.md").read_text()
    with pytest.raises(SystemExit):
        main(["--env", HARD_ENV_ID, "--suspension", "damped", "--out", str(tmp_path / "x")])
    assert "has the one setting hard" in capsys.readouterr().err
