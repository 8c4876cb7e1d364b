"""The natively vectorised RoverSoilDrop-v0 (gym.make_vec; rover_soil_env.envs.vector), and SameStep autoreset."""

from pathlib import Path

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
    assert venv.unwrapped.max_episode_steps == 250  # independent: the documented spec (docs/environment.md)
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
    assert ends >= 3  # regression value (measured here: 28 and 6 episode ends, as in the docstring)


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
    n, k1, k2, h = sample_scenarios(rng, 4096, cfg)[:4]
    actions = rng.uniform(-1, 1, (150, 4096))
    batch = RoverBatch(cfg, 4096)
    batch.reset(np.arange(4096), n, k1, k2, h)
    active = np.ones(4096, dtype=np.bool_)
    for k in range(150):
        batch.step(actions[k], active)  # raises RuntimeError on an integrator failure
    assert np.all(np.isfinite(batch.y))


REFERENCE_ROLLOUT = Path(__file__).parent / "data" / "reference_rollout_32x250_seed123.npz"
#: The fields of a rollout record, and the tolerance of each against the stored reference.
#: Bounds: another CPU changes the last bits of the sampler's k1, k2 (numpy's exp) and of the
#: compiled kernel (numba's code generation). The reference was recorded on a 2-core AMD EPYC
#: (AVX2, no AVX-512). Measured on an Intel Xeon with AVX-512: the native run differs from it by at
#: most 6.4e-14 J of actuator work, 9.1e-15 of reward and 2.2e-16 m of z_us; under the foreign-CPU
#: settings of `.ci/foreign-cpu` it reproduces the reference bit for bit; k1 and k2 one ulp up
#: everywhere give at most 7.1e-14 J, 1.0e-14 and 3.2e-16 m. In each case the
#: float32 observations, the times and the flags were identical. 1e-9 leaves four orders
#: of magnitude and is still 1e-6 of the smallest physical scale (1 mm of rut); flags must be equal.
ROLLOUT_TOLERANCES = {
    "obs": 1e-5,  # float32 observations: 1 ulp of float32 at the largest (about 40 m/s^2) is 4e-6
    "reward": 1e-9,
    "z_us": 1e-9,
    "rut_depth": 1e-9,
    "actuator_work": 1e-9,
    "t": 1e-9,
    "terminated": 0,
    "truncated": 0,
}


def _rollout(num_envs: int, steps: int, seed: int, **kwargs) -> dict[str, np.ndarray]:
    """A seeded random-action rollout: every field of :data:`ROLLOUT_TOLERANCES`, shape (steps, num_envs[, 7])."""
    venv = gym.make_vec(ENV_ID, num_envs=num_envs, **kwargs)
    venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out: dict[str, list[np.ndarray]] = {k: [] for k in ROLLOUT_TOLERANCES}
    for _ in range(steps):
        a = rng.uniform(-1, 1, size=(num_envs, 1)).astype(np.float32)
        obs, rew, term, trunc, info = venv.step(a)
        for k, x in (("obs", obs), ("reward", rew), ("terminated", term), ("truncated", trunc)):
            out[k].append(np.array(x))
        for k in ("z_us", "rut_depth", "actuator_work", "t"):
            out[k].append(np.array(info[k], dtype=float))
    venv.close()
    return {k: np.stack(v) for k, v in out.items()}


def _digest(record: dict[str, np.ndarray]) -> str:
    import hashlib

    digest = hashlib.sha256()
    for k in sorted(record):
        digest.update(np.ascontiguousarray(record[k]).tobytes())
    return digest.hexdigest()


def test_rollouts_bitwise_identical_for_any_thread_count():
    """512 envs x 250 random-action steps: the same bits with 1 and with every thread, on this machine."""
    from rover_soil_env.kernel import available_threads

    counts = sorted({1, 2, available_threads()} & set(range(1, available_threads() + 1)))
    digests = {t: _digest(_rollout(512, 250, 123, num_threads=t)) for t in counts}
    digests[0] = _digest(_rollout(512, 250, 123))  # the default num_threads
    assert len(set(digests.values())) == 1, digests


def test_rollouts_bitwise_identical_in_another_process():
    """Same machine, another interpreter (fresh numba load, hash seed, allocator): the same bits."""
    import subprocess
    import sys

    code = (
        "import sys; sys.path.insert(0, sys.argv[1]); import test_vector as t; "
        "print(t._digest(t._rollout(64, 250, 123, num_threads=1)))"
    )
    here = _digest(_rollout(64, 250, 123, num_threads=1))
    other = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).parent)], capture_output=True, text=True, check=True
    )
    assert other.stdout.strip() == here


