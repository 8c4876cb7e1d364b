"""A trained policy one call away: shipped or a run folder, loaded safely, as a controller."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from agents import paths
from agents.algorithms import ALGORITHMS, ALGOS, is_algo
from agents.control.controllers import Controller, make_classical
from agents.files import verify_checksums
from agents.training.config import frame_stack_option
from agents.training.loading import load_inference_policy, read_run_config, stacked_space, zoo_stats_dir
from agents.training.normalization import NORM_FILE, PICKLE_NORM_FILE, Normalization, load_normalization
from agents.training.schema import ConfigError
from agents.training.status import read_status
from agents.training.wrappers import OBSERVATION_NEUTRAL_WRAPPERS, unevaluable_wrappers
from rover_soil_env.envs.config import EnvConfig
from rover_soil_env.envs.rover_soil_drop import env_spaces
from rover_soil_env.envs.spec import ENV_ID, check_observation_signature, observation_signature
from rover_soil_env.envs.tiers import tier_config

#: The policies shipped in the package, ``agents/policies/<name>/``.
POLICY_DIR = paths.POLICIES


def shipped_policies() -> tuple[str, ...]:
    """Names of the policies shipped in :data:`POLICY_DIR`: every folder of it with a ``model.zip``
    (docs/training.md lists them: ``ppo``, ``sac``, their ``-undamped`` versions, ``ppo-energy``,
    ``ppo-levels500`` and the hard tier's ``ppo-hard``, ``ppo-hard-stack4``, ``recurrent-ppo-hard``,
    ``sac-hard``; ``zoo/`` is the RL-Zoo layout of ``ppo`` and ``sac``, loaded by path)."""
    if not POLICY_DIR.is_dir():
        return ()
    return tuple(sorted(p.name for p in POLICY_DIR.iterdir() if p.is_dir() and (p / "model.zip").is_file()))


@dataclass
class FrameStack:
    """The last ``size`` normalised observations of each of N episodes, as SB3's ``VecFrameStack``
    stacks them after ``VecNormalize``: along the last axis, the newest last, zeros before the
    first observation of an episode. :meth:`reset` starts new episodes (every row)."""

    size: int
    frames: np.ndarray | None = field(default=None, repr=False)

    def reset(self) -> None:
        self.frames = None

    def push(self, x: np.ndarray) -> np.ndarray:
        """Add the observations ``x`` (N, n_obs) and return the stacks (N, size * n_obs)."""
        width = x.shape[-1]
        if self.frames is None or self.frames.shape != (x.shape[0], self.size * width):
            self.frames = np.zeros((x.shape[0], self.size * width), dtype=np.float32)
        self.frames = np.roll(self.frames, -width, axis=-1)
        self.frames[:, -width:] = x
        return self.frames.copy()


@dataclass
class Policy:
    """A trained policy ready to act: the SB3 policy (``model``, built by :func:`load_inference_policy`)
    plus its frozen normalisation and, for a run trained with ``frame_stack``, its frame stack.

    ``predict(obs)`` takes raw observations of the env, shape ``(n_obs,)`` or ``(N, n_obs)``,
    normalises them as in training and returns deterministic actions of shape ``(1,)`` or
    ``(N, 1)`` (float32, in [-1, 1]). A frame-stacked policy (``frame_stack`` > 1) and a
    recurrent one (``recurrent-ppo``: its LSTM state, ``lstm_state``) have memory: each call adds
    one observation per episode, and :meth:`reset` starts new episodes; call it before the first
    observation of each episode (or batch of episodes that start together). A call with another
    number of episodes than the last one also starts new ones.
    """

    algo: str
    run_dir: Path
    model: Any
    normalization: Normalization | None
    config: EnvConfig
    shipped: bool = False
    frame_stack: int = 1
    recurrent: bool = False
    stack: FrameStack | None = field(default=None, repr=False)
    lstm_state: tuple[np.ndarray, ...] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.frame_stack > 1 and self.stack is None:
            self.stack = FrameStack(self.frame_stack)

    def reset(self) -> None:
        """Start new episodes: forget the stacked observations and the LSTM state (if any)."""
        if self.stack is not None:
            self.stack.reset()
        self.lstm_state = None

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        if self.normalization is not None:
            x = self.normalization.normalize_obs(x)
        if self.stack is not None:
            x = self.stack.push(x.reshape(-1, x.shape[-1])).reshape(x.shape[:-1] + (-1,))
        if not self.recurrent:
            action, _ = self.model.predict(x, deterministic=deterministic)
            return np.asarray(action, dtype=np.float32).reshape(x.shape[:-1] + (1,))
        rows = x.reshape(-1, x.shape[-1])
        state = self.lstm_state
        if state is not None and state[0].shape[1] != rows.shape[0]:
            state = None
        starts = np.full(rows.shape[0], state is None)
        action, self.lstm_state = self.model.predict(
            rows, state=state, episode_start=starts, deterministic=deterministic
        )
        return np.asarray(action, dtype=np.float32).reshape(x.shape[:-1] + (1,))

    def check_env(self, config: EnvConfig) -> None:
        """Raise ``ValueError`` naming the difference if this policy cannot act in an env of ``config``."""
        check_observation_signature(self.observation_spec, config.privileged, source=f"policy {self.run_dir}")
        obs_space, act_space = env_spaces(config)
        obs_space = stacked_space(obs_space, self.frame_stack)
        if self.model.observation_space != obs_space:
            raise ValueError(
                f"policy {self.run_dir}: trained on observation space {self.model.observation_space}, "
                f"the env has {obs_space} (another rover or observation mode)"
            )
        if self.model.action_space != act_space:
            raise ValueError(f"policy {self.run_dir}: action space {self.model.action_space}, the env has {act_space}")

    @property
    def observation_spec(self) -> Any:
        """The spec stored with the policy; an RL-Zoo run stores none, so the env's own is assumed."""
        if (self.run_dir / "config.yml").is_file():
            return read_run_config(self.run_dir).get("observation_spec")
        return observation_signature(self.config.privileged)


