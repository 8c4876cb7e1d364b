"""Training (agents.training.train): every artefact, resume, the VecEnv kinds, the command line's errors, and the
best model saved with its normalisation."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import _write

import rover_soil_env  # noqa: F401

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.callbacks import BaseCallback

from agents.training.policies import load_policy, make_controller
from agents.training.schema import ConfigError


def _small_config(tiny_config, algo):
    if algo == "ppo":
        return tiny_config(
            "ppo.yml",
            n_steps=64,
            batch_size=64,
            learning_rate="lin_3e-4",
            clip_range=0.2,
            policy_kwargs="dict(net_arch=[16, 16], activation_fn=nn.Tanh)",
        )
    extra = {
        "sac": {"policy_kwargs": "dict(net_arch=[16, 16])"},
        "tqc": {"policy_kwargs": "dict(net_arch=[16, 16], n_quantiles=5)", "top_quantiles_to_drop_per_net": 1},
        "crossq": {"policy_kwargs": "dict(net_arch=dict(pi=[16, 16], qf=[32, 32]))", "policy_delay": 2},
        "sbx-sac": {"policy_kwargs": "dict(net_arch=[16, 16])"},
    }[algo]
    return tiny_config(
        f"{algo}.yml",
        n_envs=1,
        n_timesteps=300,
        normalize="{'norm_obs': True, 'norm_reward': False}",
        n_steps=None,
        n_epochs=None,
        learning_starts=100,
        batch_size=32,
        train_freq=8,
        gradient_steps=2,
        **extra,
    )


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac", "tqc", "crossq", "sbx-sac"])
def test_train_writes_every_artefact(tmp_path, tiny_config, env, algo):
    from agents.training.train import train

    if algo == "sbx-sac":
        pytest.importorskip("sbx")
    run = train(
        algo,
        _small_config(tiny_config, algo),
        seed=1,
        out=tmp_path / "run",
        eval_freq=128,
        eval_episodes=2,
        checkpoint_freq=128,
        progress_bar=False,
    )
    for name in ("model.zip", "vecnormalize.npz", "config.yml", "evaluations.npz", "training_curves.png"):
        assert (run / name).is_file(), name
    assert not list(run.rglob("*.pkl"))  # nothing a loader would have to unpickle
    assert json.loads((run / "status.json").read_text())["state"] == "completed"
    # a JAX learner's actor as plain arrays, in the run, each checkpoint and best/
    saved = {"model.zip", "vecnormalize.npz", "config.yml"} | ({"actor.npz"} if algo == "sbx-sac" else set())
    assert set(json.loads((run / "checksums.json").read_text())) == saved
    if algo == "sbx-sac":
        assert all((folder / "actor.npz").is_file() for folder in [run / "best", *(run / "checkpoints").iterdir()])
    assert any((run / "checkpoints").iterdir()) and any((run / "tb").iterdir()) and (run / "best").is_dir()
    resolved = yaml.safe_load((run / "config.yml").read_text())
    # independent: the requested n_timesteps
    assert resolved["algo"] == algo and resolved["seed"] == 1 and resolved["total_timesteps"] >= 256
    ctl = make_controller(f"{algo}:{run}")
    obs, _ = env.reset(seed=0)
    ctl.reset(env.unwrapped.config)
    assert ctl.act(obs).shape == (1,)


@pytest.mark.slow
def test_resume_continues_the_run(tmp_path, tiny_config):
    from agents.training.train import train

    cfg = _small_config(tiny_config, "ppo")
    run = train("ppo", cfg, timesteps=128, out=tmp_path / "run", eval_freq=10_000, progress_bar=False)
    first = yaml.safe_load((run / "config.yml").read_text())["total_timesteps"]
    train("ppo", None, timesteps=first + 128, resume=run, eval_freq=10_000, progress_bar=False)  # the new total
    resolved = yaml.safe_load((run / "config.yml").read_text())
    assert resolved["total_timesteps"] >= first + 128  # independent: the requested total
    assert [h["resumed"] for h in resolved["history"]] == [False, True]


@pytest.mark.parametrize("kind", ["native", "dummy", pytest.param("subproc", marks=pytest.mark.slow)])
def test_train_vec_env_choices(tmp_path, tiny_config, kind):
    """``--vec-env`` builds the chosen VecEnv kind, wrapped by VecNormalize as the config says."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    from agents.training.train import main
    from agents.training.vec_envs import make_envs
    from rover_soil_env.sb3 import RoverSoilVecEnv

    venv = make_envs(2, 0, {}, vec_env=kind)
    inner = venv.venv if isinstance(venv, VecMonitor) else venv
    assert isinstance(inner, {"native": RoverSoilVecEnv, "dummy": DummyVecEnv, "subproc": SubprocVecEnv}[kind])
    assert venv.reset().shape == (2, 7)
    venv.close()
    cfg = tiny_config(n_timesteps=32)
    args = ["--algo", "ppo", "--config", str(cfg), "--out", str(tmp_path / "run"), "--vec-env", kind]
    assert main([*args, "--eval-freq", "32", "--eval-episodes", "2", "--checkpoint-freq", "1000", "--no-progress"]) == 0
    assert (tmp_path / "run" / "model.zip").is_file() and (tmp_path / "run" / "vecnormalize.npz").is_file()
    with pytest.raises(ConfigError, match="vec-env"):
        make_envs(2, 0, {}, vec_env="ray")


