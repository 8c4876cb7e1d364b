"""Sweeps on Ray Tune (``rover-soil sweep``) and their statistics (``rover-soil sweep-report``)."""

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
from conftest import ROOT

pytest.importorskip("stable_baselines3")
pytest.importorskip("rliable")

from agents.studies.config import SweepConfig, load_sweep_config  # noqa: E402
from agents.studies.report import interval_estimates, mean_and_iqm, write_report  # noqa: E402
from agents.training.schema import ConfigError  # noqa: E402

TINY = ROOT / "tests" / "data" / "sweep_tiny.yml"

GOOD = """\
seeds: 2
algorithms:
  ppo: {config: ppo, timesteps: 4096, eval_freq: 1024}
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "study.yml"
    path.write_text(text)
    return path


def test_shipped_and_tiny_sweep_files_load():
    cfg = load_sweep_config("configs/sweep.yml")
    # independent (below): the values written in configs/sweep.yml and tests/data/sweep_tiny.yml
    assert sorted(cfg.algorithms) == ["ppo", "sac"] and cfg.seeds == [0, 1, 2, 3, 4]
    assert cfg.env_space == {"damping_ratio": {"grid": [0.3, 0.0]}}
    assert cfg.scenarios == 200 and cfg.eval_seed == 2024
    again = SweepConfig.from_json(json.loads(json.dumps(cfg.to_json())))  # study.json round trip
    assert again == cfg
    assert load_sweep_config(TINY).seeds == [0, 1]


@pytest.mark.parametrize(
    ("text", "key", "detail"),
    [
        (GOOD + "seed: 3\n", "seed", "allowed"),
        (GOOD.replace("ppo: {", "a2c: {"), "algorithms.a2c", "allowed: ['ppo', 'sac']"),
        (GOOD + "search_space: {hyperparameters: {ppo: {buffer_size: {grid: [100]}}}}\n", "buffer_size", "ppo"),
        (
            GOOD + "search_space: {hyperparameters: {ppo: {learning_rate: {grid: [0.001, 2.0]}}}}\n",
            "search_space.hyperparameters.ppo.learning_rate.grid",
            "(0, 1]",
        ),
        (
            GOOD + "search_space: {hyperparameters: {ppo: {gamma: {normal: [0.9, 0.1]}}}}\n",
            "search_space.hyperparameters.ppo.gamma",
            "grid",
        ),
        (
            GOOD
            + "search: {algorithm: random}\nsearch_space: {hyperparameters: {ppo: {learning_rate: {loguniform: [0, 0.1]}}}}\n",
            "loguniform",
            "low > 0",
        ),
        (
            GOOD + "search_space: {hyperparameters: {ppo: {gamma: {uniform: [0.9, 0.99]}}}}\n",
            "search_space.hyperparameters.ppo.gamma",
            "'random' or 'optuna'",
        ),
        (GOOD.replace("eval_freq: 1024", "eval_freq: 9000"), "algorithms.ppo.eval_freq", "at most timesteps = 4096"),
        (GOOD.replace("timesteps: 4096", "timesteps: -5"), "algorithms.ppo.timesteps", "integer in [1, 10000000000]"),
        (GOOD + "search_space: {env_kwargs: {dampin: {grid: [0.3]}}}\n", "search_space.env_kwargs.dampin", "allowed"),
        (GOOD + "search_space: {env_kwargs: {damping_ratio: {grid: [0.3, -1.0]}}}\n", "damping_ratio", "-1"),
        (GOOD + "search: {algorithm: optuna}\n", "seeds", "seeds: 1"),
        (GOOD + "search: {algorithm: bayes}\n", "search.algorithm", "['grid', 'random', 'optuna']"),
        (GOOD + "failure: {max_failures: -1}\n", "failure.max_failures", "[0, 1000]"),
        (GOOD + "resources: {cpus_per_trial: 0}\n", "resources.cpus_per_trial", "[1, 1024]"),
        (GOOD + "scheduler: {type: pbt}\n", "scheduler.type", "'asha'"),
        (GOOD + "evaluation: {scenarios: 0}\n", "evaluation.scenarios", "[1, 1e+06]"),
        (GOOD + "evaluation: {baselines: [oracle]}\n", "evaluation.baselines", "pump"),
        (
            GOOD + "search_space: {hyperparameters: {ppo: {batch_size: {grid: [64, 100000]}}}}\n",
            "batch_size",
            "n_steps * n_envs",
        ),
        (GOOD.replace("config: ppo", "config: nosuch.yml"), "algorithms.ppo.config", "does not exist"),
    ],
)
def test_bad_sweep_file_names_file_and_key(tmp_path, text, key, detail):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_sweep_config(path)
    message = str(info.value)
    assert str(path) in message and key in message and detail in message, message


def test_sweep_cli_reports_a_bad_file(tmp_path):
    path = _write(tmp_path, GOOD + "seeds: 0\n")
    proc = subprocess.run(
        [sys.executable, "-m", "agents.cli", "sweep", "--config", str(path), "--out", str(tmp_path / "s")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert proc.returncode != 0
    assert "error:" in proc.stderr and str(path) in proc.stderr and "'seeds'" in proc.stderr, proc.stderr[-2000:]
    assert not (tmp_path / "s").exists()  # nothing started


def test_bootstrap_interval_matches_scipy():
    """rliable's stratified percentile bootstrap of one task is scipy's percentile bootstrap.

    The two libraries draw different resamples, so the endpoints agree up to Monte-Carlo error:
    for B resamples the standard error of the 2.5 % quantile is sqrt(p (1 - p) / B) / f(q), with
    f the density of the bootstrap distribution there. For this sample (n = 20, s ~ 1, so the
    bootstrap distribution of the mean has sd ~ 0.22 and f(q) ~ 0.27) and B = 20,000 that is
    ~0.004 per library, ~0.006 for the difference: 0.03 is five standard errors, and under 4 %
    of the interval's width (~0.9), so a method or a confidence-level mistake (a basic or BCa
    interval, a 90 % level: endpoints off by >= 0.07 here) fails.
    """
    import scipy.stats

    x = np.random.default_rng(7).normal(0.5, 1.0, size=20)
    points, ours = interval_estimates({"x": x.reshape(-1, 1)}, mean_and_iqm, 20_000, seed=3)
    for j, func in enumerate((np.mean, lambda v, axis=-1: scipy.stats.trim_mean(v, 0.25, axis=axis))):
        ref = scipy.stats.bootstrap(
            (x,), func, n_resamples=20_000, method="percentile", confidence_level=0.95, random_state=11
        )
        assert points["x"][j] == pytest.approx(float(func(x)), abs=1e-12)  # independent: numpy / scipy; round-off
        # independent: five Monte-Carlo standard errors (the docstring); measured here: <= 0.0021 apart
        assert ours["x"][0, j] == pytest.approx(ref.confidence_interval.low, abs=0.03), j
        assert ours["x"][1, j] == pytest.approx(ref.confidence_interval.high, abs=0.03), j
    # seeded: the same seed gives the same interval, another seed another one
    a = interval_estimates({"x": x.reshape(-1, 1)}, mean_and_iqm, 2_000, seed=1)[1]["x"]
    b = interval_estimates({"x": x.reshape(-1, 1)}, mean_and_iqm, 2_000, seed=1)[1]["x"]
    c = interval_estimates({"x": x.reshape(-1, 1)}, mean_and_iqm, 2_000, seed=2)[1]["x"]
    assert np.array_equal(a, b) and not np.array_equal(a, c)


HELD_OUT = {"ppo": [0.9, 0.8, 0.95, 0.85, 0.7], "sac": [0.6, 0.9, 0.8, 0.75, 0.9]}


def _synthetic_study(tmp_path: Path) -> Path:
    """Two configurations (ppo, sac at damping 0.3) of five seeds, and one unfinished trial."""
    study = tmp_path / "study"
    cfg = load_sweep_config(TINY)
    doc = cfg.to_json()
    doc["baselines"] = []
    (study / "records").mkdir(parents=True)
    (study / "study.json").write_text(json.dumps(doc))
    steps = np.array([1000, 2000, 3000])
    for algo, scores in HELD_OUT.items():
        for seed, score in enumerate(scores):
            name = f"{algo}_s{seed}_x"
            run = study / "trials" / name
            run.mkdir(parents=True)
            successes = np.array([[score - 0.2] * 10, [score - 0.1] * 10, [score] * 10])
            np.savez(run / "evaluations.npz", timesteps=steps, results=np.zeros((3, 10)), successes=successes)
            record = {
                "trial": name,
                "algo": algo,
                "seed": seed,
                "env_kwargs": {"damping_ratio": 0.3},
                "swept": {"damping_ratio": 0.3},
                "attempts": [{"wall_time_s": 100.0 + seed, "cpu_time_s": 90.0}, {"wall_time_s": 10.0}],
                "final": {"heldout_success_rate": score},
            }
            (study / "records" / f"{name}.json").write_text(json.dumps(record))
    unfinished = {"trial": "ppo_s9_x", "algo": "ppo", "seed": 9, "swept": {"damping_ratio": 0.3}, "attempts": [{}]}
    (study / "records" / "ppo_s9_x.json").write_text(json.dumps(unfinished))
    return study


def test_report_aggregation_matches_a_hand_computation(tmp_path):
    study = _synthetic_study(tmp_path)
    out = write_report(study, reps=2_000, seed=0, baselines=False, curve_reps=300)
    rows = {r["configuration"]: r for r in csv.DictReader((out / "configurations.csv").open())}
    assert sorted(rows) == ["ppo damping_ratio=0.3", "sac damping_ratio=0.3"]
    # independent (below): the synthetic study's values by hand (default approx for float round-off)
    for algo, scores in HELD_OUT.items():
        row = rows[f"{algo} damping_ratio=0.3"]
        middle = sorted(scores)[1:4]  # IQM of 5: drop the lowest and the highest (25 % of 5, floored)
        assert int(row["seeds"]) == 5
        assert float(row["mean"]) == pytest.approx(sum(scores) / 5)
        assert float(row["iqm"]) == pytest.approx(sum(middle) / 3)
        assert float(row["min"]) == min(scores) and float(row["max"]) == max(scores)
        for stat in ("mean", "iqm"):  # independent: a percentile interval of resampled means lies within the sample
            assert min(scores) <= float(row[f"{stat}_ci_low"]) <= float(row[stat]) <= float(row[f"{stat}_ci_high"])
            assert float(row[f"{stat}_ci_high"]) <= max(scores)
        assert float(row["wall_time_s_mean"]) == pytest.approx(sum(110.0 + s for s in range(5)) / 5)
        assert float(row["cpu_time_s_mean"]) == pytest.approx(90.0)
    (poi,) = list(csv.DictReader((out / "improvement.csv").open()))
    x, y = HELD_OUT["ppo"], HELD_OUT["sac"]
    by_hand = sum((a > b) + 0.5 * (a == b) for a in x for b in y) / 25  # Mann-Whitney U / (n m)
    assert (poi["x"], poi["y"]) == ("ppo damping_ratio=0.3", "sac damping_ratio=0.3")
    assert float(poi["probability"]) == pytest.approx(by_hand)
    assert float(poi["ci_low"]) <= by_hand <= float(poi["ci_high"])  # independent: the estimate lies in its interval
    assert len(list(csv.DictReader((out / "trials.csv").open()))) == 10  # independent: 2 x 5 finished trials
    text = (out / "report.md").read_text()
    assert "unfinished): 1." in text and "84.0 [" in text  # ppo mean 84.0 %
    for png in ("learning_curves.png", "performance_profiles.png"):
        assert (out / png).stat().st_size > 10_000  # regression value (measured here: 49,453 and 58,442 bytes)
    first = (out / "configurations.csv").read_text()
    write_report(study, reps=2_000, seed=0, baselines=False, curve_reps=300)
    assert (out / "configurations.csv").read_text() == first  # seeded bootstrap: deterministic


# --------------------------------------------------------------------------------------
# sweeps on a local Ray
# --------------------------------------------------------------------------------------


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


def _tree(pid: int) -> list:
    """The live descendants of ``pid`` (psutil processes)."""
    import psutil

    return psutil.Process(pid).children(recursive=True)


def _still_running(procs: list, timeout: float) -> list[str]:
    """Those of ``procs`` still running after up to ``timeout`` s (zombies count as gone)."""
    import psutil

    def running(p: psutil.Process) -> bool:
        try:
            return p.is_running() and p.status() != psutil.STATUS_ZOMBIE  # is_running: same PID, same start
        except psutil.NoSuchProcess:
            return False

    deadline = time.monotonic() + timeout
    while (left := [p for p in procs if running(p)]) and time.monotonic() < deadline:
        time.sleep(0.2)
    out = []
    for p in left:
        try:
            out.append(f"{p.pid} {p.name()}")
        except psutil.Error:
            pass
    return out


def _kill_all(procs: list) -> None:
    import psutil

    for p in procs:
        try:
            if p.is_running():  # the same process (start time checked), not a reused PID
                p.kill()
        except psutil.Error:
            pass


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


def test_reaper_stops_the_tree_it_watches_and_nothing_else():
    """agents.studies.ray_reaper.reap: SIGTERM, then SIGKILL for what ignores it (as Ray's agents do),
    to the watched process and its descendants only; a PID whose start time differs (reused) and
    a process outside the tree are left alone."""
    if os.name != "posix":
        pytest.skip("the reaper is POSIX only")
    from agents.studies import ray_reaper

    assert ray_reaper.start(ray_reaper.children_of_self()) is None  # no new child: nothing to watch
    tree = subprocess.Popen(["sh", "-c", "sleep 300 & (trap '' TERM; sleep 300; :) & wait"])
    bystander = subprocess.Popen(["sleep", "300"])
    procs: list = []
    try:
        deadline = time.monotonic() + 30
        while len(procs := _tree(tree.pid)) < 3:  # sleep, the subshell and its sleep
            assert time.monotonic() < deadline, procs
            time.sleep(0.05)
        table = ray_reaper._table()
        watched = {tree.pid: table[tree.pid][1], bystander.pid: table[bystander.pid][1] + 60.0}
        signalled, killed = ray_reaper.reap(watched, grace=1.0)
        # independent: the tree built above (sh, its sleep, the subshell ignoring SIGTERM and its sleep)
        assert signalled == 4 and killed == 2, (signalled, killed)  # the subshell and its sleep
        assert tree.wait(timeout=10) == -signal.SIGTERM
        assert not _still_running(procs, 10)
        assert bystander.poll() is None  # "reused PID": not signalled
    finally:
        _kill_all(procs)
        for p in (tree, bystander):
            p.kill()
            p.wait()
