"""Training and studies on the hard tier (issue 22 part 4): its native batch, configs keyed by the
tier, frame-stacked policies in the evaluation, hard-tier sweep files and their report."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import TINY_PPO

import rover_soil_env  # noqa: F401
from rover_soil_env.envs.hard import HardRanges
from rover_soil_env.envs.hard_vector import HardSameStepBatch
from rover_soil_env.envs.spec import ENV_ID, HARD_ENV_ID
from rover_soil_env.envs.tiers import tier_config

pytest.importorskip("stable_baselines3")


def test_the_hard_batch_of_one_is_the_single_env_step_by_step():
    """With one env and the same seed, the batch draws scenarios, variants and noise in the single
    env's order: every observation, reward and flag is the same (one machine, so bit for bit)."""
    batch = HardSameStepBatch(1)
    obs, _ = batch.reset(seed=7)
    env = gym.make(HARD_ENV_ID)  # with the registered TimeLimit of 250 steps
    single, _ = env.reset(seed=7)
    assert np.array_equal(single, obs[0])
    rng = np.random.default_rng(0)
    episodes = truncations = 0
    for t in range(2500):
        a = rng.uniform(-1.2, 1.2, size=1).astype(np.float32)  # out of range too: both clip
        obs, reward, terminated, truncated, _, final = batch.step_same_step_lean(a[None])
        single, r, term, trunc, _ = env.step(a)
        assert np.array_equal(final[0], single) and reward[0] == r, t
        assert (terminated[0], truncated[0]) == (term, trunc), t
        if term or trunc:
            episodes += 1
            truncations += int(trunc)
            single, _ = env.reset()
            assert np.array_equal(obs[0], single), t
    assert episodes >= 10  # independent: 2,500 periods of at most 250 each


def test_the_native_hard_vec_env_draws_many_rovers_and_reports_successes():
    from rover_soil_env.sb3 import make_native_vec_env

    venv = make_native_vec_env(32, seed=3, env_id=HARD_ENV_ID, num_threads=1)
    obs = venv.reset()
    assert obs.shape == (32, 7) and obs.dtype == np.float32
    masses = venv.venv.venv._batch.params.copy()  # noqa: SLF001 - each row its own rover
    assert len({tuple(row) for row in masses}) == 32
    ended = 0
    for _ in range(300):
        obs, reward, dones, infos = venv.step(np.ones((32, 1), dtype=np.float32))
        for i in np.nonzero(dones)[0]:
            ended += 1
            assert {"terminal_observation", "TimeLimit.truncated", "is_success"} <= set(infos[i])
    assert ended >= 32  # independent: every episode ends within 250 periods
    venv.close()


def test_bad_hard_batch_input_names_the_parameter():
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        HardSameStepBatch(0)
    with pytest.raises(ValueError, match=r"'ranges': unknown field\(s\) \['mass'\]"):
        HardSameStepBatch(2, ranges={"mass": (1, 2)})
    with pytest.raises(ValueError, match=r"draws \['damping_ratio'\] per episode"):
        HardSameStepBatch(2, damping_ratio=0.2)
    batch = HardSameStepBatch(2)
    with pytest.raises(RuntimeError, match="reset"):
        batch.step_same_step_lean(np.zeros(2))
    batch.reset(seed=0)
    with pytest.raises(ValueError, match=r"non-finite values at envs \[1\]"):
        batch.step_same_step_lean(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match=r"shape \(2, 1\)"):
        batch.step_same_step_lean(np.zeros(3))


def test_tier_config_builds_each_tier_and_refuses_others():
    assert tier_config(ENV_ID, {"damping_ratio": 0.0}).damping_ratio == 0.0
    hard = tier_config(HARD_ENV_ID, {"ranges": {"k2_range": [2e5, 4e5]}})
    assert hard.k2_range == (2e5, 4e5) and hard.moduli_sampling == "log-uniform"
    assert tier_config(HARD_ENV_ID).n_range == HardRanges().n_range
    with pytest.raises(ValueError, match=r"env id must be one of \['RoverSoilDrop-v0', 'RoverSoilDropHard-v0'\]"):
        tier_config("CartPole-v1")
    with pytest.raises(ValueError, match="'noise' must be a mapping of SensorNoise fields"):
        tier_config(HARD_ENV_ID, {"noise": 0.1})


