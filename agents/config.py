"""Configuration files: RL Baselines3 Zoo hyperparameter YAMLs and the project config.

Zoo format (``configs/ppo.yml``, ``configs/sac.yml``): one top-level key, the env id
``RoverSoilDrop-v0``, holding zoo keys (``n_envs``, ``n_timesteps``, ``policy``,
``normalize``, ``policy_kwargs``, ``env_kwargs``, ...) and constructor arguments of the
Stable-Baselines3 algorithm. The same file works with ``python -m rl_zoo3.train``.

Project config (``configs/project.yml``): evaluation scenarios and tuning settings that are
not hyperparameters (the zoo would reject them).
"""

from __future__ import annotations

import ast
import inspect
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from rover_soil_env.envs.spec import ENV_ID

ZOO_KEYS = {
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "policy_kwargs",
    "env_kwargs",
    "env_wrapper",
    "frame_stack",
    "callback",
    "vec_env_wrapper",
    "normalize_kwargs",
}
# zoo keys this project supports (others are valid for the zoo but not for `rover-soil train`)
SUPPORTED_ZOO_KEYS = {"n_envs", "n_timesteps", "policy", "normalize", "policy_kwargs", "env_kwargs"}
FORBIDDEN_KEYS = {"seed", "device", "verbose", "tensorboard_log", "env"}
PACKAGE_DATA = Path(__file__).parent / "data"


class ConfigError(ValueError):
    """A malformed configuration file; the message names the file and the key."""


@dataclass
class TrainConfig:
    """A validated zoo hyperparameter set for one algorithm."""

    path: Path
    algo: str
    n_envs: int
    n_timesteps: int
    policy: str
    normalize: dict[str, Any] | None
    policy_kwargs: dict[str, Any]
    env_kwargs: dict[str, Any]
    algo_kwargs: dict[str, Any]
    raw: dict[str, Any]


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC

    classes = {"ppo": PPO, "sac": SAC}
    if algo not in classes:
        raise ConfigError(f"--algo must be one of {sorted(classes)}, got {algo!r}")
    return classes[algo]


