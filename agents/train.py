"""Train PPO or SAC on ``RoverSoilDrop-v0`` from an RL-Zoo-format config.

    rover-soil train --algo ppo --config configs/ppo.yml [--timesteps N] [--seed S]
                     [--n-envs K] [--out DIR] [--resume DIR] [--vec-env native|subproc|dummy]
    python -m agents.train ...   (same arguments)

A run folder gets ``model.zip``, ``vecnormalize.pkl`` (when the config normalises),
``config.yml`` (the resolved configuration, command line and timing), ``evaluations.npz``
and ``best/`` (EvalCallback), ``checkpoints/``, ``tb/`` (TensorBoard) and
``training_curves.png``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rover_soil_env.envs.config import EnvConfig
from rover_soil_env.envs.spec import ENV_ID, observation_signature

from .config import ConfigError, TrainConfig, load_train_config

ENV_SPEC = f"rover_soil_env:{ENV_ID}"  # importable in subprocess workers


#: ``--vec-env`` choices: the native batched adapter (default), or ``make_vec_env`` workers.
VEC_ENV_KINDS = ("native", "subproc", "dummy")
#: Envs of the EvalCallback's env with ``--vec-env native``: evaluate_policy spreads the episodes
#: over them (with per-env episode targets, unbiased) and batches the policy's forward passes;
#: 50 episodes take about 0.8 s instead of 7.6 s with one env.
NATIVE_EVAL_ENVS = 10


def make_envs(
    n_envs: int,
    seed: int,
    env_kwargs: dict[str, Any],
    subproc: bool | None = None,
    vec_env: str = "native",
    num_threads: int | None = None,
):
    """The training ``VecEnv`` of ``n_envs`` envs, of kind ``vec_env`` (:data:`VEC_ENV_KINDS`).

    ``"native"``: :func:`rover_soil_env.sb3.make_native_vec_env` (one process, every rover in
    one compiled batch step on ``num_threads`` threads, default every core; VecMonitor-wrapped);
    ``"subproc"``: ``make_vec_env`` with ``SubprocVecEnv`` (forkserver) workers when
    ``n_envs > 1``; ``"dummy"``: ``make_vec_env`` with ``DummyVecEnv``. ``subproc`` (legacy)
    overrides the kind: True for ``"subproc"``, False for ``"dummy"``. The env and its episodes
    are the same for every kind; only the seeding differs (one generator for ``"native"``,
    per-env seeds ``seed + i`` otherwise).
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if subproc is not None:
        vec_env = "subproc" if subproc else "dummy"
    if vec_env not in VEC_ENV_KINDS:
        raise ConfigError(f"--vec-env must be one of {list(VEC_ENV_KINDS)}, got {vec_env!r}")
    if vec_env == "native":
        from rover_soil_env.sb3 import make_native_vec_env

        return make_native_vec_env(n_envs, seed=seed, num_threads=num_threads, **env_kwargs)
    if vec_env == "subproc" and n_envs > 1:
        return make_vec_env(
            ENV_SPEC,
            n_envs=n_envs,
            seed=seed,
            env_kwargs=env_kwargs,
            vec_env_cls=SubprocVecEnv,
            vec_env_kwargs={"start_method": "forkserver"},
        )
    return make_vec_env(ENV_SPEC, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=DummyVecEnv)


