"""The training and evaluation vector envs of a run: the native batch, SB3's subprocess or dummy VecEnv, and their wrappers."""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable
from typing import Any

from agents.training.config import (
    TrainConfig,
)
from agents.training.schema import ConfigError
from agents.training.wrappers import apply_wrappers
from rover_soil_env.envs.spec import ENV_ID
from rover_soil_env.sb3 import make_native_vec_env


def env_spec(env_id: str) -> str:
    """The ``make_vec_env`` id of tier ``env_id``, importable in subprocess workers."""
    return f"rover_soil_env:{env_id}"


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
    env_wrapper: Callable[[Any], Any] | None = None,
    env_id: str = ENV_ID,
):
    """The training ``VecEnv`` of ``n_envs`` envs of tier ``env_id``, of kind ``vec_env`` (:data:`VEC_ENV_KINDS`).

    ``"native"``: :func:`rover_soil_env.sb3.make_native_vec_env` (one process, every rover in
    one compiled batch step on ``num_threads`` threads, default every core; VecMonitor-wrapped);
    ``"subproc"``: ``make_vec_env`` with ``SubprocVecEnv`` (forkserver) workers when
    ``n_envs > 1``; ``"dummy"``: ``make_vec_env`` with ``DummyVecEnv``. ``subproc`` (legacy)
    overrides the kind: True for ``"subproc"``, False for ``"dummy"``. The env and its episodes
    are the same for every kind; only the seeding differs (one generator for ``"native"``,
    per-env seeds ``seed + i`` otherwise).

    ``env_wrapper`` (``make_vec_env``'s ``wrapper_class``; not with ``"native"``) wraps each
    env around its ``Monitor``, as in the zoo. A ``VecMonitor`` then records the episodes as
    the agent sees them: an episode that a wrapper ends (a ``TimeLimit`` shorter than the env's
    250 steps) never reaches the inner ``Monitor``, and SB3's ``evaluate_policy``, which counts
    the ``Monitor``'s episodes, would wait for it forever.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if subproc is not None:
        vec_env = "subproc" if subproc else "dummy"
    if vec_env not in VEC_ENV_KINDS:
        raise ConfigError(f"--vec-env must be one of {list(VEC_ENV_KINDS)}, got {vec_env!r}")
    if vec_env == "native":
        if env_wrapper is not None:
            raise ConfigError("--vec-env native: per-env gym wrappers (env_wrapper) need --vec-env dummy or subproc")

        return make_native_vec_env(n_envs, seed=seed, num_threads=num_threads, env_id=env_id, **env_kwargs)
    workers: dict[str, Any] = {"vec_env_cls": DummyVecEnv}
    if vec_env == "subproc" and n_envs > 1:
        workers = {"vec_env_cls": SubprocVecEnv, "vec_env_kwargs": {"start_method": "forkserver"}}
    venv = make_vec_env(
        env_spec(env_id), n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, wrapper_class=env_wrapper, **workers
    )
    if env_wrapper is None:
        return venv
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "The environment is already wrapped with a `Monitor`", UserWarning)
        return VecMonitor(venv)


def resolve_vec_env(vec_env: str | None, cfg: TrainConfig) -> str:
    """The VecEnv kind for ``cfg``: ``vec_env``, or, when None, ``"native"`` (``"dummy"`` for an ``env_wrapper``).

    Raises:
        ConfigError: ``--vec-env native`` asked for with a config that sets ``env_wrapper``.
    """
    if vec_env is not None and vec_env not in VEC_ENV_KINDS:
        raise ConfigError(f"--vec-env must be one of {list(VEC_ENV_KINDS)}, got {vec_env!r}")
    names = [w.name for w in cfg.env_wrapper]
    if not names:
        return vec_env or "native"
    if vec_env == "native":
        raise ConfigError(
            f"{cfg.path}: key 'env_wrapper' ({', '.join(names)}) wraps each gym env, and the native adapter of "
            "--vec-env native steps every rover in one batch without per-env envs; use --vec-env dummy or "
            "subproc, or move the wrapper to 'vec_env_wrapper' if it is a VecEnvWrapper"
        )
    if vec_env is None:
        print(
            f"rover-soil train: {cfg.path} sets env_wrapper ({', '.join(names)}), which the native adapter cannot "
            "apply; training on --vec-env dummy (pass --vec-env subproc for worker processes)",
            file=sys.stderr,
            flush=True,
        )
        return "dummy"
    return vec_env


def build_vec_env(
    cfg: TrainConfig,
    n_envs: int,
    seed: int,
    vec_env: str,
    num_threads: int | None = None,
    evaluation: bool = False,
):
    """The ``VecEnv`` of ``cfg`` as the zoo builds it: :func:`make_envs` (with ``env_wrapper``),
    ``vec_env_wrapper``, ``VecNormalize`` and ``VecFrameStack``, in this order.

    ``evaluation`` builds the EvalCallback's env: its ``VecNormalize`` neither updates its
    statistics (the callback copies the training env's) nor normalises rewards.
    """
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    venv = make_envs(
        n_envs,
        seed,
        cfg.env_kwargs,
        vec_env=vec_env,
        num_threads=num_threads,
        env_wrapper=cfg.env_wrapper_fn(),
        env_id=cfg.env_id,
    )
    venv = apply_wrappers(venv, cfg.vec_env_wrapper)
    if cfg.normalize is not None:
        if evaluation:
            venv = VecNormalize(venv, training=False, norm_obs=cfg.normalize.get("norm_obs", True), norm_reward=False)
        else:
            venv = VecNormalize(venv, **cfg.normalize)
    if cfg.frame_stack is not None:
        venv = VecFrameStack(venv, cfg.frame_stack)
    return venv
