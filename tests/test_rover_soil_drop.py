"""RoverSoilDrop-v0 (rover_soil_env.envs.rover_soil_drop): registration, checkers, determinism, bounds, errors,
physics agreement, stepping after the end and strict values."""

import copy
import math
import pickle
import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rover_soil_env
from rover_soil_env.dynamics import RoverParameters, simulate
from rover_soil_env.envs import RoverSoilDropEnv
from rover_soil_env.envs.core import ENV_RTOL
from rover_soil_env.soil import SOIL_PRESETS, SoilParameters, soil_preset

ENV_ID = "RoverSoilDrop-v0"


def test_registration_both_ids_and_idempotent():
    rover_soil_env.register_envs()
    rover_soil_env.register_envs()
    a = gym.make(ENV_ID)
    b = gym.make("rover_soil_env:RoverSoilDrop-v0")
    assert isinstance(a.unwrapped, RoverSoilDropEnv) and isinstance(b.unwrapped, RoverSoilDropEnv)
    # independent: the documented spec (docs/environment.md: truncation after 250 steps = 5 s at 0.02 s)
    assert a.spec.max_episode_steps == 250
    assert a.spec.max_episode_steps * a.unwrapped.config.control_period == pytest.approx(5.0)
    assert "RoverSoilDrop-v0" in a.spec.to_json()


def test_gymnasium_env_checker_no_warnings(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # the checker also opens render_mode="human" (pygame)
    env = gym.make(ENV_ID, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_sb3_env_checker():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(gym.make(ENV_ID), warn=True)
    assert [str(w.message) for w in caught] == []


def _rollout(env, seed, steps, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, info = env.reset(seed=seed)
    out = [obs.copy()]
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
        out.append(np.concatenate([obs, [reward, term, trunc, info["z_us"], info["rut_depth"]]]))
        if term or trunc:
            obs, info = env.reset()
            out.append(obs.copy())
    return out


def test_determinism_same_seed_bit_identical():
    a = _rollout(gym.make(ENV_ID), 123, 300)
    b = _rollout(gym.make(ENV_ID), 123, 300)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    c = _rollout(gym.make(ENV_ID), 124, 300)
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


@pytest.mark.parametrize("clone", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))])
def test_pickle_and_deepcopy_round_trip(env, clone):
    env.reset(seed=5)
    for _ in range(40):
        env.step(np.array([0.5], dtype=np.float32))
    twin = clone(env)
    for k in range(60):
        a = np.array([math.sin(k / 5)], dtype=np.float32)
        o1, r1, t1, tr1, i1 = env.step(a)
        o2, r2, t2, tr2, i2 = twin.step(a)
        assert np.array_equal(o1, o2) and r1 == r2 and (t1, tr1) == (t2, tr2) and i1 == i2


def test_step_outputs_types_and_info_keys(env):
    obs, info = env.reset(seed=0)
    required = {"z_s", "z_us", "v_s", "v_us", "soil_force", "stage", "rut_depth", "pulled_out", "actuator_work"}
    required |= {"soil_n", "soil_k1", "soil_k2", "drop_height"}
    assert required <= set(info)
    obs2, reward, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
    assert type(reward) is float and type(term) is bool and type(trunc) is bool
    assert obs2.dtype == np.float32 and obs2 is not obs
    assert {k for k in info if k.startswith("reward_")} == {
        "reward_success",
        "reward_time",
        "reward_energy",
        "reward_accel",
        "reward_rut",
        "reward_progress",
        "reward_buried",
    }
    # independent: reward is the sum of its terms (default approx rel 1e-6; measured: exact)
    assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
    assert info["stage"] in ("air", "sinkage", "stuck")


def test_fresh_observation_arrays(env):
    o1, _ = env.reset(seed=0)
    o2, *_ = env.step(np.zeros(1, dtype=np.float32))
    o1_copy = o1.copy()
    env.step(np.ones(1, dtype=np.float32))
    assert np.array_equal(o1, o1_copy) and o1 is not o2


