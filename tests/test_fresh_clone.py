"""Findings of the fresh-clone audit (training, resuming, loading, the zoo): each has a test."""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import rover_soil_env  # noqa: F401

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

from agents.training.loading import model_path  # noqa: E402
from agents.training.policies import (
    POLICY_DIR,
    load_policy,
    make_controller,  # noqa: E402
)
from agents.training.schema import ConfigError  # noqa: E402

ENV_ID = rover_soil_env.ENV_ID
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


# --------------------------------------------------------------------------------------
# 1. --resume reads the algorithm and the remaining budget from the run
# --------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------
# 2. an RL-Zoo run folder with its best model
# --------------------------------------------------------------------------------------


def test_zoo_run_folder_with_a_best_model_loads_the_final_model(tmp_path, env):
    run = tmp_path / "logs" / "ppo" / f"{ENV_ID}_1"
    shutil.copytree(POLICY_DIR / "zoo" / "ppo" / f"{ENV_ID}_1", run)
    shutil.copy2(run / f"{ENV_ID}.zip", run / "best_model.zip")  # as rl_zoo3.train leaves it with evaluations on
    assert model_path(run) == run / f"{ENV_ID}.zip"
    with pytest.warns(UserWarning, match="trust_pickle"):
        ctl = make_controller(f"ppo:{run}", trust_pickle=True)
    obs, _ = env.reset(seed=0)
    ctl.reset(env.unwrapped.config)
    assert ctl.act(obs).shape == (1,)
    other = tmp_path / "two"
    other.mkdir()
    for name in ("a.zip", "b.zip"):
        shutil.copy2(run / f"{ENV_ID}.zip", other / name)
    with pytest.raises(ValueError, match=rf"model.zip.*{ENV_ID}.zip.*a.zip.*b.zip"):
        model_path(other)


# --------------------------------------------------------------------------------------
# 3. best/ carries its normalisation
# --------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------
# 4. every shipped policy loads by name
# --------------------------------------------------------------------------------------

SHIPPED = sorted(p.name for p in POLICY_DIR.iterdir() if (p / "model.zip").is_file())


def test_the_readmes_shipped_policies_are_all_in_the_package():
    assert {"ppo", "sac", "ppo-undamped", "sac-undamped"} <= set(SHIPPED)  # independent: docs/training.md


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_policy_loads_by_name(name):
    policy = load_policy(name)
    assert policy.shipped and policy.run_dir == POLICY_DIR / name
    assert policy.algo == yaml.safe_load((POLICY_DIR / name / "config.yml").read_text())["algo"]
    assert policy.normalization is not None  # every shipped config normalises
    damping = 0.0 if name.endswith("-undamped") else 0.3  # independent: docs/training.md (damping 0 / 0.3)
    assert policy.config.damping_ratio == damping
    env = gym.make(ENV_ID, damping_ratio=damping)
    obs, _ = env.reset(seed=0)
    policy.check_env(env.unwrapped.config)
    assert policy.predict(obs).shape == (1,)
    assert load_policy(POLICY_DIR / name).shipped  # by path too: its checksums are then required


@pytest.mark.parametrize("name", SHIPPED)
def test_the_policy_built_to_act_gives_the_full_models_actions(name):
    """load_policy builds only SB3's policy network (no optimizer); its actions are those of the
    whole algorithm that load_model (training's loader) returns, on normalised observations."""
    from agents.training.loading import load_model

    policy = load_policy(name)
    full = load_model(policy.algo, policy.run_dir, policy.config, device="cpu")
    assert type(policy.model) is type(full.policy)
    obs = np.random.default_rng(7).normal(0.0, 2.0, size=(2000, full.observation_space.shape[0])).astype(np.float32)
    expected, _ = full.predict(policy.normalization.normalize_obs(obs), deterministic=True)
    # independent: the same network on the same inputs; round-off (measured here: identical, 0.0)
    np.testing.assert_allclose(policy.predict(obs), expected, rtol=0, atol=1e-6)
    optimizer = policy.model.actor.optimizer if policy.algo == "sac" else policy.model.optimizer
    with pytest.raises(RuntimeError, match="cannot train"):
        optimizer.step()


def test_loading_a_policy_to_act_does_not_import_the_compiler():
    """Any torch optimizer imports torch._dynamo (2-4 s here, a fifth of the main job's time)."""
    code = "import sys; from agents import load_policy; load_policy('ppo'); print('torch._dynamo' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "False"


# --------------------------------------------------------------------------------------
# 5. the zoo's videos are written under the current directory, never into the package
# --------------------------------------------------------------------------------------


def _output_folder(argv: list[str]) -> str | None:
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("-o", "--output-folder")
    return parser.parse_known_args(argv)[0].output_folder


@pytest.mark.parametrize("script", ["record_video", "record_training"])
def test_zoo_video_scripts_write_under_the_current_directory(tmp_path, monkeypatch, script):
    pytest.importorskip("rl_zoo3")
    from rover_soil_env import zoo

    runs: list[list[str]] = []
    monkeypatch.setattr(zoo.runpy, "run_module", lambda name, **kwargs: runs.append(list(sys.argv)))
    monkeypatch.setattr(sys, "argv", list(sys.argv))  # main() sets sys.argv for the zoo script
    monkeypatch.chdir(tmp_path)
    args = [script, "--algo", "sac", "--env", ENV_ID, "-f", str(POLICY_DIR / "zoo"), "-n", "50"]
    assert zoo.main(args) == 0
    out = _output_folder(runs[-1])
    assert out is not None and Path(out).resolve().is_relative_to(tmp_path.resolve())
    assert zoo.main([*args, "-o", str(tmp_path / "mine")]) == 0  # a given folder is kept
    assert _output_folder(runs[-1]) == str(tmp_path / "mine")
    for inside in (POLICY_DIR / "zoo" / "videos", Path(rover_soil_env.__file__).parent / "videos"):
        with pytest.raises(SystemExit, match="inside the installed package"):
            zoo.main([*args, "--output-folder", str(inside)])
    assert len(runs) == 2


@pytest.mark.slow
def test_zoo_record_video_leaves_the_package_untouched(root, tmp_path):
    pytest.importorskip("rl_zoo3")
    zoo = POLICY_DIR / "zoo"
    before = set(zoo.rglob("*"))
    video = [sys.executable, "-m", "rover_soil_env.zoo", "record_video", "--algo", "sac", "--env", ENV_ID]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}  # this tree
    try:
        proc = subprocess.run(
            [*video, "-f", str(zoo), "-n", "50"], capture_output=True, text=True, cwd=tmp_path, timeout=600, env=env
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert list((tmp_path / "videos").rglob("*.mp4"))
        assert set(zoo.rglob("*")) == before
    finally:  # a failing run must not leave its videos in the package
        for path in sorted(set(zoo.rglob("*")) - before, reverse=True):
            shutil.rmtree(path) if path.is_dir() else path.unlink()


# --------------------------------------------------------------------------------------
# 6. the zoo's output folder is git-ignored
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", [f"logs/ppo/{ENV_ID}_1/{ENV_ID}.zip", "runs/ppo-1/model.zip", "videos/a.mp4"])
def test_output_folders_are_git_ignored(root, path):
    git = shutil.which("git")
    if git is None or not (root / ".gitignore").is_file():
        pytest.skip("not a git checkout")
    proc = subprocess.run([git, "check-ignore", "-q", "--no-index", path], cwd=root, capture_output=True, text=True)
    assert proc.returncode == 0, f"{path} is not ignored by .gitignore ({proc.stderr.strip()})"
