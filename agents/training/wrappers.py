"""The wrappers a training config may name (``env_wrapper``, ``vec_env_wrapper``, ``frame_stack``...): which ones, and how they are built.

A config names wrappers by dotted class name; only known wrappers are imported unless
:data:`TRUST_WRAPPER_MODULES_ENV` is set, because importing a module runs its code.
"""

from __future__ import annotations

import importlib
import inspect
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.training.schema import (
    ConfigError,
)
from rover_soil_env.files import short

#: Zoo keys naming wrapper classes: the class each entry must subclass, as ``(module, name)``.
WRAPPER_KEYS = {
    "env_wrapper": ("gymnasium", "Wrapper"),
    "vec_env_wrapper": ("stable_baselines3.common.vec_env", "VecEnvWrapper"),
}


#: The wrapper classes a config may name without :data:`TRUST_WRAPPER_MODULES_ENV`, per key, as
#: ``{module: classes}``: the zoo's, Gymnasium's and SB3's wrappers that take plain keyword
#: arguments (no callables) and fit a Box observation and action. Only these exact names are
#: resolved: importing a module runs its top-level code, and some modules of allowed packages
#: are scripts (``rl_zoo3.benchmark`` parses ``sys.argv`` and reads YAML unsafely), so a config
#: handed to you can never make the project import anything else.
KNOWN_WRAPPERS: dict[str, dict[str, tuple[str, ...]]] = {
    "env_wrapper": {
        "gymnasium.wrappers": (
            "TimeLimit",
            "RecordEpisodeStatistics",
            "OrderEnforcing",
            "PassiveEnvChecker",
            "ClipAction",
            "RescaleAction",
            "StickyAction",
            "RepeatAction",
            "ClipReward",
            "NormalizeReward",
            "NormalizeObservation",
            "RescaleObservation",
            "DtypeObservation",
            "FlattenObservation",
            "ReshapeObservation",
            "FrameStackObservation",
            "DelayObservation",
            "TimeAwareObservation",
            "MaxAndSkipObservation",
        ),
        "gymnasium.wrappers.common": ("TimeLimit", "RecordEpisodeStatistics", "OrderEnforcing", "PassiveEnvChecker"),
        "rl_zoo3.wrappers": (
            "TruncatedOnSuccessWrapper",
            "ActionNoiseWrapper",
            "ActionSmoothingWrapper",
            "DelayedRewardWrapper",
            "HistoryWrapper",
            "FrameSkip",
        ),
        "sb3_contrib.common.wrappers": ("TimeFeatureWrapper",),
    },
    "vec_env_wrapper": {
        "stable_baselines3.common.vec_env": ("VecMonitor", "VecFrameStack", "VecCheckNan"),
    },
}


#: Environment variable that, set to ``1``, lets configs name wrappers from any importable module.
TRUST_WRAPPER_MODULES_ENV = "ROVER_SOIL_TRUST_WRAPPER_MODULES"


#: Wrappers that change neither observations nor actions (episode bookkeeping and time limits):
#: a policy trained with them is evaluated on the native batch as it is (:func:`unevaluable_wrappers`).
OBSERVATION_NEUTRAL_WRAPPERS = frozenset(
    {
        "gymnasium.wrappers.TimeLimit",
        "gymnasium.wrappers.common.TimeLimit",
        "gymnasium.wrappers.RecordEpisodeStatistics",
        "gymnasium.wrappers.common.RecordEpisodeStatistics",
        "stable_baselines3.common.monitor.Monitor",
        "stable_baselines3.common.vec_env.VecMonitor",
        "stable_baselines3.common.vec_env.vec_monitor.VecMonitor",
    }
)


_DOTTED = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)+")


@dataclass(frozen=True)
class WrapperSpec:
    """One entry of a zoo ``env_wrapper`` or ``vec_env_wrapper`` list: a class and its keyword arguments."""

    name: str
    cls: type
    kwargs: dict[str, Any]

    def __call__(self, env: Any) -> Any:
        """``cls(env, **kwargs)``: the wrapped env (a gym env or a VecEnv)."""
        return self.cls(env, **self.kwargs)

    def document(self) -> dict[str, dict[str, Any]]:
        """The zoo form ``{name: kwargs}`` (what ``config.yml`` records)."""
        return {self.name: dict(self.kwargs)}


def apply_wrappers(env: Any, wrappers: list[WrapperSpec]) -> Any:
    """``env`` wrapped by each of ``wrappers`` in turn (the first innermost, as in the zoo)."""
    for wrapper in wrappers:
        env = wrapper(env)
    return env