def test_default_ranges_cover_every_preset(env):
    """Every literature preset; the measured CMU sand is out of distribution by design (n 1.37, k1 < 0)."""
    from rover_soil_env.soil import MEASURED_PRESETS

    cfg = env.unwrapped.config
    assert set(MEASURED_PRESETS) == {"cmu_sandbox_sand"}
    cmu = soil_preset("cmu_sandbox_sand", cfg.rover.width)
    # regression value (measured here: this project's identify fit gives n = 1.371, k1 = -1.20e5 Pa at b = 0.16 m)
    assert cmu.n > cfg.n_range[1] and cmu.k1 < cfg.k1_range[0]
    for name in sorted(set(SOIL_PRESETS) - set(MEASURED_PRESETS)):
        s = soil_preset(name, cfg.rover.width)
        # independent: the published literature preset values (docs/physics.md, presets table)
        assert cfg.n_range[0] <= s.n <= cfg.n_range[1], name
        assert cfg.k1_range[0] <= s.k1 <= cfg.k1_range[1], name
        assert cfg.k2_range[0] <= s.k2 <= cfg.k2_range[1], name
    assert cfg.drop_height_range == (0.05, 0.5)  # independent: the documented spec (docs/environment.md)


def test_bounds_and_finiteness_at_the_extremes(env):
    """200 episodes at the corners of the ranges with bang-bang actions stay inside the space."""
    cfg = env.unwrapped.config
    rng = np.random.default_rng(0)
    corners = []
    for n in cfg.n_range:
        for k1 in cfg.k1_range:
            for k2 in cfg.k2_range:
                corners.append(SoilParameters(n=n, k1=k1, k2=k2))
    clipped = 0
    for ep in range(200):
        soil = corners[ep % len(corners)]
        h = cfg.drop_height_range[1] if ep % 2 == 0 else cfg.drop_height_range[0]
        obs, info = env.reset(seed=ep, options={"soil": soil, "drop_height": h})
        period = int(rng.integers(2, 12))
        for k in range(250):
            a = np.array([1.0 if (k // period) % 2 == 0 else -1.0], dtype=np.float32)
            obs, reward, term, trunc, info = env.step(a)
            assert env.observation_space.contains(obs)  # independent: the declared spec bounds
            assert np.all(np.isfinite(obs)) and math.isfinite(reward)
            clipped += info["obs_clipped"]
            if term or trunc:
                break
    # regression value (measured here: 0 clipped; the continuous components keep >= 43 % of their range as margin)
    assert clipped == 0  # the declared bounds are never reached in these extreme runs


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"damping_ratio": -0.1}, "damping_ratio"),
        ({"force_limit": 0.0}, "force_limit"),
        ({"control_period": 0.0}, "control_period"),
        ({"n_range": (0.0, 1.0)}, "n_range"),
        ({"n_range": (1.2, 0.8)}, "n_range"),
        ({"n_range": 0.5}, "n_range"),
        ({"k1_range": (-1.0, 10.0)}, "k1_range"),
        ({"k2_range": (0.0, 1e6)}, "log-uniform"),
        ({"drop_height_range": (0.1, 9.0)}, "drop_height_range"),
        ({"moduli_sampling": "normal"}, "moduli_sampling"),
        ({"observation_mode": "pixels"}, "observation_mode"),
        ({"law": "fem"}, "law"),
        ({"gravity": "venus"}, "gravity"),
        ({"reward_time": -1.0}, "reward_time"),
        ({"reward_rut": float("inf")}, "reward_rut"),
        ({"shaping_gamma": 1.01}, "shaping_gamma"),
        ({"shaping_gamma": -0.1}, "shaping_gamma"),
        ({"success_clearance": float("nan")}, "success_clearance"),
        ({"rover": {"m_s": -3.0}}, "m_s"),
        ({"rover": {"mass": 3.0}}, "rover"),
        ({"wheel_radius": 0.1}, "unknown RoverSoilDrop-v0 argument"),
    ],
)
def test_invalid_constructor_arguments(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make(ENV_ID, **kwargs)


def test_invalid_render_mode():
    with pytest.raises(ValueError, match="render_mode must be one of"):
        RoverSoilDropEnv(render_mode="ansi")


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"soil": "quicksand"}, "unknown soil preset"),
        ({"soil": {"n": 5.0, "k1": 1.0, "k2": 1.0}}, "n must be in"),
        ({"soil": 3}, "options\\['soil'\\]"),
        ({"drop_height": -1.0}, "drop_height"),
        ({"drop_height": "high"}, "drop_height"),
        ({"gravity": 3.0}, "unknown reset option"),
        ("dry_sand", "options must be a dict"),
    ],
)
def test_malformed_options(env, options, name):
    with pytest.raises(ValueError, match=name):
        env.reset(seed=0, options=options)


