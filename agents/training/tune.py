"""Tune the classical controllers by grid search on training scenarios only.

Usage::

    rover-soil tune [--episodes 200] [--seed 1000] [--write]

Training scenarios are drawn with env seeds ``seed .. seed + episodes - 1`` (the env's own
sampling), never from the evaluation stream of :mod:`agents.evaluation.evaluate`. The score is the
success rate, ties broken by the median time to pull-out. ``--write`` stores the best
parameters in ``agents/data/controllers.yml`` (package data read by the evaluator).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import rover_soil_env  # noqa: F401
from agents import paths
from agents.commandline import command_parser, run_command
from agents.control.controllers import CLASSICAL
from agents.control.rollout import per_rover, play
from agents.training.project import load_project_config
from agents.training.schema import ConfigError
from rover_soil_env.envs.config import EnvConfig, Scenarios
from rover_soil_env.envs.spec import ENV_ID
from rover_soil_env.extras import bad_input
from rover_soil_env.files import dump_yaml

DEFAULT_GRID: dict[str, dict[str, list[float]]] = {
    "pump": {"push": [0.6, 1.0], "pull": [0.3, 0.6, 1.0], "margin": [0.0, 0.01, 0.02, 0.04]},
    "capacity-pump": {"pull": [0.6, 1.0], "margin": [0.0, 0.01, 0.02], "safety": [0.8, 0.9, 0.97], "hold": [0.5, 1.0]},
}


def training_scenarios(episodes: int, seed: int, env_kwargs: dict[str, Any]) -> Scenarios:
    """The scenarios that the env draws at ``reset(seed=seed + i)``, ``i < episodes`` (its own sampling)."""
    env = gym.make(ENV_ID, **env_kwargs)
    drawn = []
    for ep in range(episodes):
        _, info = env.reset(seed=seed + ep)
        drawn.append([info["soil_n"], info["soil_k1"], info["soil_k2"], info["drop_height"]])
    env.close()
    return Scenarios(*np.array(drawn, dtype=float).T)


def score(
    name: str, params: dict[str, Any], episodes: int, seed: int, env_kwargs: dict[str, Any]
) -> tuple[float, float]:
    """(success rate, median time to pull-out [s]) of one parameter set on training scenarios."""
    copies = [CLASSICAL[name](**params) for _ in range(episodes)]
    kwargs = {**env_kwargs, **copies[0].env_overrides}
    cfg = EnvConfig(**kwargs)
    for c in copies:
        c.reset(cfg)
    outcome = play(cfg, training_scenarios(episodes, seed, kwargs), per_rover(copies), num_threads=None).outcome
    times = outcome.time[outcome.success]
    return float(outcome.success.mean()), float(np.median(times)) if times.size else math.inf


def tune(
    episodes: int = 200,
    seed: int = 1000,
    grid: dict | None = None,
    env_kwargs: dict | None = None,
    verbose: bool = True,
):
    grid = grid or DEFAULT_GRID
    best: dict[str, dict[str, Any]] = {}
    for name, axes in grid.items():
        keys = list(axes)
        ranked = []
        for values in itertools.product(*(axes[k] for k in keys)):
            params = dict(zip(keys, values))
            rate, t_med = score(name, params, episodes, seed, env_kwargs or {})
            ranked.append((-rate, t_med, params))
            if verbose:
                print(f"{name} {params}: success {rate:.3f}, median t {t_med:.3f} s")
        ranked.sort(key=lambda r: (r[0], r[1]))
        rate, t_med, params = ranked[0]
        best[name] = {"params": params, "train_success_rate": round(-rate, 4), "train_median_time_s": round(t_med, 4)}
    return best


def main(argv: Sequence[str] | None = None) -> int:
    p = command_parser("tune", __doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=200, help="training scenarios per parameter set (>= 1)")
    p.add_argument("--seed", type=int, default=1000, help="env seed of the first training scenario (>= 0)")
    p.add_argument("--project-config", help="project config with the grid (default: the packaged project.yml)")
    p.add_argument("--write", action="store_true", help="store the result in agents/data/controllers.yml")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.seed < 0:
        p.error(f"--seed must be >= 0, got {args.seed}")
    try:
        project = load_project_config(args.project_config)
        tuning = project.get("tuning", {})
        env_kwargs = dict(project.get("evaluation", {}).get("env_kwargs", {}))
        best = tune(args.episodes, args.seed, tuning.get("grid"), env_kwargs)
    except (ConfigError, ValueError) as exc:
        return bad_input(str(exc))
    doc = {
        "source": f"rover-soil tune --episodes {args.episodes} --seed {args.seed} (training env seeds only)",
        "controllers": {name: b["params"] for name, b in best.items()},
        "training_scores": {name: {k: v for k, v in b.items() if k != "params"} for name, b in best.items()},
    }
    text = dump_yaml(doc)
    print(text)
    if args.write:
        paths.DATA.mkdir(exist_ok=True)
        (paths.DATA / "controllers.yml").write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_command("tune", main))
