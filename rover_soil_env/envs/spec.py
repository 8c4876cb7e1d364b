"""The observation and reward specification of ``RoverSoilDrop-v0``: one table each.

Everything that reads or writes an observation or a reward term by position takes its index
from here: the compiled step (:mod:`.core`), the controllers and the evaluation
(:mod:`agents`), the env docstring and the docs tables (generated from
:func:`observation_markdown` and :func:`reward_markdown`). Trained policies store
:func:`observation_signature` and refuse to load against a different one.

Changing the observation (adding, removing, reordering or re-scaling a field) is a new
specification: bump :data:`SPEC_VERSION`, regenerate the docs tables
(``python -m tools.docs_tables --write``) and retrain the shipped policies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_MAX_EPISODE_STEPS",
    "ENV_ID",
    "OBSERVATIONS",
    "REWARD_TERMS",
    "SPEC_VERSION",
    "ObservationField",
    "RewardTerm",
    "observation_bounds",
    "observation_fields",
    "observation_index",
    "observation_markdown",
    "observation_names",
    "observation_signature",
    "reward_markdown",
    "check_observation_signature",
]

#: The environment id registered with Gymnasium.
ENV_ID = "RoverSoilDrop-v0"
#: Version of the observation specification (bumped on any change to :data:`OBSERVATIONS`).
SPEC_VERSION = 1
#: Truncation of the registered env: 250 control periods, 5 s at the default 0.02 s.
DEFAULT_MAX_EPISODE_STEPS = 250


@dataclass(frozen=True)
class ObservationField:
    """One entry of the observation vector.

    Attributes:
        name: Identifier (used by controllers and in stored policies).
        unit: SI unit (``"-"``: dimensionless).
        low, high: Box bounds; ``high=None`` means the rover's wheel radius [m].
        description: One line for the docs.
        privileged: Only in ``observation_mode="privileged"`` (the soil, unknown to a rover).
    """

    name: str
    unit: str
    low: float
    high: float | None
    description: str
    privileged: bool = False


OBSERVATIONS: tuple[ObservationField, ...] = (
    ObservationField("stroke", "m", -0.5, 0.5, "suspension stroke: spring compression minus its static value"),
    ObservationField("stroke_rate", "m/s", -20.0, 20.0, "stroke rate (compression rate)"),
    ObservationField("body_velocity", "m/s", -20.0, 20.0, "body vertical velocity (down +)"),
    ObservationField(
        "body_acceleration",
        "m/s^2",
        -2000.0,
        2000.0,
        "body vertical acceleration, mean over the last control period (down +)",
    ),
    ObservationField("wheel_depth", "m", -5.0, None, "wheel depth: lowest rim point below the undisturbed surface"),
    ObservationField("contact", "-", 0.0, 1.0, "contact flag (1 while the wheel touches the rut bottom)"),
    ObservationField("last_action", "-", -1.0, 1.0, "last action"),
    ObservationField("soil_n", "-", 0.0, 2.0, "soil sinkage exponent n", privileged=True),
    ObservationField(
        "soil_log10_k1", "log10 Pa", 0.0, 9.0, "log10 of k1 in Pa (k1 < 1 Pa shown as 0)", privileged=True
    ),
    ObservationField("soil_log10_k2", "log10 N/m^3", 0.0, 10.0, "log10 of k2 in N/m^3", privileged=True),
)
_NAMES = tuple(f.name for f in OBSERVATIONS)

# Indices for the compiled step and the controllers (numba reads them as constants).
OBS_STROKE = _NAMES.index("stroke")
OBS_STROKE_RATE = _NAMES.index("stroke_rate")
OBS_BODY_VELOCITY = _NAMES.index("body_velocity")
OBS_BODY_ACCELERATION = _NAMES.index("body_acceleration")
OBS_WHEEL_DEPTH = _NAMES.index("wheel_depth")
OBS_CONTACT = _NAMES.index("contact")
OBS_LAST_ACTION = _NAMES.index("last_action")
OBS_SOIL_N = _NAMES.index("soil_n")
OBS_SOIL_LOG10_K1 = _NAMES.index("soil_log10_k1")
OBS_SOIL_LOG10_K2 = _NAMES.index("soil_log10_k2")
#: Size of the default (non-privileged) observation.
N_OBS_DEFAULT = sum(not f.privileged for f in OBSERVATIONS)


@dataclass(frozen=True)
class RewardTerm:
    """One additive term of the per-step reward.

    Attributes:
        name: Identifier; ``info[f"reward_{name}"]`` carries the term.
        weight_arg: The env argument holding its weight (>= 0; the sign is fixed).
        default_weight: Its default.
        unit: Unit of the weight.
        formula: The term per step of length ``dt``, as documented.
    """

    name: str
    weight_arg: str
    default_weight: float
    unit: str
    formula: str


REWARD_TERMS: tuple[RewardTerm, ...] = (
    RewardTerm("success", "reward_success", 10.0, "-", "+w on the step that achieves the pull-out"),
    RewardTerm("time", "reward_time", 1.0, "1/s", "-w dt"),
    RewardTerm("energy", "reward_energy", 0.01, "1/J", "-w int abs(u d') dt over the step (actuator work)"),
    RewardTerm("accel", "reward_accel", 0.02, "1/s", "-w (a_body / g)^2 dt"),
    RewardTerm("rut", "reward_rut", 1.0, "1/m", "-w (deepening of the rut over the step)"),
    RewardTerm(
        "progress",
        "reward_progress",
        1.0,
        "-",
        "w (gamma Phi(s') - Phi(s)), Phi = -(max(0, z_us + clearance) + max(0, z_cm - z_cm_standing)) / "
        "progress_scale, Phi(s') = 0 when s' is terminal",
    ),
    RewardTerm("buried", "reward_buried", 10.0, "-", "-w if the wheel sinks deeper than its radius"),
)
REWARD_NAMES: tuple[str, ...] = tuple(t.name for t in REWARD_TERMS)
REW_SUCCESS = REWARD_NAMES.index("success")
REW_TIME = REWARD_NAMES.index("time")
REW_ENERGY = REWARD_NAMES.index("energy")
REW_ACCEL = REWARD_NAMES.index("accel")
REW_RUT = REWARD_NAMES.index("rut")
REW_PROGRESS = REWARD_NAMES.index("progress")
REW_BURIED = REWARD_NAMES.index("buried")
N_REWARD_TERMS = len(REWARD_TERMS)


def observation_fields(privileged: bool = False) -> tuple[ObservationField, ...]:
    """The fields of one observation mode, in vector order."""
    return tuple(f for f in OBSERVATIONS if privileged or not f.privileged)


def observation_names(privileged: bool = False) -> tuple[str, ...]:
    """Names of the observation vector's entries, in order."""
    return tuple(f.name for f in observation_fields(privileged))