def test_actions_clipped_nan_raises(env):
    env.reset(seed=0)
    *_, info = env.step(np.array([3.0], dtype=np.float32))
    assert info["action_clipped"]
    obs, *_ = env.step(np.array([-0.5], dtype=np.float32))
    assert obs[6] == pytest.approx(-0.5)  # independent: the action given (measured: exact)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2, dtype=np.float32))


def test_the_single_env_step_gives_the_batch_step_bit_for_bit():
    """The single env's one-call path (RoverBatch.step_first, info_first) against the general
    batch step and info_one on the same rover: every observation, reward, flag and info value.

    The env class itself, without gym.make's wrappers: importing rl_zoo3 patches Gymnasium's
    TimeLimit (it adds ``TimeLimit.truncated`` to info), so other tests in this process change them.
    """
    from rover_soil_env.envs import RoverBatch
    from rover_soil_env.envs.spec import DEFAULT_MAX_EPISODE_STEPS

    env = RoverSoilDropEnv()
    env.reset(seed=5)
    twin = RoverBatch(env.config, 1)
    rng = np.random.default_rng(2)
    ends, done, steps = 0, True, 0
    for k in range(3000):
        if done:
            n, k1, k2 = env._batch.soil[0]
            twin.reset(
                np.zeros(1, dtype=np.int64),
                np.array([n]),
                np.array([k1]),
                np.array([k2]),
                env._batch.drop_height.copy(),
            )
            steps = 0
        action = rng.uniform(-1.5, 1.5, 1).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        twin.step(np.clip(action.astype(float), -1.0, 1.0), np.ones(1, dtype=np.bool_))
        expected = twin.info_one(0)
        assert obs.tobytes() == twin.obs[0].astype(np.float32).tobytes()
        assert reward == float(twin.reward_terms[0].sum()) and terminated == bool(twin.terminated()[0])
        assert list(info) == [*expected, "action_clipped"] and all(info[key] == expected[key] for key in expected)
        assert all(type(info[key]) is type(expected[key]) for key in expected)
        done = terminated or steps == DEFAULT_MAX_EPISODE_STEPS
        if done:
            ends += 1
            env.reset(seed=k)
    assert ends > 10  # regression value (measured here: 17 episodes end in 3000 steps)


def test_a_non_finite_step_of_the_single_env_is_refused_naming_it():
    from rover_soil_env.dynamics import SimulationError
    from rover_soil_env.envs.core import EP_W_TIME

    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.unwrapped._batch.ep[EP_W_TIME] = np.inf  # a weight validation never lets through
    with pytest.raises(SimulationError, match="non-finite observation .* or reward terms"):
        env.step(np.zeros(1, dtype=np.float32))


def test_reset_options_fix_the_scenario():
    env = gym.make(ENV_ID, observation_mode="privileged")
    obs, info = env.reset(seed=1, options={"soil": "lete_sand", "drop_height": 0.2})
    lete = soil_preset("lete_sand", 0.16)
    # independent: the options given and the published LETE sand; float32 round-off (measured: exact)
    assert info["soil_n"] == lete.n and info["soil_k1"] == pytest.approx(lete.k1) and info["drop_height"] == 0.2
    assert obs.shape == (10,)
    assert obs[7] == pytest.approx(lete.n) and obs[8] == pytest.approx(math.log10(lete.k1), rel=1e-6)
    assert obs[4] == pytest.approx(-0.2)


@pytest.mark.parametrize("soil", ["dry_sand", "clayey_soil"])
def test_zero_action_undamped_matches_physics_library(soil):
    env = gym.make(ENV_ID, damping_ratio=0.0)
    h = 0.3
    env.reset(seed=0, options={"soil": soil, "drop_height": h})
    cfg = env.unwrapped.config
    traj = simulate(
        cfg.rover,
        soil_preset(soil, cfg.rover.width),
        drop_height=h,
        duration=3.0,
        output_dt=cfg.control_period,
        rtol=ENV_RTOL,
    )
    for k in range(1, 150):
        _, _, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        i = int(np.argmin(np.abs(traj.t - k * cfg.control_period)))
        # regression value: simulate() is this implementation (measured here: <= 1.9e-14 abs, t <= 2.2e-16 s)
        assert info["t"] == pytest.approx(traj.t[i], abs=1e-12)
        for key in ("z_s", "z_us", "v_s", "v_us", "rut_depth"):
            assert info[key] == pytest.approx(getattr(traj, key)[i], rel=1e-9, abs=1e-12), (k, key)
        assert info["stage"] == traj.stage_names[i]
        if term or trunc:
            break


