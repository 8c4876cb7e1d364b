"""Run folders as units (agents.training.runs, issue 20): checkpoints survive SIGKILL at any step, a resume keeps its
state, one process writes a run folder at a time, and an interrupted or failed run is marked and resumable."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT

pytest.importorskip("stable_baselines3")

import rover_soil_env
from agents.training.policies import load_policy

ENV_ID = rover_soil_env.ENV_ID


#: A child that trains with a checkpoint every 32 steps and SIGKILLs itself in the middle of the
#: second checkpoint's save, right after the named file is written.
_KILL_MID_CHECKPOINT = """
import os, signal, sys
from pathlib import Path

import agents.training.runs as runs
from agents.training.train import train

config, out, after = sys.argv[1], sys.argv[2], sys.argv[3]
saves = {"n": 0}


def second_checkpoint(path) -> bool:
    return "checkpoints" in str(path) and saves["n"] >= 2


real_save_state = runs.save_state


def save_state(folder, *args, **kwargs):
    if "checkpoints" in str(folder):
        saves["n"] += 1
    return real_save_state(folder, *args, **kwargs)


def killing(fn, name=None):
    def wrapped(path, *args, **kwargs):
        out = fn(path, *args, **kwargs)
        if second_checkpoint(path) and (name is None or Path(path).name == name):
            os.kill(os.getpid(), signal.SIGKILL)
        return out

    return wrapped


runs.save_state = save_state
if after == "model.zip":
    runs.atomic_save = killing(runs.atomic_save, "model.zip")
elif after == "vecnormalize.npz":
    runs.save_normalization = killing(runs.save_normalization)
elif after == "config.yml":
    runs.atomic_write_text = killing(runs.atomic_write_text, "config.yml")
elif after == "checksums.json":
    runs.write_checksums = killing(runs.write_checksums)
elif after == "status.json":
    runs.write_status = killing(runs.write_status)