def test_rollout_matches_the_stored_reference_within_tolerance():
    """32 envs x 250 steps against the stored reference (made on another CPU), to stated tolerances.

    Never bit for bit: the reference was recorded on one machine and must hold on any other.
    """
    ref = dict(np.load(REFERENCE_ROLLOUT, allow_pickle=False))
    now = _rollout(32, 250, 123)
    assert set(ref) == set(now) == set(ROLLOUT_TOLERANCES)
    for key, tol in ROLLOUT_TOLERANCES.items():
        assert ref[key].shape == now[key].shape, key
        if tol == 0:
            assert np.array_equal(ref[key], now[key]), f"{key}: flags differ at {np.argwhere(ref[key] != now[key])[:5]}"
        else:
            err = float(np.max(np.abs(ref[key].astype(float) - now[key].astype(float))))
            assert err <= tol, f"{key}: largest difference {err:.3g} > {tol:g}"
    assert int(now["terminated"].sum()) >= 10  # independent: the rollout covers episode ends (16 when recorded)


def write_reference_rollout() -> None:
    """Record :data:`REFERENCE_ROLLOUT` (``python tests/test_vector.py``); only after a deliberate physics change."""
    np.savez_compressed(REFERENCE_ROLLOUT, **_rollout(32, 250, 123))
    print(f"wrote {REFERENCE_ROLLOUT}")


def test_num_threads_argument():
    from rover_soil_env.kernel import available_threads

    venv = gym.make_vec(ENV_ID, num_envs=4)
    assert venv.unwrapped.num_threads == available_threads()
    assert gym.make_vec(ENV_ID, num_envs=4, num_threads=1).unwrapped.num_threads == 1
    for bad in (0, available_threads() + 1, 1.5, True):
        with pytest.raises(ValueError, match="num_threads"):
            RoverSoilDropVectorEnv(num_envs=4, num_threads=bad)


def test_same_step_autoreset_matches_next_step_stream():
    """SameStep returns, in the ending step, what NextStep returns over two steps."""
    same = RoverSoilDropVectorEnv(num_envs=1, autoreset_mode="SameStep", damping_ratio=0.0)
    nxt = RoverSoilDropVectorEnv(num_envs=1, damping_ratio=0.0)
    o_s, _ = same.reset(seed=3)
    o_n, _ = nxt.reset(seed=3)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(600):
        a = rng.uniform(-1, 1, size=(1, 1))
        o_s, r_s, t_s, tr_s, info_s = same.step(a)
        o_n, r_n, t_n, tr_n, _ = nxt.step(a)
        np.testing.assert_array_equal(r_s, r_n)
        np.testing.assert_array_equal(t_s, t_n)
        if t_s[0] or tr_s[0]:
            ends += 1
            np.testing.assert_array_equal(info_s["final_obs"][0], o_n[0])
            assert info_s["_final_obs"][0]
            o_n, r0, *_ = nxt.step(a)  # NextStep: the reset happens now
            assert r0[0] == 0.0  # independent: Gymnasium's NextStep autoreset contract
        np.testing.assert_array_equal(o_s, o_n)
    assert ends >= 2  # regression value (measured here: 21 episode ends)
    with pytest.raises(ValueError, match="autoreset_mode"):
        RoverSoilDropVectorEnv(num_envs=1, autoreset_mode="Disabled")


def test_same_step_final_info_masks_mark_only_the_ended_envs():
    venv = RoverSoilDropVectorEnv(num_envs=8, autoreset_mode="SameStep", damping_ratio=0.0)
    venv.reset(seed=3)
    rng = np.random.default_rng(0)
    seen = 0
    for _ in range(300):
        _, _, term, trunc, info = venv.step(rng.uniform(-1, 1, size=(8, 1)))
        done = term | trunc
        if done.any():
            seen += 1
            final = info["final_info"]
            np.testing.assert_array_equal(info["_final_info"], done)
            for key in ("t", "pulled_out", "rut_depth"):
                np.testing.assert_array_equal(final[f"_{key}"], done)
    assert seen > 0  # regression value (measured here: 58 of the 300 steps end an episode, 59 ends in all)


if __name__ == "__main__":
    write_reference_rollout()