def wrapper_entries(value: Any, path: str | Path, key: str) -> list[tuple[str, dict[str, Any]]]:
    """The ``(dotted name, kwargs)`` pairs of a zoo wrapper value, in order, without importing anything.

    Accepted, as ``rl_zoo3.utils.get_wrapper_class`` reads them: null (no wrapper),
    ``"module.Class"``, ``{"module.Class": {kwargs}}`` or a list of those.

    Raises:
        ConfigError: naming the file, the key and the accepted forms.
    """
    forms = "'module.Class', {'module.Class': {keyword: value}} or a list of those"
    if value is None:
        return []
    entries = []
    for item in value if isinstance(value, list) else [value]:
        kwargs: Any
        if isinstance(item, str):
            name, kwargs = item, {}
        elif isinstance(item, dict) and len(item) == 1:
            name, kwargs = next(iter(item.items()))
        else:
            raise ConfigError(f"{path}: key {key!r} must be {forms}, got {item!r}")
        if not isinstance(name, str) or not _DOTTED.fullmatch(name):
            raise ConfigError(f"{path}: key {key!r}: {name!r} is not a dotted class name 'module.Class' ({forms})")
        if not isinstance(kwargs, dict) or not all(isinstance(k, str) for k in kwargs):
            raise ConfigError(
                f"{path}: key {key!r}: the arguments of {name} must be a mapping of keywords, got {kwargs!r}"
            )
        entries.append((name, dict(kwargs)))
    return entries


def known_wrapper_names(key: str) -> list[str]:
    """The dotted names of :data:`KNOWN_WRAPPERS` for ``key`` (``env_wrapper`` or ``vec_env_wrapper``)."""
    return [f"{module}.{cls}" for module, classes in KNOWN_WRAPPERS[key].items() for cls in classes]


def resolve_wrappers(value: Any, path: str | Path, key: str) -> list[WrapperSpec]:
    """The classes of a zoo ``env_wrapper`` / ``vec_env_wrapper`` value (``key``), checked.

    A name is resolved only if it is one of :data:`KNOWN_WRAPPERS` (its module, which is known to
    be safe to import, is imported and the class read from it), or, when the environment variable
    :data:`TRUST_WRAPPER_MODULES_ENV` is ``1``, from any importable module (an import runs the
    module's top-level code, so a config handed to you cannot make it import anything else, not
    even another module of an allowed package). The attribute must be a class, a subclass
    of the key's base (:data:`WRAPPER_KEYS`), and accept the keyword arguments (checked on its
    signature, without calling it). ``VecNormalize`` is refused: ``normalize`` sets it up, and
    its statistics are what the run folder saves.

    Raises:
        ConfigError: naming the file, the key, the class and what is allowed.
    """
    entries = wrapper_entries(value, path, key)
    if not entries:
        return []
    base_module, base_name = WRAPPER_KEYS[key]
    base = getattr(importlib.import_module(base_module), base_name)
    allowed = f"a subclass of {base_module}.{base_name}"
    wrappers = []
    for name, kwargs in entries:
        module_name, _, class_name = name.rpartition(".")
        known = class_name in KNOWN_WRAPPERS[key].get(module_name, ())
        if not known and os.environ.get(TRUST_WRAPPER_MODULES_ENV) != "1":
            raise ConfigError(
                f"{path}: key {key!r}: {short(name)} is not a known wrapper, and only known wrappers are "
                f"imported (importing a module runs its code); known: {', '.join(known_wrapper_names(key))}; "
                f"set {TRUST_WRAPPER_MODULES_ENV}=1 to import a module you trust"
            )
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:  # noqa: BLE001 - any failure of the import is the config's error
            raise ConfigError(
                f"{path}: key {key!r}: cannot import module {module_name!r} of {name} ({exc!r}); "
                f"the value must name {allowed}"
            ) from None
        cls = getattr(module, class_name, None)
        if not isinstance(cls, type):
            what = "has no attribute" if cls is None else f"has {type(cls).__name__}, not a class, as"
            raise ConfigError(f"{path}: key {key!r}: module {module_name!r} {what} {class_name!r}; expected {allowed}")
        if not issubclass(cls, base):
            raise ConfigError(f"{path}: key {key!r}: {name} is not {allowed}")
        if key == "vec_env_wrapper":
            from stable_baselines3.common.vec_env import VecNormalize

            if issubclass(cls, VecNormalize):
                raise ConfigError(f"{path}: key {key!r}: {name}: set up normalisation with the key 'normalize'")
        try:
            signature = inspect.signature(cls)
        except (TypeError, ValueError):  # no signature to check against (a C type): the call will tell
            signature = None
        if signature is not None:
            try:
                signature.bind(None, **kwargs)
            except TypeError as exc:
                raise ConfigError(f"{path}: key {key!r}: {name} does not take the arguments {kwargs} ({exc})") from None
        wrappers.append(WrapperSpec(name, cls, kwargs))
    return wrappers


def unevaluable_wrappers(hyperparameters: dict[str, Any], path: str | Path) -> list[str]:
    """The wrappers of a run's ``hyperparameters`` that change what its policy observes or does.

    ``rover-soil evaluate`` runs policies on the native batch of rovers, with no per-env gym
    wrapper or VecEnv wrapper; only :data:`OBSERVATION_NEUTRAL_WRAPPERS` can be left out there
    without showing the policy other observations. A ``frame_stack`` is not listed: the
    evaluation stacks the observations itself (:class:`agents.training.policies.FrameStack`).
    Reads names only (imports nothing). Each item reads like ``"env_wrapper: module.Class"``.
    """
    found = []
    for key in WRAPPER_KEYS:
        for name, _ in wrapper_entries(hyperparameters.get(key), path, key):
            if name not in OBSERVATION_NEUTRAL_WRAPPERS:
                found.append(f"{key}: {name}")
    return found