def check_evaluable(run: str | Path, run_config: dict[str, Any]) -> None:
    """Refuse a run whose policy was trained with wrappers that change what it observes.

    The wrappers are read by name from the run config's ``hyperparameters`` (a run of
    ``rover-soil train`` or of the RL Zoo); nothing is imported.

    Raises:
        ValueError: naming the run, each such wrapper and the wrappers that are allowed.
    """

    hyper = run_config.get("hyperparameters")
    if not isinstance(hyper, dict):
        return
    where = Path(run) / "config.yml"
    try:
        found = unevaluable_wrappers(hyper, where)
    except ConfigError as exc:
        raise ValueError(str(exc)) from None
    if found:
        raise ValueError(
            f"{run}: the policy was trained with {'; '.join(found)} ({where}). Policies are evaluated on the native "
            "batch of rovers, which applies no per-env gym wrapper or VecEnv wrapper (only a frame stack), so this policy "
            "would see other observations than in training; evaluating it is refused. Wrappers that change no "
            f"observation are allowed: {sorted(OBSERVATION_NEUTRAL_WRAPPERS)}"
        )


def load_policy(name_or_dir: str | Path, algo: str | None = None, *, trust_pickle: bool = False) -> Policy:
    """Load a shipped policy (a name of :func:`shipped_policies`: ``"ppo"``, ``"recurrent-ppo-hard"``, ...) or a run folder, safely.

    See the module docstring. A name of :func:`shipped_policies` that is not also a folder of the
    current directory is the shipped policy; its checksums are required, by name or by path.

    Args:
        name_or_dir: A shipped policy's name (:func:`shipped_policies`), or a run folder.
        algo: The algorithm of a run folder (default: its ``config.yml``).
        trust_pickle: Allow pickled statistics or archive entries (warns).

    Example::

        from agents import load_policy
        policy = load_policy("sac")
        action = policy.predict(obs)
    """
    names = shipped_policies()
    named = str(name_or_dir) in names and not Path(str(name_or_dir)).exists()
    run = POLICY_DIR / str(name_or_dir) if named else Path(name_or_dir)
    shipped = named or any(run.resolve() == (POLICY_DIR / n).resolve() for n in names)
    if not run.is_dir():
        raise ValueError(f"no trained model at {run}: not a run folder (nor a shipped policy name: {list(names)})")
    verify_checksums(run, required=shipped)
    status = read_status(run).get("state")
    if status in ("failed", "running"):
        raise ValueError(
            f"{run}: the run {'failed' if status == 'failed' else 'was stopped without saving (status running)'}; "
            f"see {run / 'status.json'}, resume it with `rover-soil train --resume {run}` or use a checkpoint"
        )
    run_config = read_run_config(run)
    algo = algo or run_config.get("algo")
    if not is_algo(algo):
        raise ValueError(f"{run}: algorithm {algo!r} unknown; give one of {list(ALGOS)}")
    if run_config and run_config.get("algo") not in (None, algo):
        raise ValueError(f"{run}: trained with {run_config.get('algo')!r}, not {algo!r}")
    env_kwargs = run_config.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"{run / 'config.yml'}: env_kwargs must be a mapping")
    check_evaluable(run, run_config)
    env_id = run_config.get("env_id", ENV_ID)
    try:
        config = tier_config(env_id, env_kwargs)
    except ValueError as exc:
        raise ValueError(f"{run / 'config.yml'}: env_id and env_kwargs: {exc}") from None
    frame_stack = run_frame_stack(run, run_config)
    normalize = run_config.get("normalize")
    wants_norm = bool(normalize.get("norm_obs", True)) if isinstance(normalize, dict) else bool(normalize)
    stats_dir = zoo_stats_dir(run) or run
    if wants_norm and not any((stats_dir / name).is_file() for name in (NORM_FILE, PICKLE_NORM_FILE)):
        raise ValueError(
            f"{run}: the policy was trained with observation normalisation (normalize: {normalize!r} in its "
            f"config.yml) but the folder has no {NORM_FILE}; acting on unnormalised observations it would not be "
            "the trained policy, so loading it is refused. A best/ of a run trained before best/ kept its "
            f"statistics lacks it: use the run folder or one of its checkpoints/<steps>/ (each has its {NORM_FILE})"
        )
    model = load_inference_policy(algo, run, config, trust_pickle=trust_pickle, frame_stack=frame_stack)
    dim = int(model.observation_space.shape[0]) // frame_stack
    stats = load_normalization(stats_dir, dim, trust_pickle=trust_pickle, required=wants_norm)
    if stats is not None and not stats.norm_obs:
        stats = None
    return Policy(algo, run, model, stats, config, shipped, frame_stack, ALGORITHMS[algo].recurrent)


