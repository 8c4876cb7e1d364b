"""Configuration of ``RoverSoilDrop-v0``: validated arguments, reset options and the scenario sampler.

Public API: :class:`EnvConfig` holds the validated constructor arguments of the single and the
vector env; :func:`sample_scenarios` draws soils and drop heights from it (the env's own
sampling, also used by the evaluation to build fixed scenario sets); :func:`check_options` and
:func:`resolve_soil` validate ``reset(options=...)``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..checks import check_finite, check_range
from ..dynamics import GRAVITY, GRAVITY_RANGE, RoverParameters
from ..laws import law_names
from ..soil import SoilParameters, load_soil, soil_preset
from .spec import REWARD_TERMS, ObservationField, observation_bounds, observation_fields

#: Accepted control period [s]: a 10 kHz controller (faster than any rover actuator loop) to 1 s.
CONTROL_PERIOD_RANGE: tuple[float, float] = (1e-4, 1.0)
#: Accepted progress_scale [m]: the potential divides ruts of mm to dm by it.
PROGRESS_SCALE_RANGE: tuple[float, float] = (1e-4, 10.0)
#: Largest reward weight (keeps every reward term finite for any accepted state).
REWARD_WEIGHT_MAX = 1e6
#: Largest actuator force [N] (a thousand times the default 200 N).
FORCE_LIMIT_MAX = 2e5

__all__ = [
    "check_scenarios",
    "CONFIG_KEYS",
    "EnvConfig",
    "Scenarios",
    "check_options",
    "check_config_kwargs",
    "resolve_soil",
    "sample_scenarios",
]


def _range_pair(name: str, value: Any, low: float, high: float, positive: bool = False) -> tuple[float, float]:
    """Validate a (lo, hi) pair inside [low, high]."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair, got {value!r}") from None
    lo, hi = check_finite(f"{name}[0]", lo), check_finite(f"{name}[1]", hi)
    if lo > hi:
        raise ValueError(f"{name} must have low <= high, got {value!r}")
    if lo < low or hi > high or (positive and lo <= 0.0):
        lo_txt = f"({low:g}" if positive else f"[{low:g}"
        raise ValueError(f"{name} must lie in {lo_txt}, {high:g}], got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class EnvConfig:
    """Validated constructor arguments of ``RoverSoilDrop-v0`` (see the env's Arguments table)."""

    rover: RoverParameters = field(default_factory=RoverParameters)
    gravity: float | str = "mars"
    damping_ratio: float = 0.3
    force_limit: float = 200.0
    control_period: float = 0.02
    n_range: tuple[float, float] = (0.5, 1.1)
    k1_range: tuple[float, float] = (8.0e2, 1.5e5)
    k2_range: tuple[float, float] = (2.5e5, 8.0e6)
    moduli_sampling: str = "log-uniform"
    drop_height_range: tuple[float, float] = (0.05, 0.5)
    success_clearance: float = 0.01
    reward_success: float = 10.0
    reward_time: float = 1.0
    reward_energy: float = 0.01
    reward_accel: float = 0.02
    reward_rut: float = 1.0
    reward_progress: float = 1.0
    reward_buried: float = 10.0
    progress_scale: float = 0.05
    shaping_gamma: float = 0.99
    observation_mode: str = "default"
    law: str = "series"

    def __post_init__(self) -> None:
        rover = self.rover
        g = self.gravity
        if isinstance(g, str):
            if g.lower() not in GRAVITY:
                raise ValueError(f"gravity must be a number [m/s^2] or one of {sorted(GRAVITY)}, got {g!r}")
            g = GRAVITY[g.lower()]
        g = check_range("gravity", g, *GRAVITY_RANGE, unit="m/s^2")
        if isinstance(rover, dict):
            if "gravity" in rover:
                raise ValueError("rover: give gravity as the env's gravity argument, not inside the rover dict")
            try:  # checked at the env's gravity, not at the dataclass default (Mars)
                rover = RoverParameters(**rover, gravity=g)
            except TypeError as exc:
                raise ValueError(f"rover: {exc}") from None
        if not isinstance(rover, RoverParameters):
            raise ValueError(f"rover must be a RoverParameters or a dict of its fields, got {type(rover).__name__}")
        zeta = check_range("damping_ratio", self.damping_ratio, 0.0, math.inf, high_open=True)
        fmax = check_range("force_limit", self.force_limit, 0.0, FORCE_LIMIT_MAX, low_open=True, unit="N")
        rover = rover.with_(gravity=g, force_limit=fmax).with_damping_ratio(zeta)
        object.__setattr__(self, "rover", rover)
        object.__setattr__(self, "gravity", g)
        object.__setattr__(self, "damping_ratio", zeta)
        object.__setattr__(self, "force_limit", fmax)
        dt = check_range("control_period", self.control_period, *CONTROL_PERIOD_RANGE, unit="s")
        object.__setattr__(self, "control_period", dt)
        object.__setattr__(self, "n_range", _range_pair("n_range", self.n_range, 0.0, 2.0, positive=True))
        object.__setattr__(self, "k1_range", _range_pair("k1_range", self.k1_range, 0.0, 1e9))
        object.__setattr__(self, "k2_range", _range_pair("k2_range", self.k2_range, 0.0, 1e10))
        if self.moduli_sampling not in ("log-uniform", "uniform"):
            raise ValueError(f"moduli_sampling must be 'log-uniform' or 'uniform', got {self.moduli_sampling!r}")
        if self.moduli_sampling == "log-uniform" and (self.k1_range[0] <= 0 or self.k2_range[0] <= 0):
            raise ValueError("log-uniform moduli_sampling needs k1_range and k2_range with low > 0")
        if self.k1_range[1] == 0 and self.k2_range[1] == 0:
            raise ValueError("k1_range and k2_range must not both be zero")
        object.__setattr__(
            self, "drop_height_range", _range_pair("drop_height_range", self.drop_height_range, 0.0, 5.0)
        )
        clear = check_range("success_clearance", self.success_clearance, 0.0, 0.5, unit="m")
        object.__setattr__(self, "success_clearance", clear)
        for term in REWARD_TERMS:  # weights >= 0: the signs are fixed by the spec
            v = check_range(term.weight_arg, getattr(self, term.weight_arg), 0.0, REWARD_WEIGHT_MAX)
            object.__setattr__(self, term.weight_arg, v)
        ps = check_range("progress_scale", self.progress_scale, *PROGRESS_SCALE_RANGE, unit="m")
        object.__setattr__(self, "progress_scale", ps)
        object.__setattr__(self, "shaping_gamma", check_range("shaping_gamma", self.shaping_gamma, 0.0, 1.0))
        if self.observation_mode not in ("default", "privileged"):
            raise ValueError(f"observation_mode must be 'default' or 'privileged', got {self.observation_mode!r}")
        if self.law not in law_names():
            raise ValueError(f"law must be one of {list(law_names())}, got {self.law!r}")

    @property
    def privileged(self) -> bool:
        """True in ``observation_mode="privileged"`` (the soil is observed)."""
        return self.observation_mode == "privileged"

    def observation_fields(self) -> tuple[ObservationField, ...]:
        """The observation fields of this configuration, in vector order."""
        return observation_fields(self.privileged)

    def obs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` of the observation Box, float64 (the wheel-depth bound is the radius)."""
        return observation_bounds(self.rover.radius, self.privileged)


def resolve_soil(value: Any, width: float) -> SoilParameters:
    """A soil from ``options["soil"]``, checked at the wheel width ``width`` [m].

    Accepted: a preset name, a soil file path (``.yml``/``.yaml``/``.json``, read by
    :func:`~rover_soil_env.soil.load_soil`, which runs no code from it), a SoilParameters, an
    object with ``to_reece(width)`` (a BekkerSoil or an identified fit) or a dict of
    SoilParameters fields.
    """
    if hasattr(value, "to_reece") and not isinstance(value, SoilParameters):
        value = value.to_reece(width)
    if isinstance(value, SoilParameters):
        value.check_width(width)
        return value
    if isinstance(value, str | os.PathLike) and str(value).lower().endswith((".yml", ".yaml", ".json")):
        return load_soil(value, width)
    if isinstance(value, str):
        return soil_preset(value, width)
    if isinstance(value, dict):
        soil = SoilParameters.from_dict(value)
        soil.check_width(width)
        return soil
    raise ValueError(
        f"options['soil'] must be a preset name, a soil file, a SoilParameters or a dict, got {type(value).__name__}"
    )


def check_options(options: dict[str, Any] | None, cfg: EnvConfig) -> tuple[SoilParameters | None, float | None]:
    """Validate reset options; returns (soil or None, drop height or None)."""
    if options is None:
        return None, None
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict, got {type(options).__name__}")
    unknown = sorted(set(options) - {"soil", "drop_height"})
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; allowed: ['drop_height', 'soil']")
    soil = resolve_soil(options["soil"], cfg.rover.width) if "soil" in options else None
    h = None
    if "drop_height" in options:
        h = check_finite("options['drop_height']", options["drop_height"])
        if not 0 <= h <= 5.0:
            raise ValueError(f"options['drop_height'] must be in [0, 5] m, got {h!r}")
    return soil, h


class Scenarios(NamedTuple):
    """Drawn scenarios, arrays of shape (k,)."""

    n: np.ndarray  #: sinkage exponent [-]
    k1: np.ndarray  #: cohesive modulus [Pa]
    k2: np.ndarray  #: frictional modulus [N/m^3]
    drop_height: np.ndarray  #: drop height [m]


def sample_scenarios(
    rng: np.random.Generator,
    k: int,
    cfg: EnvConfig,
    soil: SoilParameters | None = None,
    drop_height: float | None = None,
) -> Scenarios:
    """Draw ``k`` scenarios from ``cfg``'s ranges with ``rng`` (draw order fixed: n, k1, k2, h).

    ``soil`` or ``drop_height`` given: that value for every scenario instead of a draw.
    """
    if soil is None:
        n = rng.uniform(cfg.n_range[0], cfg.n_range[1], size=k)
        if cfg.moduli_sampling == "log-uniform":
            k1 = np.exp(rng.uniform(math.log(cfg.k1_range[0]), math.log(cfg.k1_range[1]), size=k))
            k2 = np.exp(rng.uniform(math.log(cfg.k2_range[0]), math.log(cfg.k2_range[1]), size=k))
        else:
            k1 = rng.uniform(cfg.k1_range[0], cfg.k1_range[1], size=k)
            k2 = rng.uniform(cfg.k2_range[0], cfg.k2_range[1], size=k)
    else:
        n, k1, k2 = np.full(k, soil.n), np.full(k, soil.k1), np.full(k, soil.k2)
    if drop_height is None:
        h = rng.uniform(cfg.drop_height_range[0], cfg.drop_height_range[1], size=k)
    else:
        h = np.full(k, drop_height)
    return Scenarios(n, k1, k2, h)


def check_scenarios(value: Any, count: int, cfg: EnvConfig) -> Scenarios:
    """Validated per-env scenarios (``n``, ``k1`` [Pa], ``k2`` [N/m^3], ``drop_height`` [m]), each shape (count,)."""
    if isinstance(value, Scenarios):
        value = value._asdict()
    if not isinstance(value, dict) or set(value) != set(Scenarios._fields):
        raise ValueError(f"options['scenarios'] must hold exactly the arrays {list(Scenarios._fields)}")
    arrays = {}
    for key in Scenarios._fields:
        arr = np.asarray(value[key])
        if arr.dtype.kind not in "iuf" or arr.shape != (count,):
            raise ValueError(f"options['scenarios'][{key!r}] must be {count} real numbers, got {arr.dtype} {arr.shape}")
        arrays[key] = arr.astype(float)
    for i in range(count):
        soil = SoilParameters(n=arrays["n"][i], k1=arrays["k1"][i], k2=arrays["k2"][i])
        soil.check_width(cfg.rover.width)
        check_range(f"options['scenarios']['drop_height'][{i}]", arrays["drop_height"][i], 0.0, 5.0, unit="m")
    return Scenarios(arrays["n"], arrays["k1"], arrays["k2"], arrays["drop_height"])


#: The env's keyword arguments held by :class:`EnvConfig` (``render_mode`` is the env's own).
CONFIG_KEYS: frozenset[str] = frozenset(EnvConfig.__dataclass_fields__)


def check_config_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` if every key is an :class:`EnvConfig` argument, else ``ValueError`` listing the allowed ones."""
    unknown = sorted(set(kwargs) - CONFIG_KEYS)
    if unknown:
        raise ValueError(
            f"unknown RoverSoilDrop-v0 argument(s) {unknown}; allowed: {sorted(CONFIG_KEYS | {'render_mode'})}"
        )
    return kwargs
