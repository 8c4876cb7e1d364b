"""Sweeps on Ray Tune (agents.studies.sweep, ``rover-soil sweep``) on a local Ray."""

from __future__ import annotations

import csv
import glob
import hashlib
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
from conftest import ROOT, _kill_all, _still_running, _tree
from conftest import TINY_SWEEP as TINY

pytest.importorskip("stable_baselines3")
pytest.importorskip("rliable")


def _driver(args: list[str], log: Path, **env: str) -> subprocess.Popen:
    """``python -m agents.studies.sweep ARGS`` in a session of its own (its Ray processes with it)."""
    environ = {**os.environ, "PYTHONPATH": str(ROOT), **env}
    return subprocess.Popen(
        [sys.executable, "-m", "agents.studies.sweep", *args],
        cwd=ROOT,
        env=environ,
        stdout=log.open("w"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def _end_session(proc: subprocess.Popen) -> None:
    """Kill what is left of the driver's session (a safety net: the reaper ends Ray's processes)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def _rows(study: Path) -> list[dict[str, str]]:
    return list(csv.DictReader((study / "results.csv").open()))


def _tune_statuses(study: Path) -> list[str]:
    states = sorted(glob.glob(str(study / "tiny" / "experiment_state-*.json")))
    if not states:
        return []
    try:
        doc = json.loads(Path(states[-1]).read_text())
    except json.JSONDecodeError:  # a write under way
        return []
    return [json.loads(t[0])["status"] for t in doc["trial_data"]]


@pytest.mark.slow
def test_two_trial_sweep_retries_a_crash_from_its_checkpoint_and_writes_the_report(tmp_path):
    """Each trial crashes once after its first report (1,024 of 2,048 steps) and is retried by
    Tune (failure.max_failures 1) from that checkpoint: it trains 2,048 steps in all, not 3,072."""
    study = tmp_path / "study"
    log = tmp_path / "sweep.log"
    proc = _driver(
        ["--config", str(TINY), "--out", str(study), "--cpus", "2"], log, ROVER_SOIL_SWEEP_FAIL_ONCE=str(tmp_path / "f")
    )
    try:
        assert proc.wait(timeout=600) == 0, log.read_text()[-4000:]
    finally:
        _end_session(proc)
    rows = _rows(study)
    assert [r["status"] for r in rows] == ["TERMINATED", "TERMINATED"], rows
    # independent: sweep_tiny.yml's 2,048 timesteps, and one retry per trial (failure.max_failures 1)
    assert [r["attempts"] for r in rows] == ["2", "2"] and [r["timesteps"] for r in rows] == ["2048", "2048"]
    assert all("injected failure" in r["error"] for r in rows)
    for row in rows:
        run = study / "trials" / row["trial"]
        resolved = yaml.safe_load((run / "config.yml").read_text())
        assert resolved["total_timesteps"] == 2048 and [h["resumed"] for h in resolved["history"]] == [False, True]
        with np.load(run / "evaluations.npz") as ev:
            assert list(ev["timesteps"]) == [1024, 2048]  # independent: eval_freq 1024 of sweep_tiny.yml
        assert 0.0 <= float(row["heldout_success_rate"]) <= 1.0  # independent: a rate
        summary = json.loads((run / "heldout" / "summary.json").read_text())
        assert summary["scenarios"] == 20  # independent: sweep_tiny.yml
    for name in ("report.md", "configurations.csv", "learning_curves.png", "performance_profiles.png"):
        assert (study / "report" / name).is_file(), name
    assert "| ppo | 2 |" in (study / "report" / "report.md").read_text()
    # a trial folder is a training run folder: the evaluator loads it
    from agents.evaluation.evaluate import run_evaluation

    result = run_evaluation([f"ppo:{study / 'trials' / rows[0]['trial']}"], scenarios=5, seed=1, progress=False)
    assert len(next(iter(result.per_scenario.values()))) == 5  # independent: the 5 scenarios asked for


def _fingerprint(run: Path) -> dict[str, str]:
    return {
        name: hashlib.sha256((run / name).read_bytes()).hexdigest()
        for name in ("model.zip", "config.yml", "evaluations.npz", "status.json")
    } | {"mtime": str((run / "model.zip").stat().st_mtime_ns)}


@pytest.mark.slow
def test_killed_sweep_resumes_without_rerunning_the_finished_trial(tmp_path):
    """SIGKILL of the driver once Tune records the first trial TERMINATED: every process of its
    Ray instance ends (the reaper); --resume finishes the second trial and leaves the first as it
    was (same files, one attempt)."""
    study = tmp_path / "study"
    proc = _driver(["--config", str(TINY), "--out", str(study), "--cpus", "2", "--no-report"], tmp_path / "a.log")
    try:
        deadline = time.monotonic() + 400  # independent: a hang guard, far above one trial of 2,048 steps
        while "TERMINATED" not in _tune_statuses(study):
            assert proc.poll() is None and time.monotonic() < deadline, (tmp_path / "a.log").read_text()[-4000:]
            time.sleep(0.3)
        tree = _tree(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        # before _end_session's killpg: the reaper ended them
        # independent: 30 s, a margin over the reaper's 3 s grace (GRACE_S)
        left = _still_running(tree, 30)
    finally:
        _end_session(proc)
    # regression value (measured here: 9 processes below a driver of an embedded Ray instance that ran one task)
    assert len(tree) > 5 and not left, (left, (tmp_path / "a.log").read_text()[-4000:])
    assert _tune_statuses(study).count("TERMINATED") == 1  # the second trial was cut off
    records = sorted((study / "records").glob("*.json"))
    first = json.loads(records[0].read_text())
    assert first.get("final") and len(first["attempts"]) == 1
    before = _fingerprint(study / "trials" / first["trial"])

    proc = _driver(["--resume", str(study), "--cpus", "2", "--no-report"], tmp_path / "b.log")
    try:
        assert proc.wait(timeout=600) == 0, (tmp_path / "b.log").read_text()[-4000:]
    finally:
        _end_session(proc)
    rows = _rows(study)
    assert [r["status"] for r in rows] == ["TERMINATED", "TERMINATED"], rows
    assert rows[0]["attempts"] == "1"  # the finished trial did not run again
    assert _fingerprint(study / "trials" / first["trial"]) == before
    (second_path,) = [p for p in sorted((study / "records").glob("*.json")) if p != records[0]]
    second = json.loads(second_path.read_text())
    assert [a["outcome"] for a in second["attempts"]][-1] == "completed"
    resolved = yaml.safe_load((study / "trials" / second["trial"] / "config.yml").read_text())
    assert resolved["total_timesteps"] == 2048  # independent: sweep_tiny.yml


def test_embedded_ray_runs_trials_at_the_drivers_priority():
    """Ray's default worker niceness (15) starved trials next to other work; the embedded instance uses 0."""
    code = (
        "import os, ray\n"
        "from agents.studies.sweep import _init_ray\n"
        "_init_ray(None, 1)\n"
        "print('nice', ray.get(ray.remote(lambda: os.nice(0)).remote()))\n"
        "ray.shutdown()\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "RAY_worker_niceness"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "nice 0" in proc.stdout  # independent: the driver's own niceness, 0 for an un-niced pytest


def test_embedded_ray_dies_with_a_killed_driver(tmp_path):
    """SIGKILL of a driver (not of its process group) that started an embedded Ray instance:
    every process below it ends, the agents that Ray 2.61 leaks included (agents.studies.ray_reaper)."""
    if os.name != "posix":
        pytest.skip("the reaper is POSIX only")
    import select

    code = (
        "import os, time, ray\n"
        "from agents.studies.sweep import _init_ray\n"
        "_init_ray(None, 1)\n"
        "ray.get(ray.remote(lambda: os.getpid()).remote())\n"
        "print('ready', flush=True)\n"
        "time.sleep(600)\n"
    )
    log = tmp_path / "driver.log"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-c", code], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=log.open("w"), text=True
    )
    tree: list = []
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 300
        line = "start"
        while line and line.strip() != "ready":  # after "Ray dashboard: ..."; "" at end of file
            readable, _, _ = select.select([proc.stdout], [], [], max(0.0, deadline - time.monotonic()))
            assert readable, log.read_text()[-4000:]
            line = proc.stdout.readline()
        assert line.strip() == "ready", log.read_text()[-4000:]
        tree = _tree(proc.pid)
        names = " ".join(p.name() for p in tree)
        assert "raylet" in names and "gcs_server" in names, names
        os.kill(proc.pid, signal.SIGKILL)  # the driver alone: its children are not signalled
        proc.wait()
        left = _still_running(tree, 20)  # independent: a margin over the reaper's 3 s grace (GRACE_S)
        assert not left, f"still running 20 s after the driver's SIGKILL: {left}"
    finally:
        _kill_all(tree)
        proc.kill()
        proc.wait()