def run_frame_stack(run: Path, run_config: dict[str, Any]) -> int:
    """The ``frame_stack`` a run trained with (1 without one), from its ``config.yml``'s hyperparameters.

    Raises:
        ValueError: a value that is not an integer in [1, 1000], naming the file.
    """
    hyper = run_config.get("hyperparameters")
    return frame_stack_option(hyper if isinstance(hyper, dict) else {}, run / "config.yml") or 1


@dataclass
class PolicyController(Controller):
    """A trained policy (PPO, SAC, TQC or CrossQ) with its frozen normalisation statistics.

    ``run_dir`` is a run folder of ``rover-soil train`` or a shipped policy; it is loaded by
    :func:`agents.training.policies.load_policy`, which runs no code from its files (``trust_pickle``
    allows old pickled statistics, with a warning). At ``reset`` the env's observation spec and
    spaces must equal the policy's (an error names the difference). Actions are deterministic.
    """

    algo: str = "ppo"
    run_dir: str | Path = ""
    name: str = ""
    trust_pickle: bool = False
    policy: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not is_algo(self.algo):
            raise ValueError(f"algo must be one of {list(ALGOS)}, got {self.algo!r}")
        self.policy = load_policy(self.run_dir, self.algo, trust_pickle=self.trust_pickle)
        if not self.name:
            self.name = f"{self.algo}:{self.run_dir}"

    def reset(self, config: EnvConfig) -> None:
        self.policy.check_env(config)
        self.policy.reset()
        super().reset(config)

    batched: ClassVar[bool] = True

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(self.policy.predict(obs), dtype=np.float32).reshape(1)

    def act_batch(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(self.policy.predict(obs), dtype=np.float32).reshape(-1, 1)


def make_controller(
    spec: str, params: dict[str, dict[str, Any]] | None = None, trust_pickle: bool = False
) -> Controller:
    """Controller from a command-line spec: a classical name, or ``ALGO:RUN_DIR`` (``ppo``, ``sac``, ``tqc``, ``crossq``).

    ``params`` maps classical names to keyword arguments (the tuned values of the project config);
    ``trust_pickle`` lets a trained policy's folder hold pickled files (warns).
    """
    if ":" in spec:
        algo, run_dir = spec.split(":", 1)
        if is_algo(algo):
            return PolicyController(algo=algo, run_dir=run_dir, name=spec, trust_pickle=trust_pickle)
        raise ValueError(
            f"unknown controller {spec!r}: trained policies are ALGO:RUN_DIR with ALGO one of {list(ALGOS)}"
        )
    return make_classical(spec, params)
