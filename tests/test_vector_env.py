"""The natively vectorised RoverSoilDrop-v0 (gym.make_vec)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import rover_soil_env  # noqa: F401
from rover_soil_env.envs import RoverSoilDropVectorEnv

ENV_ID = "RoverSoilDrop-v0"


def test_make_vec_uses_native_vector_env():
    venv = gym.make_vec(ENV_ID, num_envs=16)
    assert isinstance(venv.unwrapped, RoverSoilDropVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (16, 7) and venv.action_space.shape == (16, 1)
    assert venv.unwrapped.max_episode_steps == 250  # independent: the documented spec (README)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (16, 7) and obs.dtype == np.float32
    assert info["z_us"].shape == (16,) and info["_z_us"].all()
    obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
    assert rew.shape == term.shape == trunc.shape == (16,)
    assert venv.observation_space.contains(obs)


@pytest.mark.parametrize("damping_ratio", [0.0, 0.3])
def test_num_envs_1_matches_single_env_step_by_step(damping_ratio):
    """Observations, rewards, flags and autoreset agree with the single env (+TimeLimit) to 1e-9.

    Regression values: the single env is this implementation (measured here: bit-identical, 28 and 6 episode ends).
    """
    single = gym.make(ENV_ID, damping_ratio=damping_ratio)
    venv = gym.make_vec(ENV_ID, num_envs=1, damping_ratio=damping_ratio)
    rng = np.random.default_rng(7)
    o1, _ = single.reset(seed=42)
    o2, _ = venv.reset(seed=42)
    np.testing.assert_allclose(o2[0], o1, rtol=0, atol=1e-9)
    ends = 0
    need_reset = False
    for _ in range(900):
        a = rng.uniform(-1, 1, size=(1, 1)).astype(np.float32)
        o2, r2, t2, tr2, _ = venv.step(a)
        if need_reset:  # NEXT_STEP autoreset: this vector step is the single env's reset()
            o1, _ = single.reset()
            assert r2[0] == 0.0 and not t2[0] and not tr2[0]  # independent: Gymnasium's NextStep autoreset contract
            need_reset = False
        else:
            o1, r1, t1, tr1, _ = single.step(a[0])
            assert r2[0] == pytest.approx(r1, abs=1e-9)
            assert (bool(t2[0]), bool(tr2[0])) == (t1, tr1)
            need_reset = t1 or tr1
            ends += need_reset
        np.testing.assert_allclose(o2[0], o1, rtol=0, atol=1e-9)
    assert ends >= 3


def test_vector_env_bad_actions_and_arguments():
    venv = gym.make_vec(ENV_ID, num_envs=4)
    venv.reset(seed=0)
    bad = np.zeros((4, 1))
    bad[2, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        venv.step(bad)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 1)))
    _, _, _, _, info = venv.step(np.full((4, 1), 2.0))
    assert info["action_clipped"].all()
    with pytest.raises(ValueError, match="num_envs"):
        RoverSoilDropVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="n_range"):
        gym.make_vec(ENV_ID, num_envs=2, n_range=(0.1, 3.0))


def test_vector_env_options_and_render():
    venv = gym.make_vec(ENV_ID, num_envs=3, render_mode="rgb_array")
    _, info = venv.reset(seed=0, options={"soil": "dry_sand", "drop_height": 0.25})
    # independent: the options given and the published dry-sand n = 1.1
    assert np.all(info["drop_height"] == 0.25) and np.all(info["soil_n"] == 1.1)
    frames = venv.render()
    assert len(frames) == 3 and frames[0].shape == (640, 480, 3)


def test_vector_env_many_envs_independent_and_finite():
    venv = gym.make_vec(ENV_ID, num_envs=256)
    obs, info = venv.reset(seed=1)
    assert len(np.unique(info["soil_k2"])) == 256  # independent: continuous sampling, distinct with probability 1
    for _ in range(300):
        obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
        assert venv.observation_space.contains(obs)


def test_random_actions_on_4096_default_scenarios_never_fail():
    """Regression: a pull-out with a reaction just below zero once chattered between stages."""
    from rover_soil_env.envs import EnvConfig, RoverBatch, sample_scenarios

    cfg = EnvConfig()
    rng = np.random.default_rng(0)
    n, k1, k2, h = sample_scenarios(rng, 4096, cfg)
    actions = rng.uniform(-1, 1, (150, 4096))
    batch = RoverBatch(cfg, 4096)
    batch.reset(np.arange(4096), n, k1, k2, h)
    active = np.ones(4096, dtype=np.bool_)
    for k in range(150):
        batch.step(actions[k], active)  # raises RuntimeError on an integrator failure
    assert np.all(np.isfinite(batch.y))


def _rollout_hash(num_envs: int, steps: int, seed: int, rewards: bool = True, **kwargs) -> str:
    """SHA-256 of observations, rewards (unless not ``rewards``), flags and kernel info over a seeded random-action rollout."""
    import hashlib

    venv = gym.make_vec(ENV_ID, num_envs=num_envs, **kwargs)
    obs, _ = venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    digest = hashlib.sha256(obs.tobytes())
    for _ in range(steps):
        a = rng.uniform(-1, 1, size=(num_envs, 1)).astype(np.float32)
        obs, rew, term, trunc, info = venv.step(a)
        for x in (obs, rew, term, trunc, info["z_us"], info["rut_depth"], info["actuator_work"], info["t"]):
            if x is rew and not rewards:
                continue
            digest.update(np.ascontiguousarray(x).tobytes())
    return digest.hexdigest()


# regression value (measured here: the serial kernel of commit 5cff87a, before the multi-core step,
# was f61f5236...; the reward revision of issue 12 changed only the rewards: the same rollout
# without them hashed to 81e5abaf... before (d74b36d) and after the revision; the Newton event
# location of issue 11 changed the bits at round-off level only: against 1fdd2f9 the float32
# observations and the termination flags of this rollout are identical, z_us differs by at most
# 5.8e-16 m, rewards by 5.5e-14 and actuator work by 5.2e-12 J)
ROLLOUT_512x250_SEED_123 = "401324d9b32451da62d992c6c155ce5ffe5b393ad92076767fdea6cfb7facccc"
PHYSICS_512x250_SEED_123 = "c3f9d1194a63393c66ed5ba406fa5420bb055be9475cb92dd6f013bdcee63e72"


def test_rollouts_bitwise_identical_for_any_thread_count():
    """512 envs x 250 random-action steps: the same bits with 1 and with every thread, and as before."""
    from rover_soil_env.kernel import available_threads

    counts = sorted({1, 2, available_threads()} & set(range(1, available_threads() + 1)))
    hashes = {t: _rollout_hash(512, 250, 123, num_threads=t) for t in counts}
    assert hashes[1] == ROLLOUT_512x250_SEED_123  # independent: the pre-change code's value
    assert set(hashes.values()) == {ROLLOUT_512x250_SEED_123}, hashes
    assert _rollout_hash(512, 250, 123) == ROLLOUT_512x250_SEED_123  # default num_threads
    assert _rollout_hash(512, 250, 123, rewards=False, num_threads=1) == PHYSICS_512x250_SEED_123


def test_num_threads_argument():
    from rover_soil_env.kernel import available_threads

    venv = gym.make_vec(ENV_ID, num_envs=4)
    assert venv.unwrapped.num_threads == available_threads()
    assert gym.make_vec(ENV_ID, num_envs=4, num_threads=1).unwrapped.num_threads == 1
    for bad in (0, available_threads() + 1, 1.5, True):
        with pytest.raises(ValueError, match="num_threads"):
            RoverSoilDropVectorEnv(num_envs=4, num_threads=bad)