@pytest.mark.parametrize("size", [1, 2, 4])
def test_the_evaluation_frame_stack_is_sb3s(size):
    """FrameStack stacks as SB3's VecFrameStack does on 1-D observations: zeros before the
    first, the newest last (compared with SB3's own StackedObservations on random frames)."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

    from agents.training.policies import FrameStack

    space = spaces.Box(-10.0, 10.0, (7,), np.float32)
    theirs = StackedObservations(5, size, space)
    ours = FrameStack(size)
    rng = np.random.default_rng(size)
    first = rng.normal(size=(5, 7)).astype(np.float32)
    assert np.array_equal(ours.push(first), theirs.reset(first))
    for _ in range(6):
        frame = rng.normal(size=(5, 7)).astype(np.float32)
        expected, _ = theirs.update(frame, np.zeros(5, dtype=bool), [{} for _ in range(5)])
        assert np.array_equal(ours.push(frame), expected)
    ours.reset()
    assert np.array_equal(ours.push(first), theirs.reset(first))


def _hard_config(tmp_path: Path, **changes) -> Path:
    values = {k: v for k, v in {**TINY_PPO, **changes}.items() if v is not None}
    path = tmp_path / "hard.yml"
    path.write_text(yaml.safe_dump({HARD_ENV_ID: values}, sort_keys=False))
    return path


def test_hard_training_configs_are_checked_against_the_tier(tmp_path):
    from agents.training.config import load_train_config
    from agents.training.schema import ConfigError

    cfg = load_train_config(_hard_config(tmp_path, frame_stack=3), "ppo")
    assert cfg.env_id == HARD_ENV_ID and cfg.frame_stack == 3
    assert load_train_config("ppo_hard", "ppo").env_id == HARD_ENV_ID  # the shipped configs
    assert load_train_config("sac_hard", "sac").env_id == HARD_ENV_ID
    with pytest.raises(ConfigError, match=r"key 'env_kwargs'.*draws \['damping_ratio'\] per episode"):
        load_train_config(_hard_config(tmp_path, env_kwargs={"damping_ratio": 0.3}), "ppo")
    bad = {"ranges": {"damping_ratio_range": [0.0, 2.0]}}
    with pytest.raises(ConfigError, match=r"key 'env_kwargs'.*damping_ratio_range must satisfy"):
        load_train_config(_hard_config(tmp_path, env_kwargs=bad), "ppo")
    two = tmp_path / "two.yml"
    two.write_text(yaml.safe_dump({ENV_ID: dict(TINY_PPO), HARD_ENV_ID: dict(TINY_PPO)}))
    with pytest.raises(ConfigError, match="a file holds one env id"):
        load_train_config(two, "ppo")


@pytest.mark.slow
def test_a_frame_stacked_ppo_trains_on_the_hard_tier_and_is_evaluated_there(tmp_path):
    """A tiny run of a hard config records its tier; the evaluation loads it with its stack and
    scores it on the hard tier's shipped set against its shipped oracle labels."""
    from agents.evaluation.evaluate import run_evaluation
    from agents.training.policies import load_policy
    from agents.training.train import train

    config = _hard_config(tmp_path, frame_stack=2, n_timesteps=512)
    run = train("ppo", config, out=tmp_path / "run", eval_freq=256, eval_episodes=4, progress_bar=False)
    doc = yaml.safe_load((run / "config.yml").read_text())
    assert doc["env_id"] == HARD_ENV_ID and doc["vec_env"] == "native"
    policy = load_policy(run)
    assert policy.frame_stack == 2 and policy.config.k2_range == HardRanges().k2_range
    result = run_evaluation([f"ppo:{run}"], 200, 2024, progress=False, suspension="hard")
    (metrics,) = result.summary.values()
    assert 0.0 <= metrics["success_rate"] <= 1.0 and result.oracle is not None
    assert result.oracle.origin.startswith("shipped")