def test_passive_undamped_can_succeed_and_success_definition():
    """The paper's undamped passive rover bounces out of a firm soil: success needs all three conditions."""
    env = gym.make(ENV_ID, damping_ratio=0.0)
    env.reset(seed=0, options={"soil": "lete_sand", "drop_height": 0.5})
    landed = False
    for _ in range(250):
        _, reward, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        landed |= info["stage"] != "air"
        if term:
            cfg = env.unwrapped.config
            r = cfg.rover
            z_cm = (r.m_s * info["z_s"] + r.m_us * info["z_us"]) / r.total_mass
            # independent: the documented success definition (docs/environment.md); measured here: z_us -41 mm, z_cm -42 mm
            assert landed and info["pulled_out"] and info["stage"] == "air"
            assert info["z_us"] <= -cfg.success_clearance
            assert z_cm <= r.m_s * r.static_compression / r.total_mass
            assert info["reward_success"] == cfg.reward_success
            break
    assert term  # regression value (measured here: pulled out at step 35, t = 0.70 s)


def _potential(info: dict, cfg) -> float:
    """The documented progress potential Phi of the state in ``info`` (docs/environment.md, reward table)."""
    r = cfg.rover
    z_cm = (r.m_s * info["z_s"] + r.m_us * info["z_us"]) / r.total_mass
    z_cm_standing = r.m_s * r.static_compression / r.total_mass
    excess = max(0.0, info["z_us"] + cfg.success_clearance) + max(0.0, z_cm - z_cm_standing)
    return -excess / cfg.progress_scale


@pytest.mark.parametrize(
    ("soil", "damping", "gamma", "ending"),
    [("lete_sand", 0.0, 0.99, "success"), ("dry_sand", 0.3, 0.9, "truncated"), ("mars_dlr_simulant", 0.0, 1.0, "any")],
)
def test_progress_shaping_is_exactly_potential_based(soil, damping, gamma, ending):
    """sum_t gamma^t F_t = gamma^T Phi(s_T) - Phi(s_0), with Phi = 0 at termination (Ng et al. 1999)."""
    env = gym.make(ENV_ID, damping_ratio=damping, shaping_gamma=gamma, reward_progress=2.0)
    cfg = env.unwrapped.config
    _, info = env.reset(seed=0, options={"soil": soil, "drop_height": 0.5})
    phi0 = _potential(info, cfg)
    shaped, rut, discount = 0.0, 0.0, 1.0
    rng = np.random.default_rng(1)
    for _ in range(250):
        action = np.zeros(1, dtype=np.float32) if ending == "success" else rng.uniform(-1, 1, 1).astype(np.float32)
        _, _, term, trunc, info = env.step(action)
        shaped += discount * info["reward_progress"] / 2.0
        rut += info["reward_rut"]
        discount *= gamma
        if term or trunc:
            break
    assert ending == "any" or (term if ending == "success" else trunc and not term)
    phi_end = 0.0 if term else _potential(info, cfg)
    # independent: potential-based shaping telescopes (Ng et al., ICML 1999); round-off only
    assert shaped == pytest.approx(discount * phi_end - phi0, abs=1e-9)
    assert phi0 == 0.0  # the rover starts above the surface
    # independent: the rut term sums to -w * final rut depth; round-off only
    assert rut == pytest.approx(-cfg.reward_rut * info["rut_depth"], rel=1e-12)


def test_shaping_gamma_matches_the_shipped_training_configs(root):
    """The default shaping discount is the discount of every packaged training config."""
    import yaml

    from rover_soil_env.envs.config import EnvConfig

    for name in ("ppo.yml", "sac.yml", "ppo_fast.yml", "sac_fast.yml"):
        doc = yaml.safe_load((root / "agents" / "configs" / name).read_text())
        assert doc["RoverSoilDrop-v0"]["gamma"] == EnvConfig().shaping_gamma, name


