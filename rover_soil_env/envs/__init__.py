"""Gymnasium environments of rover-soil-env.

Modules: :mod:`.spec` (observation and reward tables), :mod:`.config` (:class:`EnvConfig`,
the scenario sampler), :mod:`.core` (the compiled step and its layouts), :mod:`.batch`
(:class:`RoverBatch`, the batched episode core),
:mod:`.rover_soil_drop` (the single env), :mod:`.vector` (the native vector env),
:mod:`.hard` and :mod:`.rover_soil_drop_hard` (the hard tier, ``RoverSoilDropHard-v0``) and
:mod:`.rendering`. The names below load lazily, so that :mod:`.spec` and :mod:`.config` can be
used without importing Gymnasium.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "DEFAULT_MAX_EPISODE_STEPS": ".spec",
    "RoverSoilDropEnv": ".rover_soil_drop",
    "RoverSoilDropVectorEnv": ".vector",
    "RoverBatch": ".batch",
    "EnvConfig": ".config",
    "Scenarios": ".config",
    "sample_scenarios": ".config",
    "ENV_ID": ".spec",
    "HARD_ENV_ID": ".spec",
    "RoverSoilDropHardEnv": ".rover_soil_drop_hard",
    "HardRanges": ".hard",
    "RoverVariant": ".hard",
    "SensorNoise": ".hard",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