def test_hard_sweep_files_load_and_bad_ones_name_the_key(tmp_path):
    from agents.studies.config import SweepConfig, load_sweep_config

    cfg = load_sweep_config("configs/sweep_hard.yml")
    # independent (below): the values written in configs/sweep_hard.yml
    assert cfg.env_id == HARD_ENV_ID and cfg.seeds == [0, 1, 2, 3, 4]
    assert sorted(cfg.algorithms) == ["ppo", "recurrent-ppo", "sac"]
    assert cfg.algorithms["ppo"].space == {"frame_stack": {"grid": [1, 4]}}
    assert SweepConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg
    assert load_sweep_config("configs/sweep.yml").env_id == ENV_ID
    _refused_sweep(
        tmp_path, "  sac: {config: sac_native, timesteps: 4096, eval_freq: 1024}\n", "'algorithms'.*different tiers"
    )
    _refused_sweep(tmp_path, "env_kwargs: {ranges: {k2_range: [2.0e+5, 4.0e+5]}}\n", r"'env_kwargs'.*sets \['ranges'\]")
    grid = "search_space: {hyperparameters: {ppo: {frame_stack: {grid: [1, 0]}}}}\n"
    _refused_sweep(tmp_path, grid, r"frame_stack.*\[1, 1000\]")


def _refused_sweep(tmp_path: Path, extra: str, match: str) -> None:
    """A sweep of the hard PPO config with ``extra`` YAML lines is refused with ``match``."""
    from agents.studies.config import load_sweep_config
    from agents.training.schema import ConfigError

    path = tmp_path / "sweep.yml"
    path.write_text("algorithms:\n  ppo: {config: ppo_hard, timesteps: 4096, eval_freq: 1024}\n" + extra)
    with pytest.raises(ConfigError, match=match):
        load_sweep_config(path)


def test_recurrent_ppo_configs_name_its_lstm_policy_and_keys(tmp_path):
    from agents.training.config import load_train_config
    from agents.training.schema import ConfigError

    cfg = load_train_config("recurrent_ppo_hard", "recurrent-ppo")
    assert cfg.policy == "MlpLstmPolicy" and cfg.policy_kwargs["lstm_hidden_size"] == 64
    with pytest.raises(ConfigError, match="key 'policy' must be 'MlpLstmPolicy' for recurrent-ppo"):
        load_train_config(_hard_config(tmp_path), "recurrent-ppo")
    lstm = {"policy": "MlpLstmPolicy", "policy_kwargs": "dict(lstm_hidden_size=0)"}
    with pytest.raises(ConfigError, match=r"policy_kwargs.lstm_hidden_size.*\[1, 4096\]"):
        load_train_config(_hard_config(tmp_path, **lstm), "recurrent-ppo")
    with pytest.raises(ConfigError, match="key 'policy' must be 'MlpPolicy' for ppo"):
        load_train_config(_hard_config(tmp_path, policy="MlpLstmPolicy"), "ppo")


def test_a_recurrent_policy_carries_its_lstm_state_as_sb3_does(tmp_path):
    """The evaluation's recurrent policy acts as RecurrentPPO's own predict with the state passed
    along (and the episode starts marked), and reset() starts the episodes again."""
    from agents.training.loading import load_model
    from agents.training.policies import make_controller
    from agents.training.train import train

    config = _hard_config(
        tmp_path, policy="MlpLstmPolicy", policy_kwargs="dict(lstm_hidden_size=8, net_arch=[8])", n_timesteps=64
    )
    run = train("recurrent-ppo", config, out=tmp_path / "run", eval_freq=64, eval_episodes=2, progress_bar=False)
    controller = make_controller(f"recurrent-ppo:{run}")
    policy = controller.policy
    assert policy.recurrent
    model = load_model("recurrent-ppo", run, policy.config)
    batch = HardSameStepBatch(5)
    obs, _ = batch.reset(seed=11)
    controller.reset(policy.config)
    state, starts = None, np.ones(5, dtype=bool)
    first = None
    for step in range(15):
        x = policy.normalization.normalize_obs(obs) if policy.normalization is not None else obs
        expected, state = model.predict(x, state=state, episode_start=starts, deterministic=True)
        starts[:] = False
        got = controller.act_batch(obs)
        assert np.allclose(got, expected, atol=1e-6), step
        first = got if first is None else first
        obs, *_ = batch.step_same_step_lean(expected)
    controller.reset(policy.config)
    again = controller.act_batch(batch.reset(seed=11)[0])
    assert np.allclose(again, first, atol=1e-6)  # a fresh LSTM state: the first action again


