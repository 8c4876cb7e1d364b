"""The two suspension settings of the evaluation: the env arguments of each."""

from __future__ import annotations

from typing import Any

#: Env arguments of each setting.
SUSPENSIONS: dict[str, dict[str, Any]] = {
    "damped": {"damping_ratio": 0.3},
    "undamped": {"damping_ratio": 0.0},
}
#: What each setting means, for tables.
SUSPENSION_TITLES = {
    "damped": "damping ratio 0.3 with the 200 N actuator",
    "undamped": "damping ratio 0 with the 200 N actuator",
}


def check_suspension(name: str) -> str:
    """``name`` if it is a suspension setting, else ``ValueError`` naming the known ones."""
    if name not in SUSPENSIONS:
        raise ValueError(f"suspension must be one of {list(SUSPENSIONS)}, got {name!r}")
    return name


def suspension_for(env_kwargs: dict[str, Any] | None) -> str:
    """The suspension setting whose damping ``env_kwargs`` has (``undamped`` for a damping ratio of 0)."""
    zeta = (env_kwargs or {}).get("damping_ratio", SUSPENSIONS["damped"]["damping_ratio"])
    return "undamped" if float(zeta) == 0.0 else "damped"