def _resolved(cfg: TrainConfig, args: dict[str, Any]) -> dict[str, Any]:
    def plain(value):
        if callable(value):
            return repr(value)
        if isinstance(value, dict):
            return {str(k): plain(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [plain(v) for v in value]
        if isinstance(value, type):
            return value.__name__
        return value

    privileged = EnvConfig(**cfg.env_kwargs).privileged
    return {
        "algo": cfg.algo,
        "config_file": str(cfg.path),
        "observation_spec": observation_signature(privileged),
        "hyperparameters": plain(cfg.raw),
        "n_envs": cfg.n_envs,
        "env_kwargs": plain(cfg.env_kwargs),
        "normalize": plain(cfg.normalize),
        **{k: plain(v) for k, v in args.items()},
    }


def train(
    algo: str,
    config: str | Path | None = None,
    timesteps: int | None = None,
    seed: int = 0,
    n_envs: int | None = None,
    out: str | Path | None = None,
    resume: str | Path | None = None,
    eval_freq: int = 20_000,
    eval_episodes: int = 50,
    checkpoint_freq: int = 100_000,
    progress_bar: bool = True,
    torch_threads: int = 1,
    verbose: int = 0,
    vec_env: str = "native",
) -> Path:
    """Train and return the run folder (see the module docstring)."""
    import torch
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from .config import _algo_class

    torch.set_num_threads(int(torch_threads))
    cls = _algo_class(algo)
    if resume is not None:
        resume = Path(resume)
        saved = resume / "config.yml"
        if not (resume / "model.zip").is_file() or not saved.is_file():
            raise ConfigError(f"--resume {resume}: not a run folder (needs model.zip and config.yml)")
        previous = yaml.safe_load(saved.read_text())
        if previous.get("algo") != algo:
            raise ConfigError(f"--resume {resume}: the run was trained with {previous.get('algo')!r}, not {algo!r}")
        config = config or previous["config_file"]
    if config is None:
        raise ConfigError("--config is required (for example configs/ppo.yml)")
    cfg = load_train_config(config, algo)
    if n_envs is not None:
        if n_envs < 1:
            raise ConfigError(f"--n-envs must be >= 1, got {n_envs}")
        cfg.n_envs = int(n_envs)
    total = int(timesteps) if timesteps is not None else cfg.n_timesteps
    if total < 1:
        raise ConfigError(f"--timesteps must be >= 1, got {total}")
    run = Path(out) if out is not None else (resume or Path("runs") / f"{algo}-{time.strftime('%Y%m%d-%H%M%S')}")
    run.mkdir(parents=True, exist_ok=True)

    venv = make_envs(cfg.n_envs, seed, cfg.env_kwargs, vec_env=vec_env)
    if vec_env == "native":
        eval_env = make_envs(
            max(1, min(NATIVE_EVAL_ENVS, eval_episodes)), seed + 10_000, cfg.env_kwargs, vec_env="native"
        )
    else:
        eval_env = make_envs(1, seed + 10_000, cfg.env_kwargs, vec_env="dummy")
    if cfg.normalize is not None:
        if resume is not None and (resume / "vecnormalize.pkl").is_file():
            venv = VecNormalize.load(str(resume / "vecnormalize.pkl"), venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, **cfg.normalize)
        eval_env = VecNormalize(
            eval_env, training=False, norm_obs=cfg.normalize.get("norm_obs", True), norm_reward=False
        )
    if resume is not None:
        model = cls.load(resume / "model.zip", env=venv, device="cpu", tensorboard_log=str(run / "tb"))
    else:
        model = cls(
            cfg.policy,
            venv,
            seed=seed,
            device="cpu",
            verbose=verbose,
            tensorboard_log=str(run / "tb"),
            policy_kwargs=cfg.policy_kwargs or None,
            **cfg.algo_kwargs,
        )
    callbacks = [
        EvalCallback(
            eval_env,
            best_model_save_path=str(run / "best"),
            log_path=str(run),
            eval_freq=max(eval_freq // cfg.n_envs, 1),
            n_eval_episodes=eval_episodes,
            deterministic=True,
            verbose=0,
        ),
        CheckpointCallback(
            save_freq=max(checkpoint_freq // cfg.n_envs, 1),
            save_path=str(run / "checkpoints"),
            name_prefix=algo,
            save_vecnormalize=cfg.normalize is not None,
        ),
    ]
    start = time.perf_counter()
    model.learn(
        total_timesteps=total,
        callback=callbacks,
        progress_bar=progress_bar,
        reset_num_timesteps=resume is None,
        tb_log_name=algo,
    )
    wall = time.perf_counter() - start
    model.save(run / "model.zip")
    if cfg.normalize is not None:
        venv.save(str(run / "vecnormalize.pkl"))
    history = []
    if (run / "config.yml").is_file() and resume is not None:
        history = yaml.safe_load((run / "config.yml").read_text()).get("history", [])
    history.append({"timesteps": total, "seed": seed, "wall_time_s": round(wall, 1), "resumed": resume is not None})
    info = _resolved(
        cfg,
        {
            "seed": seed,
            "total_timesteps": int(model.num_timesteps),
            "history": history,
            "eval_freq": eval_freq,
            "eval_episodes": eval_episodes,
        },
    )
    (run / "config.yml").write_text(yaml.safe_dump(info, sort_keys=False))
    venv.close()
    eval_env.close()
    if (run / "evaluations.npz").is_file():
        from .plots import training_curves

        training_curves({algo.upper(): run / "evaluations.npz"}, run / "training_curves.png")
    return run


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rover-soil train", description="Train PPO or SAC on RoverSoilDrop-v0.")
    p.add_argument("--algo", required=True, choices=["ppo", "sac"])
    p.add_argument("--config", help="RL Zoo hyperparameter file, e.g. configs/ppo.yml")
    p.add_argument("--timesteps", type=int, help="total timesteps (default: n_timesteps of the config)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, help="override n_envs of the config")
    p.add_argument("--out", help="run folder (default runs/<algo>-<time>)")
    p.add_argument("--resume", help="continue the run in this folder")
    p.add_argument("--eval-freq", type=int, default=20_000, help="timesteps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--checkpoint-freq", type=int, default=100_000)
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument(
        "--vec-env",
        choices=list(VEC_ENV_KINDS),
        default="native",
        help="training VecEnv: native batched adapter (default), make_vec_env with SubprocVecEnv or DummyVecEnv",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        run = train(
            args.algo,
            args.config,
            timesteps=args.timesteps,
            seed=args.seed,
            n_envs=args.n_envs,
            out=args.out,
            resume=args.resume,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            progress_bar=not args.no_progress,
            torch_threads=args.torch_threads,
            vec_env=args.vec_env,
        )
    except ConfigError as exc:
        raise SystemExit(f"error: {exc}") from None
    summary: dict[str, str | float] = {"run": str(run)}
    if (run / "evaluations.npz").is_file():
        ev = np.load(run / "evaluations.npz")
        summary["last_eval_mean_reward"] = float(ev["results"][-1].mean())
        if "successes" in ev and ev["successes"].size:
            summary["last_eval_success_rate"] = float(ev["successes"][-1].mean())
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
