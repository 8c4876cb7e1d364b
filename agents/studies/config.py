"""The sweep YAML of ``rover-soil sweep``: strict validation, naming the file and the key in every error.

A sweep file (``configs/sweep.yml``) holds these top-level keys (only ``algorithms`` is required)::

    name: headline                  # Tune experiment name (letters, digits, ., _, -)
    seeds: 5                        # seeds 0..4, or a list of seeds [0, 3, 7]
    algorithms:                     # one entry per algorithm (ppo, sac)
      ppo:
        config: ppo                 # RL-Zoo config: a path (relative to the sweep file) or a packaged name
        timesteps: 2000000          # training timesteps of every trial
        eval_freq: 100000           # timesteps between the evaluations reported to Tune (also the checkpoints)
        hyperparameters: {}         # fixed overrides of the config: constructor arguments or n_envs
    env_kwargs: {}                  # fixed RoverSoilDrop-v0 arguments of every trial
    search_space:
      env_kwargs: {damping_ratio: {grid: [0.3, 0.0]}}
      hyperparameters: {ppo: {learning_rate: {loguniform: [1.0e-4, 1.0e-3]}}}
    search: {algorithm: grid, num_samples: 1, max_concurrent_trials: null}
    scheduler: {type: asha, grace_period: 200000, reduction_factor: 3}   # or null
    resources: {cpus_per_trial: 1}
    failure: {max_failures: 2}
    evaluation: {episodes: 50, scenarios: 200, seed: 2024, baselines: [pump]}
    storage_path: null              # where Tune keeps its state (default: the study folder)

A search-space entry is one mapping of ``grid``, ``choice`` (lists of values), ``uniform``,
``loguniform`` (``[low, high]``) or ``randint`` (``[low, high)``, integers). Every value and bound is
checked with the rules of the training configs (:mod:`agents.training.schema`) and the env's own checks.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rover_soil_env.envs.spec import ENV_ID, HARD_ENV_ID

from agents.training.schema import ConfigError
from agents.training.config import (
    FRAME_STACK,
    check_env_kwargs,
    config_env_id,
    load_yaml,
    resolve_config_path,
    train_config_from_data,
)
from agents.training.wrappers import unevaluable_wrappers
from agents.training.schema import HYPERPARAMETERS, Rule, check_value
from agents.control.controllers import CLASSICAL

__all__ = [
    "ALGORITHMS",
    "DISTRIBUTIONS",
    "SEARCH_ALGORITHMS",
    "AlgorithmSpec",
    "SweepConfig",
    "grid_points",
    "load_sweep_config",
    "merged_zoo_config",
]

ALGORITHMS = ("ppo", "sac", "recurrent-ppo")
#: Search-space kinds; ``grid`` axes are crossed, the others sampled.
DISTRIBUTIONS = ("grid", "choice", "uniform", "loguniform", "randint")
#: ``search.algorithm``: ``grid`` and ``random`` both run Tune's BasicVariantGenerator
#: (grid axes crossed, distributions sampled ``num_samples`` times); ``optuna`` runs OptunaSearch.
SEARCH_ALGORITHMS = ("grid", "random", "optuna")
#: Zoo keys a sweep may override besides the algorithm's constructor arguments.
ZOO_OVERRIDES = {"n_envs": Rule("int", 1, 4096), "frame_stack": FRAME_STACK}
METRIC = "eval_success_rate"

_TOP = {
    "name",
    "seeds",
    "algorithms",
    "env_kwargs",
    "search_space",
    "search",
    "scheduler",
    "resources",
    "failure",
    "evaluation",
    "storage_path",
}
_ALGO_KEYS = {"config", "timesteps", "eval_freq", "hyperparameters"}
_SEARCH = {"algorithm", "num_samples", "max_concurrent_trials"}
_SCHEDULER = {"type", "grace_period", "reduction_factor"}
_EVALUATION = {
    "episodes": Rule("int", 1, 1e5),
    "scenarios": Rule("int", 1, 1e6),
    "seed": Rule("int", 0, 2**63 - 1),
}
_TIMESTEPS = Rule("int", 1, 1e10)


@dataclass
class AlgorithmSpec:
    """One algorithm of a study.

    Attributes:
        config_path: The RL-Zoo config the trials start from.
        base: Its parsed content (the hyperparameters under its env id).
        timesteps: Training timesteps of each trial.
        eval_freq: Timesteps between evaluations reported to Tune (and checkpoints).
        hyperparameters: Fixed overrides of the config.
        space: Swept hyperparameters ``{name: {kind: values}}``.
    """

    config_path: str
    base: dict[str, Any]
    timesteps: int
    eval_freq: int
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    space: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: The tier the config trains on (its top-level key).
    env_id: str = ENV_ID


@dataclass
class SweepConfig:
    """A validated sweep file (see the module docstring); plain data, JSON-serialisable."""

    path: str
    name: str
    seeds: list[int]
    algorithms: dict[str, AlgorithmSpec]
    env_kwargs: dict[str, Any]
    env_space: dict[str, dict[str, Any]]
    search_algorithm: str = "grid"
    num_samples: int = 1
    max_concurrent_trials: int | None = None
    scheduler: dict[str, Any] | None = None
    cpus_per_trial: int = 1
    max_failures: int = 2
    eval_episodes: int = 50
    scenarios: int = 200
    eval_seed: int = 2024
    baselines: list[str] = field(default_factory=lambda: ["pump"])
    storage_path: str | None = None

    @property
    def env_id(self) -> str:
        """The study's tier: its algorithms' (one for all, checked when loading)."""
        return next(iter(self.algorithms.values())).env_id

    def to_json(self) -> dict[str, Any]:
        """Everything needed to resume the study without the original files (base configs included)."""
        doc = dict(self.__dict__)
        doc["algorithms"] = {k: dict(v.__dict__) for k, v in self.algorithms.items()}
        return copy.deepcopy(doc)

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> SweepConfig:
        """The inverse of :meth:`to_json` (a study folder's ``study.json``)."""
        doc = copy.deepcopy(doc)
        doc["algorithms"] = {k: AlgorithmSpec(**v) for k, v in doc["algorithms"].items()}
        return cls(**doc)


def _err(path: Path, key: str, text: str) -> ConfigError:
    return ConfigError(f"{path}: key {key!r}: {text}")


def _mapping(path: Path, key: str, value: Any, allowed: set[str] | None = None) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise _err(path, key, f"must be a mapping, got {value!r}")
    if allowed is not None:
        unknown = sorted(set(value) - allowed)
        if unknown:
            raise ConfigError(
                f"{path}: unknown key(s) {[f'{key}.{k}' if key else k for k in unknown]}; allowed: {sorted(allowed)}"
            )
    return value


def _int(path: Path, key: str, value: Any, low: int, high: float = math.inf) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        rng = f"in [{low}, {int(high)}]" if math.isfinite(high) else f">= {low}"
        raise _err(path, key, f"must be an integer {rng}, got {value!r}")
    return value


def _check_distribution(path: Path, key: str, spec: Any, check: Any) -> dict[str, Any]:
    """One search-space entry ``{kind: values}``; ``check(key, value)`` validates one value."""
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        raise _err(
            path, key, f"must be a mapping with one of {list(DISTRIBUTIONS)} (e.g. {{grid: [0.3, 0.0]}}), got {spec!r}"
        )
    kind, values = next(iter(spec.items()))
    where = f"{key}.{kind}"
    if not isinstance(values, list) or not values:
        raise _err(path, where, f"must be a non-empty list, got {values!r}")
    if kind in ("uniform", "loguniform", "randint"):
        if len(values) != 2:
            raise _err(path, where, f"must be [low, high], got {values!r}")
        lo, hi = values
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise _err(path, where, f"bounds must be finite numbers, got {values!r}")
        if not lo < hi:
            raise _err(path, where, f"must have low < high, got {values!r}")
        if kind == "loguniform" and lo <= 0:
            raise _err(path, where, f"needs low > 0, got {values!r}")
        if kind == "randint" and not all(float(v).is_integer() for v in values):
            raise _err(path, where, f"bounds must be integers, got {values!r}")
        # every sampled value lies in [lo, hi] (randint: [lo, hi - 1])
        for v in (lo, hi - 1 if kind == "randint" else hi):
            check(where, int(v) if kind == "randint" else v)
    else:
        for v in values:
            check(where, v)
    return {kind: list(values)}


def _hyperparameter_checker(path: Path, algo: str) -> Any:
    rules = {**HYPERPARAMETERS[algo], **ZOO_OVERRIDES}

    def check(key: str, name: str, value: Any) -> None:
        if name not in rules:
            raise _err(path, key, f"is not a hyperparameter of {algo} a sweep may set; allowed: {sorted(rules)}")
        try:
            check_value(name, value, rules[name])
        except ValueError as exc:
            raise _err(path, key, str(exc)) from None

    return check


def merged_zoo_config(algo: AlgorithmSpec, hyperparameters: dict[str, Any], env_kwargs: dict[str, Any]) -> dict:
    """The zoo config document of one trial: the base config with ``hyperparameters`` and ``env_kwargs`` set.

    ``n_timesteps`` is the algorithm's ``timesteps``; ``env_kwargs`` replace the base config's.
    """
    hp = {**copy.deepcopy(algo.base), **hyperparameters, "n_timesteps": int(algo.timesteps)}
    merged_env = {**(hp.get("env_kwargs") or {}), **env_kwargs}
    if merged_env:
        hp["env_kwargs"] = merged_env
    else:
        hp.pop("env_kwargs", None)
    return {algo.env_id: hp}


def _load_algorithm(path: Path, name: str, doc: Any, env_kwargs: dict[str, Any]) -> AlgorithmSpec:
    where = f"algorithms.{name}"
    doc = _mapping(path, where, doc, _ALGO_KEYS)
    for key in ("config", "timesteps", "eval_freq"):
        if key not in doc:
            raise ConfigError(f"{path}: missing required key '{where}.{key}'")
    if not isinstance(doc["config"], str):
        raise _err(path, f"{where}.config", f"must be a path or a packaged config name, got {doc['config']!r}")
    candidate = Path(doc["config"])
    if not candidate.is_absolute() and (path.parent / candidate).is_file():
        candidate = path.parent / candidate
    try:
        config_path = resolve_config_path(candidate if candidate.is_file() else doc["config"])
    except ConfigError as exc:
        raise _err(path, f"{where}.config", str(exc)) from None
    base_doc = load_yaml(config_path)
    train_config_from_data(base_doc, config_path, name)  # the base config itself must be valid
    env_id = config_env_id(base_doc, config_path)
    blockers = unevaluable_wrappers(base_doc[env_id], config_path)
    if blockers:
        raise _err(
            path,
            f"{where}.config",
            f"{config_path} trains with {'; '.join(blockers)}, which the held-out evaluation of a trial "
            "(on the native batch of rovers) cannot apply",
        )
    timesteps = _int(path, f"{where}.timesteps", doc["timesteps"], 1, _TIMESTEPS.high)
    eval_freq = _int(path, f"{where}.eval_freq", doc["eval_freq"], 1, _TIMESTEPS.high)
    if eval_freq > timesteps:
        raise _err(path, f"{where}.eval_freq", f"must be at most timesteps = {timesteps}, got {eval_freq}")
    check = _hyperparameter_checker(path, name)
    fixed = _mapping(path, f"{where}.hyperparameters", doc.get("hyperparameters"))
    for key, value in fixed.items():
        check(f"{where}.hyperparameters.{key}", key, value)
    spec = AlgorithmSpec(str(config_path), dict(base_doc[env_id]), timesteps, eval_freq, dict(fixed), env_id=env_id)
    try:
        train_config_from_data(merged_zoo_config(spec, fixed, env_kwargs), path, name)
    except ConfigError as exc:
        raise ConfigError(f"{exc} (in {where} merged with its config {config_path})") from None
    return spec


def grid_points(space: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Every combination of the ``grid`` axes of ``space`` (one empty point when there are none)."""
    axes = {k: s["grid"] for k, s in space.items() if "grid" in s}
    return [dict(zip(axes, values)) for values in itertools.product(*axes.values())]


def _check_grid_points(
    path: Path, algo: str, spec: AlgorithmSpec, env_kwargs: dict[str, Any], env_space: dict[str, dict[str, Any]]
) -> None:
    """Each grid point of ``algo`` merged with its config is a valid training config (up to 1000 points)."""
    for hp in grid_points(spec.space)[:1000]:
        for env in grid_points(env_space)[:10]:
            doc = merged_zoo_config(spec, {**spec.hyperparameters, **hp}, {**env_kwargs, **env})
            try:
                train_config_from_data(doc, path, algo)
            except ConfigError as exc:
                raise ConfigError(f"{exc} (grid point {algo} {hp} {env} merged with {spec.config_path})") from None


def load_sweep_config(path: str | Path) -> SweepConfig:
    """Load and validate a sweep file (a path, or the name of a packaged one such as ``sweep``).

    Raises:
        ConfigError: naming the file and the offending key, with the allowed values or range.
    """
    path = resolve_config_path(path)
    data = load_yaml(path)
    doc = _mapping(path, "", data, _TOP)
    if "algorithms" not in doc:
        raise ConfigError(f"{path}: missing required key 'algorithms' (a mapping of {list(ALGORITHMS)})")
    name = doc.get("name", "sweep")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9._-]{1,64}", name):
        raise _err(path, "name", f"must be 1-64 letters, digits, '.', '_' or '-', got {name!r}")
    seeds = _load_seeds(path, doc.get("seeds", 1))
    env_kwargs = _mapping(path, "env_kwargs", doc.get("env_kwargs"))

    algos_doc = _mapping(path, "algorithms", doc["algorithms"], set(ALGORITHMS))
    if not algos_doc:
        raise _err(path, "algorithms", f"must name at least one of {list(ALGORITHMS)}")
    algorithms = {a: _load_algorithm(path, a, algos_doc[a], env_kwargs) for a in algos_doc}
    env_id = _study_tier(path, algorithms, env_kwargs)
    env_space = _load_search_space(path, doc.get("search_space"), env_kwargs, algorithms, env_id)
    for algo, spec in algorithms.items():
        _check_grid_points(path, algo, spec, env_kwargs, env_space)
    search_algorithm, num_samples, concurrent = _load_search(path, doc.get("search"), algorithms, env_space, seeds)
    scheduler = _load_scheduler(path, doc.get("scheduler"), algorithms)

    resources = _mapping(path, "resources", doc.get("resources"), {"cpus_per_trial"})
    cpus = _int(path, "resources.cpus_per_trial", resources.get("cpus_per_trial", 1), 1, 1024)
    failure = _mapping(path, "failure", doc.get("failure"), {"max_failures"})
    max_failures = _int(path, "failure.max_failures", failure.get("max_failures", 2), 0, 1000)

    storage = doc.get("storage_path")
    if storage is not None and (not isinstance(storage, str) or not storage):
        raise _err(path, "storage_path", f"must be a folder or a URI such as s3://bucket/studies, got {storage!r}")
    cfg = SweepConfig(str(path), name, seeds, algorithms, dict(env_kwargs), env_space, storage_path=storage)
    cfg.search_algorithm, cfg.num_samples, cfg.max_concurrent_trials = search_algorithm, num_samples, concurrent
    cfg.scheduler, cfg.cpus_per_trial, cfg.max_failures = scheduler, cpus, max_failures
    _load_evaluation(path, doc.get("evaluation"), cfg)
    return cfg


def _study_tier(path: Path, algorithms: dict[str, AlgorithmSpec], env_kwargs: dict[str, Any]) -> str:
    """The one tier of every algorithm's config (a study compares learners on one tier; the fixed
    ``env_kwargs`` were checked for it with each algorithm's merged config). A hard-tier study
    takes no ``ranges`` or ``noise``: its held-out evaluation is on the tier's shipped set, with
    its own ranges."""
    tiers = {a: spec.env_id for a, spec in algorithms.items()}
    if len(set(tiers.values())) > 1:
        raise _err(path, "algorithms", f"the configs train on different tiers ({tiers}); a study uses one")
    env_id = next(iter(tiers.values()))
    fixed = sorted({"ranges", "noise"} & set(env_kwargs))
    if env_id == HARD_ENV_ID and fixed:
        raise _err(
            path, "env_kwargs", f"sets {fixed}: a {HARD_ENV_ID} study trains and evaluates on the tier's own ranges and noise"
        )
    return env_id


def _load_seeds(path: Path, seeds_doc: Any) -> list[int]:
    """The ``seeds``: a count ``N`` (seeds ``0 .. N - 1``) or a list of distinct seeds."""
    if isinstance(seeds_doc, list):
        if not seeds_doc:
            raise _err(path, "seeds", "must be a positive integer or a non-empty list of seeds")
        seeds = [_int(path, "seeds", s, 0, 2**32 - 1) for s in seeds_doc]
        if len(set(seeds)) != len(seeds):
            raise _err(path, "seeds", f"must not repeat a seed, got {seeds_doc!r}")
        return seeds
    return list(range(_int(path, "seeds", seeds_doc, 1, 10_000)))


def _load_search_space(
    path: Path, doc: Any, env_kwargs: dict[str, Any], algorithms: dict[str, AlgorithmSpec], env_id: str = ENV_ID
) -> dict[str, dict[str, Any]]:
    """The ``search_space``: returns the env axes and fills in each algorithm's ``space``.

    Every value an axis can take is checked as the trials would use it: an env axis with the
    fixed ``env_kwargs``, a hyperparameter with the rules of its algorithm.
    """
    space = _mapping(path, "search_space", doc, {"env_kwargs", "hyperparameters"})
    env_space: dict[str, dict[str, Any]] = {}
    for key, spec in _mapping(path, "search_space.env_kwargs", space.get("env_kwargs")).items():
        where = f"search_space.env_kwargs.{key}"

        if env_id == HARD_ENV_ID and key in ("ranges", "noise"):
            raise _err(path, where, f"a {HARD_ENV_ID} study trains and evaluates on the tier's own ranges and noise")

        def check_env(k: str, v: Any, key: str = key) -> None:
            check_env_kwargs(path, k, {**env_kwargs, key: v}, env_id)

        env_space[key] = _check_distribution(path, where, spec, check_env)
    hp_space = _mapping(path, "search_space.hyperparameters", space.get("hyperparameters"), set(algorithms))
    for algo, entries in hp_space.items():
        check = _hyperparameter_checker(path, algo)
        rules = {**HYPERPARAMETERS[algo], **ZOO_OVERRIDES}
        for key, spec in _mapping(path, f"search_space.hyperparameters.{algo}", entries).items():
            where = f"search_space.hyperparameters.{algo}.{key}"
            if key in rules and rules[key].kind == "int" and isinstance(spec, dict) and set(spec) & {"uniform", "loguniform"}:
                raise _err(path, where, "is an integer: sample it with randint (or grid, choice), not a real distribution")
            algorithms[algo].space[key] = _check_distribution(
                path, where, spec, lambda k, v, key=key, check=check: check(k, key, v)
            )
        for key in algorithms[algo].space:
            if key in algorithms[algo].hyperparameters:
                raise _err(
                    path,
                    f"search_space.hyperparameters.{algo}.{key}",
                    f"is also fixed in algorithms.{algo}.hyperparameters",
                )
    return env_space


def _load_search(
    path: Path,
    doc: Any,
    algorithms: dict[str, AlgorithmSpec],
    env_space: dict[str, dict[str, Any]],
    seeds: list[int],
) -> tuple[str, int, int | None]:
    """The ``search`` (algorithm, samples, concurrent trials), checked against the space it searches."""
    search = _mapping(path, "search", doc, _SEARCH)
    search_algorithm = search.get("algorithm", "grid")
    if search_algorithm not in SEARCH_ALGORITHMS:
        raise _err(path, "search.algorithm", f"must be one of {list(SEARCH_ALGORITHMS)}, got {search_algorithm!r}")
    num_samples = _int(path, "search.num_samples", search.get("num_samples", 1), 1, 100_000)
    concurrent = search.get("max_concurrent_trials")
    if concurrent is not None:
        concurrent = _int(path, "search.max_concurrent_trials", concurrent, 1, 100_000)
    entries = [(f"search_space.env_kwargs.{k}", s) for k, s in env_space.items()] + [
        (f"search_space.hyperparameters.{a}.{k}", s) for a, spec in algorithms.items() for k, s in spec.space.items()
    ]
    if search_algorithm == "grid":
        for where, s in entries:
            if "grid" not in s:
                raise _err(path, where, f"a {next(iter(s))} distribution needs search.algorithm 'random' or 'optuna'")
    if search_algorithm == "optuna":
        for where, s in entries:
            if "grid" in s:
                raise _err(path, where, "OptunaSearch takes no grid axes: use choice (or search.algorithm grid)")
        if len(algorithms) != 1:
            raise _err(path, "algorithms", f"search.algorithm 'optuna' tunes one algorithm, got {sorted(algorithms)}")
        if len(seeds) != 1:
            raise _err(
                path,
                "seeds",
                "search.algorithm 'optuna' trains one seed per trial: set seeds: 1 (rerun the best "
                "configuration with more seeds in a grid study)",
            )
        if not entries:
            raise _err(path, "search_space", "search.algorithm 'optuna' needs at least one distribution")
    return search_algorithm, num_samples, concurrent


def _load_scheduler(path: Path, doc: Any, algorithms: dict[str, AlgorithmSpec]) -> dict[str, Any] | None:
    """The ASHA ``scheduler`` with its defaults filled in, or None (``scheduler: null`` or none given)."""
    if doc is None:
        return None
    scheduler = dict(_mapping(path, "scheduler", doc, _SCHEDULER))
    if scheduler.get("type") != "asha":
        raise _err(path, "scheduler.type", f"must be 'asha' (or set scheduler: null), got {scheduler.get('type')!r}")
    shortest = min(a.timesteps for a in algorithms.values())
    scheduler["grace_period"] = _int(
        path, "scheduler.grace_period", scheduler.get("grace_period", shortest // 10 or 1), 1, shortest
    )
    scheduler["reduction_factor"] = _int(
        path, "scheduler.reduction_factor", scheduler.get("reduction_factor", 3), 2, 100
    )
    return scheduler


def _load_evaluation(path: Path, doc: Any, cfg: SweepConfig) -> None:
    """The ``evaluation`` mapping into ``cfg`` (episodes, held-out scenarios and seed, baselines)."""

    evaluation = _mapping(path, "evaluation", doc, {*_EVALUATION, "baselines"})
    for key, attr in (("episodes", "eval_episodes"), ("scenarios", "scenarios"), ("seed", "eval_seed")):
        value = evaluation.get(key, getattr(cfg, attr))
        try:
            check_value(f"evaluation.{key}", value, _EVALUATION[key])
        except ValueError as exc:
            raise ConfigError(f"{path}: {exc}") from None
        setattr(cfg, attr, int(value))
    baselines = evaluation.get("baselines", cfg.baselines)
    if not isinstance(baselines, list) or any(b not in CLASSICAL for b in baselines):
        raise _err(path, "evaluation.baselines", f"must be a list of {sorted(CLASSICAL)}, got {baselines!r}")
    cfg.baselines = list(baselines)
