"""The Stable-Baselines3 VecEnv adapter over the native vector env (rover_soil_env.sb3)."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from rover_soil_env.envs import RoverSoilDropVectorEnv
from rover_soil_env.sb3 import RoverSoilVecEnv, make_native_vec_env


def test_sb3_vecenv_semantics():
    """SB3's conventions over the native vector env, step by step the stream of its SameStep ``step()``."""
    venv = RoverSoilVecEnv(n_envs=8, damping_ratio=0.0)
    ref = RoverSoilDropVectorEnv(num_envs=8, autoreset_mode="SameStep", damping_ratio=0.0)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (8, 7)
    np.testing.assert_array_equal(obs, ref.reset(seed=0)[0])
    rng = np.random.default_rng(1)  # one generator: new actions at every step
    seen_done = 0
    for _ in range(400):
        actions = rng.uniform(-1, 1, size=(8, 1))
        obs, rewards, dones, infos = venv.step(actions)
        ref_obs, ref_rewards, term, trunc, ref_info = ref.step(actions)
        assert rewards.shape == (8,) and dones.shape == (8,) and len(infos) == 8
        np.testing.assert_array_equal(obs, ref_obs)  # this step's actions, not an earlier step's
        np.testing.assert_array_equal(rewards, ref_rewards.astype(np.float32))
        np.testing.assert_array_equal(dones, term | trunc)
        for i in np.nonzero(dones)[0]:
            seen_done += 1
            assert infos[i]["terminal_observation"].shape == (7,)
            assert "TimeLimit.truncated" in infos[i] and "is_success" in infos[i]
            assert not np.array_equal(infos[i]["terminal_observation"], obs[i])
            np.testing.assert_array_equal(infos[i]["terminal_observation"], ref_info["final_obs"][i])
            assert infos[i]["TimeLimit.truncated"] == bool(trunc[i] and not term[i])
            assert infos[i]["is_success"] == bool(ref_info["final_info"]["pulled_out"][i])
        assert all(not infos[i] for i in np.nonzero(~dones)[0])  # the lean adapter: empty infos between ends
    # the lean path returns the same stream as the public SameStep step()
    a = RoverSoilDropVectorEnv(num_envs=4, autoreset_mode="SameStep", damping_ratio=0.0)
    b = RoverSoilDropVectorEnv(num_envs=4, autoreset_mode="SameStep", damping_ratio=0.0)
    a.reset(seed=5)
    b.reset(seed=5)
    rng = np.random.default_rng(2)
    for _ in range(300):
        act = rng.uniform(-1, 1, size=(4, 1))
        o1, r1, t1, tr1, info = a.step(act)
        o2, r2, t2, tr2, success, final = b.step_same_step_lean(act)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        done = t1 | tr1
        if done.any():
            np.testing.assert_array_equal(info["final_obs"][done], final[done])
            np.testing.assert_array_equal(info["final_info"]["pulled_out"][done], success[done])
    assert seen_done > 0  # regression value (measured here: 99 episode ends; 89 when every step had the same actions)
    assert venv.env_is_wrapped(object) == [False] * 8
    assert len(venv.get_attr("num_envs")) == 8


def _deterministic_score(model, n: int = 64, seed: int = 123) -> tuple[float, float]:
    """(mean return, success rate) of the deterministic policy on ``n`` fixed scenarios."""
    venv = RoverSoilDropVectorEnv(num_envs=n, autoreset_mode="SameStep")
    obs, _ = venv.reset(seed=seed)
    ret, done, success = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    for _ in range(250):
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, term, trunc, pulled_out, _ = venv.step_same_step_lean(action)
        ret += np.where(done, 0.0, reward)
        success |= pulled_out & ~done
        done |= term | trunc
        if done.all():
            break
    return float(ret.mean()), float(success.mean())


@pytest.mark.slow
def test_ppo_learns_on_the_adapter():
    """PPO on the native adapter improves the held-out score within 24,576 steps (about 6 s).

    Regression values (measured here for training seeds 0, 1, 2): success 17 % -> 61 %, 53 %, 73 %
    and mean return -3.9 -> 2.4, 1.2, 4.2. The bounds (+0.2 success, +3 return) leave room for
    another machine's round-off.
    """
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    venv = make_native_vec_env(n_envs=16, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=256, n_epochs=4, learning_rate=1e-3, seed=0, device="cpu")
    ret0, success0 = _deterministic_score(model)
    model.learn(total_timesteps=24_576)
    # independent: the requested total_timesteps; regression value (measured here: 100 episodes in the buffer)
    assert model.num_timesteps >= 24_576 and len(model.ep_info_buffer) > 0  # VecMonitor saw whole episodes
    ret1, success1 = _deterministic_score(model)
    # regression values (the docstring gives the measured scores and the reason for the bounds)
    assert success1 >= success0 + 0.2, (success0, success1)
    assert ret1 >= ret0 + 3.0, (ret0, ret1)