@pytest.mark.parametrize("kind", ["dummy", "subproc"])
def test_hard_configs_train_on_gym_envs_too(tmp_path, kind):
    """make_vec_env's copies of gym.make("RoverSoilDropHard-v0") (SB3 asks for render_mode
    "rgb_array", which the hard env now draws)."""
    from agents.training.train import train

    run = train(
        "ppo",
        _hard_config(tmp_path, n_timesteps=64),
        out=tmp_path / kind,
        vec_env=kind,
        eval_freq=10_000,
        eval_episodes=1,
        progress_bar=False,
    )
    assert yaml.safe_load((run / "config.yml").read_text())["vec_env"] == kind
    env = gym.make(HARD_ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (640, 480, 3)


def test_configs_that_sb3_cannot_train_are_refused_naming_the_key(tmp_path):
    from agents.training.config import load_train_config
    from agents.training.schema import ConfigError

    sac = {"policy": "MlpPolicy", "n_timesteps": 64, "normalize": True, "frame_stack": 2}
    path = tmp_path / "sac.yml"
    path.write_text(yaml.safe_dump({HARD_ENV_ID: sac}))
    with pytest.raises(ConfigError, match="key 'frame_stack' \\(2\\) with 'normalize' is not supported for sac"):
        load_train_config(path, "sac")
    shared = {"policy": "MlpLstmPolicy", "policy_kwargs": "dict(shared_lstm=True)"}
    with pytest.raises(ConfigError, match="shared_lstm': True needs enable_critic_lstm=False"):
        load_train_config(_hard_config(tmp_path, **shared), "recurrent-ppo")
    both = {"policy": "MlpLstmPolicy", "policy_kwargs": "dict(shared_lstm=True, enable_critic_lstm=False)"}
    assert load_train_config(_hard_config(tmp_path, **both), "recurrent-ppo").policy_kwargs["shared_lstm"]
    with pytest.raises(ValueError, match="no training levels"):
        gym.make(HARD_ENV_ID, levels=10)
    with pytest.raises(ValueError, match=r"energy_budget_range: an infinite high end .* needs low == high"):
        HardRanges(energy_budget_range=(0.0, float("inf")))


def test_whole_number_floats_of_integer_keys_train_as_ints(tmp_path):
    """The rules accept 64.0 for an integer; torch would refuse it as a size, so it is made an int."""
    from agents.training.config import load_train_config
    from agents.training.train import train

    lstm = {"policy": "MlpLstmPolicy", "policy_kwargs": "dict(lstm_hidden_size=8.0, net_arch=[8.0])", "n_steps": 16.0}
    cfg = load_train_config(_hard_config(tmp_path, **lstm), "recurrent-ppo")
    assert cfg.policy_kwargs == {"lstm_hidden_size": 8, "net_arch": [8]} and cfg.algo_kwargs["n_steps"] == 16
    assert all(type(v) is int for v in (cfg.policy_kwargs["lstm_hidden_size"], *cfg.policy_kwargs["net_arch"]))
    run = train(
        "recurrent-ppo", _hard_config(tmp_path, **lstm, n_timesteps=32), out=tmp_path / "run", progress_bar=False
    )
    assert (run / "model.zip").is_file()


def test_a_sweep_samples_integer_hyperparameters_only_as_integers(tmp_path):
    extra = "search_space: {hyperparameters: {ppo: {frame_stack: {uniform: [1, 4]}}}}\nsearch: {algorithm: random}\n"
    _refused_sweep(tmp_path, extra, "frame_stack.*is an integer: sample it with randint")