def test_train_cli_reports_config_errors(root, tmp_path):
    bad = _write(tmp_path, "RoverSoilDrop-v0:\n  n_timesteps: 10\n  policy: MlpPolicy\n  verbose: 1\n")
    proc = subprocess.run(
        [sys.executable, "-m", "agents.training.train", "--algo", "ppo", "--config", str(bad), "--no-progress"],
        capture_output=True,
        text=True,
        cwd=root,
    )
    assert proc.returncode != 0 and "key 'verbose'" in proc.stderr and str(bad) in proc.stderr


QUIET = {"eval_freq": 10_000, "checkpoint_freq": 10_000, "progress_bar": False}


class _InterruptAt(BaseCallback):
    """Sends SIGINT to this process once ``steps`` timesteps are done (as Ctrl-C would)."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps, self.sent = steps, False

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.steps and not self.sent:
            self.sent = True
            os.kill(os.getpid(), signal.SIGINT)
        return True


def _interrupted_run(tmp_path: Path, tiny_config) -> Path:
    """A PPO run of 256 timesteps (the config, ``tmp_path / "ppo.yml"``, says 1024) interrupted by SIGINT at 64.

    The config's rollouts are 2 x 16 = 32 steps: every budget below is a multiple of 32.
    """
    from agents.training.train import train

    run = train(
        "ppo",
        tiny_config(n_timesteps=1024),
        timesteps=256,
        out=tmp_path / "run",
        extra_callbacks=[_InterruptAt(64)],
        **QUIET,
    )
    assert json.loads((run / "status.json").read_text())["state"] == "interrupted"
    # independent: SIGINT sent at 64 steps; rollouts of 32 steps end at the next step
    assert yaml.safe_load((run / "config.yml").read_text())["total_timesteps"] == 64
    return run


def test_resume_trains_on_to_the_runs_total_not_that_many_more(tmp_path, tiny_config):
    from agents.training.train import train

    run = _interrupted_run(tmp_path, tiny_config)
    train("ppo", None, resume=run, **QUIET)
    resolved = yaml.safe_load((run / "config.yml").read_text())
    # independent: the run's own total (--timesteps 256), not 64 + 256 nor 64 + n_timesteps 1024 of the config
    assert resolved["total_timesteps"] == 256
    assert [h["state"] for h in resolved["history"]] == ["interrupted", "completed"]
    with pytest.raises(ConfigError, match="256 of its 256 timesteps.*--timesteps"):
        train("ppo", None, resume=run, **QUIET)
    train("ppo", None, timesteps=320, resume=run, **QUIET)  # --timesteps on resume: the new total
    # independent: the requested total of 320 (a multiple of the 32-step rollout)
    assert yaml.safe_load((run / "config.yml").read_text())["total_timesteps"] == 320


def test_resume_cli_reads_the_algorithm_and_records_resumed_from(tmp_path, tiny_config, capsys):
    from agents.training.train import main

    run = _interrupted_run(tmp_path, tiny_config)
    quiet = ["--eval-freq", "10000", "--checkpoint-freq", "10000", "--no-progress"]
    assert main(["--algo", "sac", "--resume", str(run), *quiet]) == 2  # bad input: one line, exit 2
    err = capsys.readouterr().err
    assert re.search("^error: .*'sac' conflicts .* 'ppo'", err, re.M), err  # progress lines may precede it
    assert main(["--resume", str(run), *quiet]) == 0  # no --algo: the run's
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["state"] == "completed" and summary["resumed_from"] == str(run)
    assert summary["timesteps"] == 256  # independent: the run's total (--timesteps 256 of the first session)
    assert json.loads((run / "status.json").read_text())["resumed_from"] == str(run)
    assert main(["--algo", "ppo", "--resume", str(run), "--timesteps", "288", *quiet]) == 0  # --algo that agrees
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["timesteps"] == 288  # independent: requested
    code = None
    try:
        code = main(["--config", str(tmp_path / "ppo.yml"), "--out", str(tmp_path / "new"), *quiet])
    except SystemExit as exc:  # argparse's own errors exit 2
        code = exc.code
    assert code == 2 and "--algo" in capsys.readouterr().err


def test_best_model_is_saved_with_its_normalisation(tmp_path, tiny_config):
    from agents.training.normalization import load_normalization
    from agents.training.train import train

    every_64 = {"eval_freq": 64, "eval_episodes": 2, "checkpoint_freq": 64, "progress_bar": False}
    run = train("ppo", tiny_config(n_timesteps=1024), timesteps=256, out=tmp_path / "run", **every_64)
    best = run / "best"
    assert (best / "best_model.zip").is_file() and (best / "vecnormalize.npz").is_file()
    with np.load(run / "evaluations.npz") as ev:
        step = int(ev["timesteps"][int(np.argmax(ev["results"].mean(axis=1)))])  # EvalCallback keeps the first best
    saved = load_normalization(best, 7, required=True)
    at_that_step = load_normalization(run / "checkpoints" / str(step), 7, required=True)
    final = load_normalization(run, 7, required=True)
    assert saved is not None and at_that_step is not None and final is not None
    # independent: the training env's statistics at the step of the best evaluation (its checkpoint's)
    np.testing.assert_array_equal(saved.obs_mean, at_that_step.obs_mean)
    np.testing.assert_array_equal(saved.obs_var, at_that_step.obs_var)
    assert saved.obs_count == at_that_step.obs_count
    if step != 256:
        assert saved.obs_count < final.obs_count  # independent: fewer observations seen than at the end
    policy = load_policy(best)
    assert policy.normalization is not None and policy.normalization.obs_count == saved.obs_count
    assert policy.predict(np.zeros(7, dtype=np.float32)).shape == (1,)
    for name in ("vecnormalize.npz", "config.yml", "checksums.json"):  # best/ of a run trained before the fix
        (best / name).unlink(missing_ok=True)
    with pytest.raises(ValueError, match="normalis.*vecnormalize.npz"):
        load_policy(best)


@pytest.mark.slow
def test_an_sbx_run_resumes_only_when_its_pickle_is_trusted(tmp_path, tiny_config):
    """SBX keeps its networks and optimisers only inside model.zip's pickle: --resume refuses it unless trusted."""
    pytest.importorskip("sbx")
    from agents.files import UnsafeFileError
    from agents.training.train import train

    cfg = _small_config(tiny_config, "sbx-sac")
    run = train("sbx-sac", cfg, timesteps=200, out=tmp_path / "run", eval_freq=10_000, progress_bar=False)
    with pytest.raises(UnsafeFileError, match=r"'policy'.*SBX-SAC keeps its networks.*--trust-pickle"):
        train(None, None, timesteps=400, resume=run, eval_freq=10_000, progress_bar=False)
    with pytest.warns(UserWarning):
        train(None, None, timesteps=400, resume=run, eval_freq=10_000, progress_bar=False, trust_pickle=True)
    assert yaml.safe_load((run / "config.yml").read_text())["total_timesteps"] >= 400