train("ppo", config, timesteps=256, out=out, eval_freq=10_000, checkpoint_freq=32, progress_bar=False)
"""


@pytest.mark.parametrize("after", ["model.zip", "vecnormalize.npz", "config.yml", "checksums.json", "status.json"])
def test_sigkill_at_each_step_of_a_checkpoint_save_leaves_a_resumable_run(root, tmp_path, tiny_config, after):
    """Killed after the model, the statistics, the config, the checksums or the status of checkpoint 2:
    ``--resume`` continues from checkpoint 1 (the newest complete one) and completes."""
    from agents.training.runs import latest_checkpoint
    from agents.training.train import train

    run = tmp_path / "run"
    script = tmp_path / "child.py"
    script.write_text(_KILL_MID_CHECKPOINT)
    done = subprocess.run(
        [sys.executable, str(script), str(tiny_config()), str(run), after],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(root)},
        timeout=600,
    )
    assert done.returncode == -signal.SIGKILL, done.stderr[-3000:]
    partial = sorted((run / "checkpoints").iterdir())
    killed = [p for p in partial if p.name.startswith(".partial-")]
    assert len(killed) == 1, partial  # the killed save, with the files up to `after`
    assert (killed[0] / after).is_file() and not (killed[0] / "COMPLETE").exists()
    newest = latest_checkpoint(run)
    assert newest is not None and newest.name == "32", [
        p.name for p in partial
    ]  # independent: the first checkpoint, at 32 steps
    train("ppo", None, resume=run, eval_freq=10_000, checkpoint_freq=10_000, progress_bar=False)
    status = json.loads((run / "status.json").read_text())
    assert status["state"] == "completed" and status["resumed_from"] == str(newest)
    assert yaml.safe_load((run / "config.yml").read_text())["total_timesteps"] == 256


def test_a_killed_resume_never_goes_back_further_than_the_state_it_resumed(root, tmp_path, tiny_config):
    """The audit's sequence: SIGINT at 96, --resume, SIGKILL during it: the next --resume starts
    from the 96-step state (saved as a checkpoint when the resume began), not an older checkpoint."""
    from agents.training.runs import latest_checkpoint

    run = tmp_path / "run"
    config = tiny_config()
    code = (
        "import os, signal, sys\n"
        "from stable_baselines3.common.callbacks import BaseCallback\n"
        "from agents.training.train import train\n"
        "class At(BaseCallback):\n"
        "    def __init__(self, steps, sig):\n"
        "        super().__init__(); self.steps, self.sig, self.sent = steps, sig, False\n"
        "    def _on_step(self):\n"
        "        if self.num_timesteps >= self.steps and not self.sent:\n"
        "            self.sent = True; os.kill(os.getpid(), self.sig)\n"
        "        return True\n"
        "steps, sig, resume = int(sys.argv[3]), getattr(signal, sys.argv[4]), sys.argv[5] == 'resume'\n"
        "train('ppo', None if resume else sys.argv[1], timesteps=None if resume else 512, out=sys.argv[2],\n"
        "      resume=sys.argv[2] if resume else None, eval_freq=10_000, checkpoint_freq=64,\n"
        "      progress_bar=False, extra_callbacks=[At(steps, sig)])\n"
    )
    env = {**os.environ, "PYTHONPATH": str(root)}

    def session(*args: str) -> subprocess.CompletedProcess:
        cmd = [sys.executable, "-c", code, str(config), str(run), *args]
        return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)

    first = session("96", "SIGINT", "new")
    assert first.returncode == 0, first.stderr[-3000:]
    assert yaml.safe_load((run / "config.yml").read_text())["total_timesteps"] == 96  # independent: 3 rollouts
    assert latest_checkpoint(run).name == "64"
    second = session("112", "SIGKILL", "resume")
    assert second.returncode == -signal.SIGKILL, second.stderr[-3000:]
    assert json.loads((run / "status.json").read_text())["state"] == "running"
    assert latest_checkpoint(run).name == "96"  # the state the killed resume started from


def test_one_writer_per_run_folder_and_force_or_resume_on_a_live_run_are_refused(root, tmp_path, tiny_config):
    """A live run holds an OS lock: a second `train --out`, `--force` and `--resume` are refused, naming its PID."""
    from agents.training.runs import RunLock
    from agents.training.schema import ConfigError
    from agents.training.train import train

    run = tmp_path / "run"
    config = tiny_config()
    train("ppo", config, timesteps=64, out=run, eval_freq=10_000, progress_bar=False)
    holder = subprocess.Popen(  # stands for a live run: the same lock a training process takes
        [
            sys.executable,
            "-c",
            "import sys, time\nfrom agents.training.runs import RunLock\n"
            "lock = RunLock(sys.argv[1]).acquire(); print('locked', flush=True); time.sleep(120)",
            str(run),
        ],
        env={**os.environ, "PYTHONPATH": str(root)},
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        for kwargs in ({}, {"force": True}, {"resume": run}):
            with pytest.raises(ConfigError, match=rf"in use by process {holder.pid}"):
                train("ppo", config, timesteps=128, out=run, eval_freq=10_000, progress_bar=False, **kwargs)
        assert json.loads((run / "status.json").read_text())["state"] == "completed"  # untouched
    finally:
        holder.kill()
        holder.wait()
    start = time.perf_counter()
    with RunLock(run):  # the OS released the dead holder's lock at once
        # independent: "at once", a margin for a loaded machine (measured here: 12 ms)
        assert time.perf_counter() - start < 5
    train("ppo", config, timesteps=128, out=run, eval_freq=10_000, progress_bar=False, force=True)
    assert json.loads((run / "status.json").read_text())["state"] == "completed"


def test_resume_keeps_the_evaluation_settings_and_a_changed_episode_count_is_padded(tmp_path, tiny_config):
    """The audit's case: trained with 2 evaluation episodes, resumed with the default: it used to fail
    at the first evaluation ("inhomogeneous shape") and mark the run failed."""
    import numpy as np

    from agents.training.train import train

    config = tiny_config()
    run = train("ppo", config, timesteps=64, out=tmp_path / "run", eval_freq=32, eval_episodes=2, progress_bar=False)
    train("ppo", None, resume=run, timesteps=128, progress_bar=False)  # eval settings: the run's
    doc = yaml.safe_load((run / "config.yml").read_text())
    assert (doc["eval_freq"], doc["eval_episodes"]) == (32, 2)
    with np.load(run / "evaluations.npz") as ev:
        assert ev["results"].shape == (4, 2) and np.isfinite(ev["results"]).all()  # independent: every 32 of 128
    train("ppo", None, resume=run, timesteps=192, eval_episodes=3, progress_bar=False)  # a change, on purpose
    assert json.loads((run / "status.json").read_text())["state"] == "completed"
    with np.load(run / "evaluations.npz") as ev:
        results = ev["results"]
    assert results.shape == (6, 3)
    assert np.isnan(results[:4, 2]).all() and np.isfinite(results[:4, :2]).all() and np.isfinite(results[4:]).all()


def _small_ppo(tiny_config) -> Path:
    """PPO on 2 envs with rollouts of 2 x 64 steps, a budget of 100,000 (cut short by each test)."""
    return tiny_config(n_timesteps=100_000, n_steps=64, batch_size=64, policy_kwargs=None)


@pytest.mark.slow
def test_sigint_saves_a_resumable_state_and_resume_appends_history(tmp_path, tiny_config):
    cfg, run = _small_ppo(tiny_config), tmp_path / "run"
    cmd = [sys.executable, "-m", "agents.training.train", "--algo", "ppo", "--config", str(cfg), "--out", str(run)]
    cmd += ["--eval-freq", "256", "--eval-episodes", "2", "--checkpoint-freq", "512", "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and not (run / "checkpoints").is_dir():
        time.sleep(0.5)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err[-2000:]
    assert json.loads((run / "status.json").read_text())["state"] == "interrupted"
    for name in ("model.zip", "config.yml", "vecnormalize.npz", "evaluations.npz", "checksums.json"):
        assert (run / name).is_file(), name
    before = np.load(run / "evaluations.npz")["timesteps"].tolist()
    steps = yaml.safe_load((run / "config.yml").read_text())["total_timesteps"]
    assert before and steps > 0  # independent: interrupted after the first checkpoint (the loop above waits for it)
    cmd = [
        sys.executable,
        "-m",
        "agents.training.train",
        "--algo",
        "ppo",
        "--resume",
        str(run),
        "--timesteps",
        str(steps + 512),
    ]
    cmd += ["--eval-freq", "256", "--eval-episodes", "2", "--no-progress"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    after = np.load(run / "evaluations.npz")["timesteps"].tolist()
    # independent: the resume trains 512 steps more with an evaluation every 256: appended, not overwritten
    assert after[: len(before)] == before and len(after) > len(before)
    assert json.loads((run / "status.json").read_text())["state"] == "completed"
    history = yaml.safe_load((run / "config.yml").read_text())["history"]
    assert [h["state"] for h in history] == ["interrupted", "completed"]


@pytest.mark.slow
def test_resume_from_the_latest_checkpoint_and_failed_runs_marked(tmp_path, tiny_config, monkeypatch):
    from agents.training import runs
    from agents.training.schema import ConfigError
    from agents.training.train import train

    cfg, run = _small_ppo(tiny_config), tmp_path / "run"
    original = runs.RunCheckpoint._on_step
    calls = {"n": 0}

    def fail_after_a_checkpoint(self):
        keep = original(self)
        if runs.latest_checkpoint(self.run) is not None:
            calls["n"] += 1
            raise RuntimeError("simulated crash")
        return keep

    monkeypatch.setattr(runs.RunCheckpoint, "_on_step", fail_after_a_checkpoint)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train(
            "ppo", cfg, timesteps=4096, out=run, eval_freq=256, eval_episodes=2, checkpoint_freq=256, progress_bar=False
        )
    status = json.loads((run / "status.json").read_text())
    assert status["state"] == "failed" and "simulated crash" in status["error"]
    assert not (run / "model.zip").exists()
    with pytest.raises(ValueError, match="failed"):
        load_policy(run)
    monkeypatch.setattr(runs.RunCheckpoint, "_on_step", original)
    with pytest.raises(ConfigError, match="already holds a run"):
        train("ppo", cfg, timesteps=256, out=run, progress_bar=False)
    train("ppo", None, timesteps=512, resume=run, eval_freq=256, eval_episodes=2, progress_bar=False)  # new total
    assert json.loads((run / "status.json").read_text())["state"] == "completed"
    assert (run / "model.zip").is_file()
    train("ppo", cfg, timesteps=128, out=run, eval_freq=10_000, progress_bar=False, force=True)
    assert not (run / "checkpoints").exists() or not list((run / "checkpoints").iterdir())
