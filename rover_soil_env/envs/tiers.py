"""The benchmark's tiers by env id, and the configuration each builds from its keyword arguments.

``RoverSoilDrop-v0`` takes :class:`~.config.EnvConfig`'s arguments; ``RoverSoilDropHard-v0``
takes ``ranges`` and ``noise`` (mappings of :class:`~.hard.HardRanges` and
:class:`~.hard.SensorNoise` fields, or those objects) and the ``RoverSoilDrop-v0`` arguments it
does not draw itself (:data:`~.hard.TIER_ARGUMENTS`). A training config names its tier by its
top-level key, as an RL-Zoo file names its env.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from .config import EnvConfig, check_config_kwargs
from .hard import HardRanges, SensorNoise, hard_config
from .spec import ENV_ID, HARD_ENV_ID

#: The env ids of the tiers, the default first.
TIERS: tuple[str, ...] = (ENV_ID, HARD_ENV_ID)


def check_tier(env_id: Any) -> str:
    """``env_id`` if it names a tier, else ``ValueError`` listing them."""
    if env_id not in TIERS:
        raise ValueError(f"env id must be one of {list(TIERS)}, got {env_id!r}")
    return str(env_id)


def _part(kind: type, name: str, value: Any) -> Any:
    if value is None or isinstance(value, kind):
        return value if value is not None else kind()
    if not isinstance(value, dict):
        raise ValueError(f"{HARD_ENV_ID} argument {name!r} must be a mapping of {kind.__name__} fields, got {value!r}")
    allowed = sorted(f.name for f in fields(kind) if not f.name.startswith("_"))
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise ValueError(f"{HARD_ENV_ID} argument {name!r}: unknown field(s) {unknown}; allowed: {allowed}")
    return kind(**value)


def hard_arguments(kwargs: dict[str, Any]) -> tuple[HardRanges, SensorNoise, dict[str, Any]]:
    """The ranges, the noise and the remaining ``RoverSoilDrop-v0`` arguments of hard-tier ``kwargs``.

    Raises:
        ValueError: naming the argument or field and its allowed values.
    """
    rest = dict(kwargs)
    ranges = _part(HardRanges, "ranges", rest.pop("ranges", None))
    noise = _part(SensorNoise, "noise", rest.pop("noise", None))
    return ranges, noise, rest


def tier_config(env_id: str, kwargs: dict[str, Any] | None = None) -> EnvConfig:
    """The validated :class:`~.config.EnvConfig` an env of tier ``env_id`` builds from ``kwargs``.

    Raises:
        ValueError: an unknown tier or argument, or a value out of its range (naming it).
    """
    kwargs = dict(kwargs or {})
    if check_tier(env_id) == ENV_ID:
        return EnvConfig(**check_config_kwargs(kwargs))
    ranges, _, rest = hard_arguments(kwargs)
    return hard_config(ranges, rest)


__all__ = ["TIERS", "check_tier", "hard_arguments", "tier_config"]