def _eval_literal(text: str, path: Path, key: str) -> Any:
    """Zoo-style string values like ``"dict(net_arch=[64, 64])"`` (no code execution)."""
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ConfigError(f"{path}: key {key!r}: cannot parse {text!r} ({exc.msg})") from None

    def convert(node):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
            return {kw.arg: convert(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "nn":
            import torch.nn as nn

            if not hasattr(nn, node.attr):
                raise ConfigError(f"{path}: key {key!r}: unknown torch.nn.{node.attr}")
            return getattr(nn, node.attr)
        if isinstance(node, ast.Dict):
            return {convert(k): convert(v) for k, v in zip(node.keys, node.values)}
        if isinstance(node, ast.List):
            return [convert(e) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(convert(e) for e in node.elts)
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -convert(node.operand)
        raise ConfigError(f"{path}: key {key!r}: only dict(...), literals and nn.<Activation> are allowed in {text!r}")

    return convert(tree.body)


def _schedule(value: Any, path: Path, key: str):
    """Zoo's ``lin_3e-4`` linear schedules, or a plain float."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            raise ConfigError(f"{path}: key {key!r}: bad linear schedule {value!r}") from None
        return lambda progress: progress * start
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    raise ConfigError(f"{path}: key {key!r}: expected a number or 'lin_<number>', got {value!r}")


def load_yaml(path: str | Path) -> Any:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {path} does not exist")
    try:
        with path.open() as fh:
            return yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None


def load_train_config(path: str | Path, algo: str) -> TrainConfig:
    """Load and validate a zoo hyperparameter file for ``algo``.

    Raises:
        ConfigError: naming the file and the offending key.
    """
    path = Path(path)
    data = load_yaml(path)
    if not isinstance(data, dict) or ENV_ID not in data:
        raise ConfigError(f"{path}: expected a top-level key {ENV_ID!r} (RL Zoo format)")
    extra_top = sorted(set(data) - {ENV_ID})
    if extra_top:
        raise ConfigError(f"{path}: unexpected top-level key(s) {extra_top}; only {ENV_ID!r} is allowed")
    hp = data[ENV_ID]
    if not isinstance(hp, dict):
        raise ConfigError(f"{path}: key {ENV_ID!r} must hold a mapping of hyperparameters")
    cls = _algo_class(algo)
    ctor = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env"}
    for key in hp:
        if key in FORBIDDEN_KEYS:
            raise ConfigError(f"{path}: key {key!r} does not belong in a hyperparameter file (use the command line)")
        if key in ZOO_KEYS and key not in SUPPORTED_ZOO_KEYS:
            raise ConfigError(f"{path}: zoo key {key!r} is not supported by `rover-soil train`")
        if key not in ZOO_KEYS and key not in ctor:
            raise ConfigError(f"{path}: key {key!r} is neither a zoo key nor a {cls.__name__} argument")
    for key in ("n_timesteps", "policy"):
        if key not in hp:
            raise ConfigError(f"{path}: missing required key {key!r}")

    def as_int(key: str, default: int | None = None) -> int:
        value = hp.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value) or value < 1:
            raise ConfigError(f"{path}: key {key!r} must be a positive integer, got {value!r}")
        return int(value)

    n_envs = as_int("n_envs", 1)
    n_timesteps = as_int("n_timesteps")
    policy = hp["policy"]
    if policy not in ("MlpPolicy",):
        raise ConfigError(f"{path}: key 'policy' must be 'MlpPolicy' for this vector observation, got {policy!r}")
    normalize = hp.get("normalize", False)
    if isinstance(normalize, str):
        normalize = _eval_literal(normalize, path, "normalize")
    if normalize is True:
        normalize = {"norm_obs": True, "norm_reward": True}
    elif normalize is False or normalize is None:
        normalize = None
    elif not isinstance(normalize, dict) or set(normalize) - {
        "norm_obs",
        "norm_reward",
        "gamma",
        "clip_obs",
        "clip_reward",
    }:
        raise ConfigError(
            f"{path}: key 'normalize' must be true/false or a dict of VecNormalize options, got {normalize!r}"
        )
    policy_kwargs = hp.get("policy_kwargs", {})
    if isinstance(policy_kwargs, str):
        policy_kwargs = _eval_literal(policy_kwargs, path, "policy_kwargs")
    if not isinstance(policy_kwargs, dict):
        raise ConfigError(f"{path}: key 'policy_kwargs' must be a dict, got {policy_kwargs!r}")
    env_kwargs = hp.get("env_kwargs", {}) or {}
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"{path}: key 'env_kwargs' must be a mapping, got {env_kwargs!r}")
    algo_kwargs = {k: v for k, v in hp.items() if k not in ZOO_KEYS}
    for key in ("learning_rate", "clip_range"):
        if key in algo_kwargs:
            algo_kwargs[key] = _schedule(algo_kwargs[key], path, key)
    if "train_freq" in algo_kwargs and isinstance(algo_kwargs["train_freq"], list):
        algo_kwargs["train_freq"] = tuple(algo_kwargs["train_freq"])
    return TrainConfig(
        path=path,
        algo=algo,
        n_envs=n_envs,
        n_timesteps=n_timesteps,
        policy=policy,
        normalize=normalize,
        policy_kwargs=policy_kwargs,
        env_kwargs=env_kwargs,
        algo_kwargs=algo_kwargs,
        raw=hp,
    )


def load_project_config(path: str | Path | None) -> dict[str, Any]:
    """Project settings; ``None`` reads ``configs/project.yml`` next to the package if present."""
    if path is None:
        candidate = Path(__file__).resolve().parent.parent / "configs" / "project.yml"
        if not candidate.is_file():
            return {}
        path = candidate
    data = load_yaml(path)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    allowed = {"evaluation", "controllers", "tuning"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key(s) {unknown}; allowed: {sorted(allowed)}")
    for key in allowed:
        if key in data and not isinstance(data[key], dict):
            raise ConfigError(f"{path}: key {key!r} must hold a mapping")
    return data


def tuned_controller_params() -> dict[str, dict[str, Any]]:
    """Parameters of the classical controllers as tuned by ``rover-soil tune`` (package data)."""
    path = PACKAGE_DATA / "controllers.yml"
    if not path.is_file():
        return {}
    data = load_yaml(path) or {}
    return dict(data.get("controllers", {}))