@pytest.mark.slow
def test_sb3_trains_with_subproc_vec_env_forkserver(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env(
        "rover_soil_env:RoverSoilDrop-v0",
        n_envs=2,
        seed=0,
        vec_env_cls=SubprocVecEnv,
        vec_env_kwargs={"start_method": "forkserver"},
    )
    try:
        model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
        model.learn(total_timesteps=256)
        assert model.num_timesteps >= 256  # independent: the requested total_timesteps
    finally:
        venv.close()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"rover": {"m_us": 1e-9}}, "m_us must be in"),  # below the mass range (issue 20)
        ({"rover": {"k_s": 1e20}}, "fastest rate"),
        ({"damping_ratio": 1e7}, "damping_ratio"),
        ({"damping_ratio": 1e152}, "damping_ratio"),
        ({"rover": {"c_s": 1e300}}, "fastest rate"),
        ({"gravity": 1e-300}, "gravity"),
        ({"progress_scale": 5e-324}, "progress_scale"),
        ({"control_period": 1e-9}, "control_period"),
        ({"reward_success": 1e300}, "reward_success"),
    ],
)
def test_parameters_that_hung_or_went_non_finite_are_refused(kwargs, name):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=name):
        gym.make(ENV_ID, **kwargs)
    # independent: the hardening review's requirement, refused within a second (measured here: <= 0.2 ms)
    assert time.perf_counter() - start < 1.0


def _terminated_env():
    env = gym.make(ENV_ID, damping_ratio=0.0)
    env.reset(seed=0, options={"soil": "dry_sand", "drop_height": 0.45})
    for _ in range(250):  # independent: the episode's 250-step time limit (README)
        obs, reward, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        if term:
            return env, obs, reward, info
    # regression value (measured here: pulled out at step 37, t = 0.74 s)
    raise AssertionError("the undamped passive rover should pull out from 0.45 m on dry sand")


def test_step_after_termination_pays_nothing_and_freezes():
    env, obs, reward, info = _terminated_env()
    assert info["pulled_out"] and info["reward_success"] == 10.0  # independent: the default reward_success (EnvConfig)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = [env.step(np.array([1.0], dtype=np.float32)) for _ in range(20)]  # within the TimeLimit
    ours = [w for w in caught if "after the episode terminated" in str(w.message)]
    assert len(ours) == 1  # independent: RoverSoilDropEnv.step warns once (its _warned_after_end flag)
    for obs2, reward2, term2, trunc2, info2 in results:
        assert reward2 == 0.0 and term2 and not trunc2  # independent: a terminated episode pays nothing more
        np.testing.assert_array_equal(obs2, obs)
        assert info2["t"] == info["t"] and info2["reward_success"] == 0.0


@pytest.mark.parametrize("action", [True, np.array([True]), "0.5", np.array(["0.5"]), 0.5 + 0.1j, np.zeros((1, 1))])
def test_actions_must_be_real_numbers_of_shape_1(env, action):
    env.reset(seed=0)
    with pytest.raises((TypeError, ValueError), match="action"):
        env.step(action)
    env.step(0.5)  # a plain scalar is fine
    env.step(np.array([0.5], dtype=np.float32))
    venv = gym.make_vec(ENV_ID, num_envs=2)
    venv.reset(seed=0)
    with pytest.raises((TypeError, ValueError), match="actions"):
        venv.step(np.array([[True], [False]]))


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: gym.make(ENV_ID, damping_ratio=True), "damping_ratio must be a real number"),
        (lambda: gym.make(ENV_ID).reset(options={"drop_height": "0.3"}), "drop_height"),
        (lambda: gym.make(ENV_ID).reset(options={"soil": {"n": 1, "k1": "1e3", "k2": 1e5}}), "k1 must be a real"),
        (lambda: RoverParameters(stroke_min="abc"), "stroke_min must be a real number"),
        (lambda: gym.make(ENV_ID, rover={"m_s": "42"}), "m_s must be a real number"),
    ],
)
def test_lenient_values_are_refused(make, name):
    with pytest.raises((TypeError, ValueError), match=name):
        make()
