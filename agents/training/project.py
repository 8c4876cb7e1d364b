"""The project config (``configs/project.yml``): evaluation defaults, controller parameters, tuning grid.

Settings that are not hyperparameters (RL Zoo would reject them in ``ppo.yml``/``sac.yml``):
``evaluation`` (scenario count, seed, env arguments of ``rover-soil evaluate``), ``controllers``
(overrides of the tuned parameters of the classical controllers) and ``tuning`` (the grid of
``rover-soil tune``). Every error names the file and the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from agents.control.controllers import CLASSICAL, make_classical
from agents.training.config import PACKAGED_CONFIGS, check_env_kwargs, load_yaml, resolve_config_path
from agents.training.schema import ConfigError, Rule, check_mapping
from rover_soil_env.files import short


def load_project_config(path: str | Path | None) -> dict[str, Any]:
    """Project settings; ``None`` reads the packaged ``configs/project.yml``."""
    if path is None:
        candidate = PACKAGED_CONFIGS / "project.yml"
        if not candidate.is_file():
            return {}
        path = candidate
    path = resolve_config_path(path)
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
    _check_project(Path(path), data)
    return data


#: ``evaluation`` keys of the project config.
EVALUATION_KEYS = {"scenarios": Rule("int", 1, 1e6), "seed": Rule("int", 0, 2**63 - 1)}


def _check_project(path: Path, data: dict[str, Any]) -> None:
    """Nested keys and values of the project config (file and key named in every error)."""
    evaluation = data.get("evaluation", {})
    try:
        check_mapping("evaluation.", {k: v for k, v in evaluation.items() if k != "env_kwargs"}, EVALUATION_KEYS)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}".replace("allowed: [", "allowed: ['env_kwargs', ")) from None
    env_kwargs = evaluation.get("env_kwargs", {}) or {}
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"{path}: key 'evaluation.env_kwargs' must be a mapping, got {short(env_kwargs)}")
    check_env_kwargs(path, "evaluation.env_kwargs", env_kwargs)
    for name, params in data.get("controllers", {}).items():
        if name not in CLASSICAL or not isinstance(params, dict):
            raise ConfigError(
                f"{path}: key 'controllers.{name}' must name a classical controller {sorted(CLASSICAL)} "
                f"and hold a mapping of its parameters"
            )
        try:
            make_classical(name, {name: params})
        except ValueError as exc:
            raise ConfigError(f"{path}: key 'controllers.{name}': {exc}") from None
    tuning = data.get("tuning", {})
    unknown = sorted(set(tuning) - {"grid"})
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {[f'tuning.{k}' for k in unknown]}; allowed: ['grid']")
    for name, axes in (tuning.get("grid") or {}).items():
        if name not in CLASSICAL or not isinstance(axes, dict):
            raise ConfigError(f"{path}: key 'tuning.grid.{name}' must name a classical controller with a mapping")
        for param, values in axes.items():
            if not isinstance(values, list) or not values:
                raise ConfigError(f"{path}: key 'tuning.grid.{name}.{param}' must be a non-empty list")
            for value in values:
                try:
                    make_classical(name, {name: {param: value}})
                except ValueError as exc:
                    raise ConfigError(f"{path}: key 'tuning.grid.{name}.{param}': {exc}") from None
