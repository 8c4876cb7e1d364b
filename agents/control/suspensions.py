"""The settings of the evaluation: the two suspensions of ``RoverSoilDrop-v0`` and the hard tier."""

from __future__ import annotations

from typing import Any

from rover_soil_env.envs.spec import ENV_ID, HARD_ENV_ID

#: Env arguments of each setting.
SUSPENSIONS: dict[str, dict[str, Any]] = {
    "damped": {"damping_ratio": 0.3},
    "undamped": {"damping_ratio": 0.0},
}
#: What each setting means, for tables.
SUSPENSION_TITLES = {
    "damped": "damping ratio 0.3 with the 200 N actuator",
    "undamped": "damping ratio 0 with the 200 N actuator",
    "hard": f"{HARD_ENV_ID}: rover, actuator, gravity and soil drawn per scenario, noisy sensors",
}
#: Every setting: the suspensions of RoverSoilDrop-v0, and the hard tier's one setting (its rover,
#: damping included, is drawn per scenario: no env arguments).
SETTINGS: dict[str, dict[str, Any]] = {**SUSPENSIONS, "hard": {}}


def check_suspension(name: str) -> str:
    """``name`` if it is a setting of :data:`SETTINGS`, else ``ValueError`` naming the known ones."""
    if name not in SETTINGS:
        raise ValueError(f"suspension must be one of {list(SETTINGS)}, got {name!r}")
    return name


def tier_of(setting: str) -> str:
    """The env id whose scenarios and physics a setting evaluates."""
    return HARD_ENV_ID if check_suspension(setting) == "hard" else ENV_ID


def suspension_for(env_kwargs: dict[str, Any] | None) -> str:
    """The suspension setting whose damping ``env_kwargs`` has (``undamped`` for a damping ratio of 0)."""
    zeta = (env_kwargs or {}).get("damping_ratio", SUSPENSIONS["damped"]["damping_ratio"])
    return "undamped" if float(zeta) == 0.0 else "damped"


def setting_for(env_id: str, env_kwargs: dict[str, Any] | None) -> str:
    """The setting that evaluates a run of tier ``env_id`` with ``env_kwargs``: ``hard`` for the
    hard tier, else :func:`suspension_for`."""
    return "hard" if env_id == HARD_ENV_ID else suspension_for(env_kwargs)
