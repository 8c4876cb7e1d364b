"""Lay the shipped policies out as an RL Baselines3 Zoo ``logs/`` folder (``agents/policies/zoo``).

    python scripts/export_zoo.py

so that ``python -m rl_zoo3.enjoy --algo ppo --env RoverSoilDrop-v0 --gym-packages rover_soil_env
-f agents/policies/zoo`` plays them. The zoo reads its own formats: ``config.yml``/``args.yml``
(written with the ``OrderedDict`` tag it expects) and ``vecnormalize.pkl`` (a pickle, made here
from the shipped ``vecnormalize.npz``). This project's loaders never read that pickle without
``--trust-pickle``; the zoo always does.
"""

from __future__ import annotations

import shutil
from collections import OrderedDict
from pathlib import Path

import yaml

from agents.training.loading import read_run_config
from agents.training.normalization import load_normalization
from agents.training.policies import POLICY_DIR
from rover_soil_env.envs.spec import ENV_ID

OUT = POLICY_DIR / "zoo"


def _ordered_dump(data: dict, path: Path) -> None:
    class Dumper(yaml.Dumper):
        pass

    def represent(dumper: yaml.Dumper, value: OrderedDict) -> yaml.Node:
        return dumper.represent_sequence(
            "tag:yaml.org,2002:python/object/apply:collections.OrderedDict", [[list(kv) for kv in value.items()]]
        )

    Dumper.add_representer(OrderedDict, represent)
    path.write_text(yaml.dump(OrderedDict(sorted(data.items())), Dumper=Dumper))


def export(algo: str) -> Path:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    src = POLICY_DIR / algo
    cfg = read_run_config(src)
    run = OUT / algo / f"{ENV_ID}_1"
    stats_dir = run / ENV_ID
    if run.exists():
        shutil.rmtree(run)
    stats_dir.mkdir(parents=True)
    shutil.copy2(src / "model.zip", run / f"{ENV_ID}.zip")
    _ordered_dump(dict(cfg["hyperparameters"]), stats_dir / "config.yml")
    args = {
        "algo": algo,
        "env": ENV_ID,
        "env_kwargs": cfg.get("env_kwargs") or None,
        "gym_packages": ["rover_soil_env"],
    }
    _ordered_dump(args, stats_dir / "args.yml")
    stats = load_normalization(src, 7)
    if stats is not None:
        venv = VecNormalize(
            DummyVecEnv([lambda: gym.make(ENV_ID)]),
            norm_obs=stats.norm_obs,
            norm_reward=stats.norm_reward,
            clip_obs=stats.clip_obs,
            clip_reward=stats.clip_reward,
            gamma=stats.gamma,
            epsilon=stats.epsilon,
        )
        stats.apply_to(venv)
        venv.save(str(stats_dir / "vecnormalize.pkl"))
    return run


def main() -> None:
    import rover_soil_env  # noqa: F401

    for algo in ("ppo", "sac"):
        print(export(algo))


if __name__ == "__main__":
    main()