def observation_index(name: str) -> int:
    """Index of observation ``name`` (``ValueError`` naming the known ones otherwise)."""
    if name not in _NAMES:
        raise ValueError(f"unknown observation {name!r}; known: {list(_NAMES)}")
    return _NAMES.index(name)


def observation_bounds(wheel_radius: float, privileged: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of the observation Box, float64, with ``high=None`` set to ``wheel_radius`` [m]."""
    fields = observation_fields(privileged)
    low = np.array([f.low for f in fields])
    high = np.array([wheel_radius if f.high is None else f.high for f in fields])
    return low, high


def observation_signature(privileged: bool = False) -> dict[str, Any]:
    """What a trained policy stores about its inputs: the spec version and the field names."""
    return {"env_id": ENV_ID, "version": SPEC_VERSION, "names": list(observation_names(privileged))}


def check_observation_signature(stored: Any, privileged: bool = False, source: str = "policy") -> None:
    """Raise ``ValueError`` naming the difference when ``stored`` is not this spec's signature."""
    current = observation_signature(privileged)
    if not isinstance(stored, dict):
        raise ValueError(
            f"{source}: no observation spec stored (expected {current}); it was trained before the spec existed "
            "or for another environment"
        )
    if stored.get("env_id") != current["env_id"]:
        raise ValueError(f"{source}: trained for env {stored.get('env_id')!r}, not {current['env_id']!r}")
    names = list(stored.get("names", []))
    if names != current["names"]:
        missing = [n for n in current["names"] if n not in names]
        extra = [n for n in names if n not in current["names"]]
        detail = []
        if missing:
            detail.append(f"this env also observes {missing}, which the policy was not trained on")
        if extra:
            detail.append(f"the policy expects {extra}, which this env does not observe")
        if not detail:
            detail.append(f"order {names} instead of {current['names']}")
        raise ValueError(f"{source}: observation spec differs from this env's: " + ", ".join(detail))
    if stored.get("version") != current["version"]:
        raise ValueError(
            f"{source}: observation spec version {stored.get('version')!r}, this env has version {current['version']}"
        )


def _fmt_bound(value: float | None) -> str:
    return "wheel radius" if value is None else f"{value:g}"


def observation_markdown() -> str:
    """The observation table (Markdown) of the docstring and the docs (docs/environment.md)."""
    lines = ["| Num | Observation | Name | Unit | Min | Max |", "|-----|-------------|------|------|-----|-----|"]
    for i, f in enumerate(OBSERVATIONS):
        desc = f"(privileged) {f.description}" if f.privileged else f.description
        lines.append(f"| {i} | {desc} | `{f.name}` | {f.unit} | {_fmt_bound(f.low)} | {_fmt_bound(f.high)} |")
    return "\n".join(lines)


def reward_markdown() -> str:
    """The reward-term table (Markdown) of the docstring and the docs (docs/environment.md)."""
    lines = [
        "| Term | Weight argument | Default | Unit | Per step |",
        "|------|-----------------|---------|------|----------|",
    ]
    for t in REWARD_TERMS:
        lines.append(f"| `{t.name}` | `{t.weight_arg}` | {t.default_weight:g} | {t.unit} | {t.formula} |")
    return "\n".join(lines)
