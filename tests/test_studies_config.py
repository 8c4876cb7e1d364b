"""Sweep files (agents.studies.config): the shipped and tiny ones load, bad ones name the file and the key."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT
from conftest import TINY_SWEEP as TINY

pytest.importorskip("stable_baselines3")
pytest.importorskip("rliable")

from agents.studies.config import SweepConfig, load_sweep_config
from agents.training.schema import ConfigError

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
        (GOOD.replace("ppo: {", "a2c: {"), "algorithms.a2c", "allowed: ['ppo', 'recurrent-ppo', 'sac']"),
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
