"""``RoverSoilDropHard-v0``: the egress task with what a real controller faces.

Every episode draws, besides the soil and the drop height, its own rover (domain
randomisation), an actuator with a lag, a transport delay and an energy budget, and the gravity;
every sensed observation carries noise. The physics is ``RoverSoilDrop-v0``'s (the same
event-exact kernel, one rover per row of :class:`~rover_soil_env.envs.batch.RoverBatch`).

The ranges (:class:`HardRanges`) and where they come from:

=====================  ==================  =========================================================
quantity               range               source / reason
=====================  ==================  =========================================================
body mass ``m_s``      33.6-50.4 kg        the default quarter of a MER-class rover (42 kg of
                                           174-185 kg, :class:`~rover_soil_env.dynamics.RoverParameters`)
                                           +-20 %: payload and the uneven load of a rocker-bogie
wheel mass ``m_us``    2.4-3.6 kg          the default 3 kg +-20 %
body mode              2-4 Hz              ``k_s = m_s (2 pi f)^2`` around the default 3 Hz
                                           (structural and wheel-flexure compliance)
damping ratio          0-0.5               issue 22 (the paper's undamped rover to a well damped one)
force limit            250-400 N           chosen so that the oracle solves >= 85 % with damping up to
                                           0.5: with 150-250 N it solved 77 % of 100 scenarios of
                                           these soils (``k2 <= 6e5``; measured, see the docs)
stroke limits          -6 to -4 cm,        the default -5 / +8 cm +-20 %
                       +6.4 to +9.6 cm
gravity                1.62-3.71 m/s^2     the Moon to Mars (:data:`~rover_soil_env.dynamics.GRAVITY`)
actuator lag           0-40 ms             first-order time constant, up to two 20 ms control
                                           periods (an electromechanical actuator of >= 4 Hz bandwidth)
transport delay        0, 1 or 2 periods   issue 22 (bus and computation latency)
energy budget          20-60 J             a battery share for the manoeuvre: the oracle's median on
                                           this tier is about 11 J, the shipped PPO's 26 J on the
                                           default tier
sinkage exponent n     0.5-1.3             wider than the default 0.5-1.1: the soil presets span 0.5
                                           (clayey soil, Wong Table 2.3) to 1.1 (dry sand), the
                                           measured CMU sandbox sand fits 1.37
k1                     500-1.5e5 Pa        the presets' 824 Pa (dry sand) to 1.5e5 Pa (LETE sand)
k2                     1.3e5-1.5e6 N/m^3   softer: from half the softest preset (DLR Mars simulant,
                                           2.6e5) to 1.5e6 (dry sand 1.27e6, clayey soil 1.73e6);
                                           stiffer soils leave ruts that the passive rover escapes
drop height            0.05-0.5 m          the default tier's
=====================  ==================  =========================================================

Sensor noise (:class:`SensorNoise`), white and Gaussian per control period (SD):

* body acceleration (the period's mean): 5.9e-3 m/s^2, a MEMS IMU of the Xsens MTi-1 class
  (noise density 120 ug/sqrt(Hz), datasheet values: ``120e-6 g / sqrt(2 x 0.02 s)``);
* body velocity: 1e-3 m/s, an upper bound of an IMU's velocity random walk over a 5 s
  episode (0.02 m/s/sqrt(h), Inertial Sense IMX-5 class: 7.5e-4 m/s after 5 s);
* stroke: 0.1 mm, a suspension encoder (our choice: a 12-bit encoder over the stroke reads
  0.03 mm steps, plus its mounting); stroke rate: 7 mm/s, two such readings 20 ms apart;
* wheel depth: 2 mm (our choice: no sensor measures it directly; it is an estimate);
* contact: the flag is read wrong with probability 0.01 per period (our choice);
* last action: none (the controller's own command, not a sensor).

The actuator (:class:`Actuator`): the command of ``delay`` periods ago passes a first-order lag
``u_k = u_(k-1) + alpha (c_k - u_(k-1))``, ``alpha = 1 - exp(-dt / tau)`` (``tau = 0``: no lag),
held over the period (zero-order hold) and scaled by the rover's force limit. The energy budget
is checked at the start of every period: once the actuator work ``int |u d'| dt`` has reached
it, the force is zero for the rest of the episode (a battery spent); the last period may
overshoot it by at most one period's work. ``info["actuator_work"]`` and
``info["energy_budget"]`` say where it stands.

The oracle knows everything (rover, actuator, budget, soil) and sees no noise; the agent sees
only the noisy observations of ``RoverSoilDrop-v0``'s vector (7 values; 10 with
``observation_mode="privileged"``, which adds the soil, never the rover).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..checks import check_finite, check_real
from ..dynamics import GRAVITY, RoverParameters
from .config import EnvConfig, check_config_kwargs
from .spec import (
    HARD_ENV_ID,
    OBS_BODY_ACCELERATION,
    OBS_BODY_VELOCITY,
    OBS_CONTACT,
    OBS_STROKE,
    OBS_STROKE_RATE,
    OBS_WHEEL_DEPTH,
)

__all__ = [
    "TIER_ARGUMENTS",
    "VARIANT_FIELDS",
    "hard_config",
    "Actuator",
    "HardRanges",
    "RoverVariant",
    "SensorNoise",
    "sample_variants",
    "variant_rows",
    "variants_from_rows",
]

#: The columns of a variant row (:func:`variant_rows`), SI units.
VARIANT_FIELDS: tuple[str, ...] = (
    "m_s",  # kg
    "m_us",  # kg
    "k_s",  # N/m
    "damping_ratio",  # -
    "force_limit",  # N
    "stroke_min",  # m
    "stroke_max",  # m
    "gravity",  # m/s^2
    "actuator_lag",  # s
    "delay",  # control periods
    "energy_budget",  # J
)


def _pair(name: str, value: Any, low: float, high: float, unit: str) -> tuple[float, float]:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair, got {value!r}") from None
    if math.isinf(high):  # an unbounded quantity (the energy budget) may be infinite: no budget
        lo, hi = check_real(f"{name}[0]", lo), check_real(f"{name}[1]", hi)
        if math.isnan(lo) or math.isnan(hi):
            raise ValueError(f"{name} must not be NaN, got {value!r}")
    else:
        lo, hi = check_finite(f"{name}[0]", lo), check_finite(f"{name}[1]", hi)
    if not low <= lo <= hi <= high:
        raise ValueError(f"{name} must satisfy {low:g} <= low <= high <= {high:g} {unit}, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class HardRanges:
    """The per-episode ranges of ``RoverSoilDropHard-v0`` (see the module docstring for sources).

    Attributes:
        body_mass_range: Sprung mass ``m_s`` [kg].
        wheel_mass_range: Unsprung mass ``m_us`` [kg].
        body_frequency_range: Body mode on a fixed wheel [Hz]; ``k_s = m_s (2 pi f)^2``.
        damping_ratio_range: Suspension damping ratio [-].
        force_limit_range: Actuator force limit [N].
        stroke_min_range: Extension limit of the spring compression [m] (negative).
        stroke_max_range: Compression limit [m] (positive).
        gravity_range: Gravitational acceleration [m/s^2].
        actuator_lag_range: First-order time constant of the actuator [s].
        delay_range: Transport delay [control periods], integers, both ends included.
        energy_budget_range: Actuator energy per episode [J].
        n_range, k1_range, k2_range: Soil (Reece form; k1 [Pa], k2 [N/m^3] log-uniform).
        drop_height_range: Drop height [m].
    """

    body_mass_range: tuple[float, float] = (33.6, 50.4)
    wheel_mass_range: tuple[float, float] = (2.4, 3.6)
    body_frequency_range: tuple[float, float] = (2.0, 4.0)
    damping_ratio_range: tuple[float, float] = (0.0, 0.5)
    force_limit_range: tuple[float, float] = (250.0, 400.0)
    stroke_min_range: tuple[float, float] = (-0.06, -0.04)
    stroke_max_range: tuple[float, float] = (0.064, 0.096)
    gravity_range: tuple[float, float] = (GRAVITY["moon"], GRAVITY["mars"])
    actuator_lag_range: tuple[float, float] = (0.0, 0.04)
    delay_range: tuple[int, int] = (0, 2)
    energy_budget_range: tuple[float, float] = (20.0, 60.0)
    n_range: tuple[float, float] = (0.5, 1.3)
    k1_range: tuple[float, float] = (5.0e2, 1.5e5)
    k2_range: tuple[float, float] = (1.3e5, 1.5e6)
    drop_height_range: tuple[float, float] = (0.05, 0.5)

    def __post_init__(self) -> None:
        limits = {
            "body_mass_range": (1e-3, 1e4, "kg"),
            "wheel_mass_range": (1e-3, 1e4, "kg"),
            "body_frequency_range": (0.1, 50.0, "Hz"),
            "damping_ratio_range": (0.0, 1.0, ""),
            "force_limit_range": (1e-3, 1e5, "N"),
            "stroke_min_range": (-1.0, -1e-4, "m"),
            "stroke_max_range": (1e-4, 1.0, "m"),
            "gravity_range": (0.1, 30.0, "m/s^2"),
            "actuator_lag_range": (0.0, 1.0, "s"),
            "energy_budget_range": (0.0, math.inf, "J"),
            "n_range": (1e-3, 3.0, ""),
            "k1_range": (1.0, 1e9, "Pa"),
            "k2_range": (1.0, 1e12, "N/m^3"),
            "drop_height_range": (0.0, 5.0, "m"),
        }
        for name, (low, high, unit) in limits.items():
            object.__setattr__(self, name, _pair(name, getattr(self, name), low, high, unit))
        lo_e, hi_e = self.energy_budget_range
        if math.isinf(hi_e) and lo_e != hi_e:
            raise ValueError(
                f"energy_budget_range: an infinite high end means no budget and needs low == high (inf, inf), "
                f"got {self.energy_budget_range!r}"
            )
        lo, hi = self.delay_range
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in (lo, hi)) or not 0 <= lo <= hi <= 10:
            raise ValueError(f"delay_range must be integers with 0 <= low <= high <= 10, got {self.delay_range!r}")

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """The ranges by name (what ``info`` and the docs show)."""
        return asdict(self)


#: Env arguments the hard tier sets itself (from its :class:`~.hard.HardRanges`).
TIER_ARGUMENTS = frozenset(
    {"rover", "gravity", "damping_ratio", "force_limit", "n_range", "k1_range", "k2_range", "drop_height_range"}
)


def hard_config(ranges: HardRanges, env_kwargs: dict[str, Any] | None = None) -> EnvConfig:
    """The :class:`~.config.EnvConfig` of the hard tier: ``env_kwargs`` (rewards, control period,
    observation mode, soil law) with the soil and drop ranges of ``ranges``, log-uniform moduli."""
    kwargs = check_config_kwargs(dict(env_kwargs or {}))
    fixed = sorted(TIER_ARGUMENTS & set(kwargs))
    if fixed:
        raise ValueError(
            f"{HARD_ENV_ID} draws {fixed} per episode: set their ranges in the argument ranges (HardRanges "
            "fields, e.g. ranges={'damping_ratio_range': (0.0, 0.5)})"
        )
    if kwargs.get("levels") is not None:
        raise ValueError(
            f"{HARD_ENV_ID} has no training levels (levels is a RoverSoilDrop-v0 argument); got levels={kwargs['levels']!r}"
        )
    return EnvConfig(
        **kwargs,
        n_range=ranges.n_range,
        k1_range=ranges.k1_range,
        k2_range=ranges.k2_range,
        moduli_sampling="log-uniform",
        drop_height_range=ranges.drop_height_range,
    )


@dataclass(frozen=True)
class RoverVariant:
    """One episode's rover and actuator in the hard tier.

    Attributes:
        rover: The rover (masses, spring, damping, strokes, gravity, force limit; the wheel of the
            configuration's rover).
        damping_ratio: Its damping ratio [-] (``rover.c_s = 2 zeta sqrt(k_s m_s)``).
        actuator_lag: First-order time constant [s] (0: none).
        delay: Transport delay [control periods].
        energy_budget: Actuator energy allowed in the episode [J] (inf: none).
    """

    rover: RoverParameters
    damping_ratio: float
    actuator_lag: float = 0.0
    delay: int = 0
    energy_budget: float = math.inf

    def info(self) -> dict[str, float]:
        """The values an episode's ``info`` reports (SI)."""
        r = self.rover
        return {
            "rover_m_s": r.m_s,
            "rover_m_us": r.m_us,
            "rover_k_s": r.k_s,
            "rover_damping_ratio": self.damping_ratio,
            "rover_force_limit": r.force_limit,
            "rover_stroke_min": r.stroke_min,
            "rover_stroke_max": r.stroke_max,
            "gravity": r.gravity,
            "actuator_lag": self.actuator_lag,
            "actuator_delay": float(self.delay),
            "energy_budget": self.energy_budget,
        }


def sample_variants(rng: np.random.Generator, k: int, ranges: HardRanges, base: RoverParameters) -> list[RoverVariant]:
    """Draw ``k`` variants of ``base`` (its wheel kept) from ``ranges`` with ``rng``; the draw order
    is fixed (all masses, then frequencies, ..., per quantity for the ``k`` episodes)."""

    def uniform(pair: tuple[float, float]) -> np.ndarray:
        # a fixed value (low == high) draws nothing: it may be infinite (no energy budget)
        return np.full(k, pair[0]) if pair[0] == pair[1] else rng.uniform(pair[0], pair[1], size=k)

    m_s, m_us, freq = (
        uniform(ranges.body_mass_range),
        uniform(ranges.wheel_mass_range),
        uniform(ranges.body_frequency_range),
    )
    zeta, fmax = uniform(ranges.damping_ratio_range), uniform(ranges.force_limit_range)
    d_min, d_max = uniform(ranges.stroke_min_range), uniform(ranges.stroke_max_range)
    g, lag = uniform(ranges.gravity_range), uniform(ranges.actuator_lag_range)
    lo, hi = ranges.delay_range
    delay = np.full(k, lo) if lo == hi else rng.integers(lo, hi + 1, size=k)
    budget = uniform(ranges.energy_budget_range)
    rows = np.column_stack(
        [m_s, m_us, m_s * (2.0 * math.pi * freq) ** 2, zeta, fmax, d_min, d_max, g, lag, delay.astype(float), budget]
    )
    return variants_from_rows(rows, base)


def variant_rows(variants: Sequence[RoverVariant]) -> np.ndarray:
    """The variants as a float array of shape (k, len(VARIANT_FIELDS)) (what a scenario set stores)."""
    return np.array(
        [
            (
                v.rover.m_s,
                v.rover.m_us,
                v.rover.k_s,
                v.damping_ratio,
                v.rover.force_limit,
                v.rover.stroke_min,
                v.rover.stroke_max,
                v.rover.gravity,
                v.actuator_lag,
                float(v.delay),
                v.energy_budget,
            )
            for v in variants
        ],
        dtype=float,
    ).reshape(-1, len(VARIANT_FIELDS))


def variants_from_rows(
    rows: np.ndarray, base: RoverParameters, damping_ratio: float | None = None
) -> list[RoverVariant]:
    """The variants of :func:`variant_rows` on ``base``'s wheel (bump stops at 20 ``k_s``), validated;
    ``damping_ratio`` overrides every row's (the passive undamped reference: 0)."""
    arr = np.asarray(rows, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != len(VARIANT_FIELDS):
        raise ValueError(f"variant rows must have shape (k, {len(VARIANT_FIELDS)}), got {arr.shape}")
    out = []
    for row in arr:
        v = dict(zip(VARIANT_FIELDS, row.tolist()))
        delay = v["delay"]
        if not (math.isfinite(delay) and delay == int(delay) and 0 <= delay <= 10):
            raise ValueError(f"variant delay must be an integer in [0, 10] control periods, got {delay!r}")
        zeta = v["damping_ratio"] if damping_ratio is None else damping_ratio
        rover = base.with_(
            m_s=v["m_s"],
            m_us=v["m_us"],
            k_s=v["k_s"],
            c_s=0.0,
            gravity=v["gravity"],
            stroke_min=v["stroke_min"],
            stroke_max=v["stroke_max"],
            bump_stiffness=20.0 * v["k_s"],
            force_limit=v["force_limit"],
        ).with_damping_ratio(zeta)
        lag = check_finite("actuator_lag", v["actuator_lag"])
        if lag < 0:
            raise ValueError(f"actuator_lag must be >= 0 s, got {lag!r}")
        if not v["energy_budget"] >= 0:
            raise ValueError(f"energy_budget must be >= 0 J, got {v['energy_budget']!r}")
        out.append(RoverVariant(rover, float(zeta), lag, int(delay), float(v["energy_budget"])))
    return out


@dataclass(frozen=True)
class SensorNoise:
    """White Gaussian noise on the sensed observations (SDs per control period, SI; see the module
    docstring for their sources). ``contact_flip`` is the probability that the contact flag is read wrong."""

    stroke: float = 1.0e-4
    stroke_rate: float = 7.0e-3
    body_velocity: float = 1.0e-3
    body_acceleration: float = 5.9e-3
    wheel_depth: float = 2.0e-3
    contact_flip: float = 0.01
    _sd: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("stroke", "stroke_rate", "body_velocity", "body_acceleration", "wheel_depth"):
            v = check_finite(name, getattr(self, name))
            if v < 0:
                raise ValueError(f"{name} noise SD must be >= 0, got {v!r}")
        p = check_finite("contact_flip", self.contact_flip)
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"contact_flip must be a probability in [0, 1], got {p!r}")
        sd = np.zeros(OBS_WHEEL_DEPTH + 1)
        sd[[OBS_STROKE, OBS_STROKE_RATE, OBS_BODY_VELOCITY, OBS_BODY_ACCELERATION, OBS_WHEEL_DEPTH]] = (
            self.stroke,
            self.stroke_rate,
            self.body_velocity,
            self.body_acceleration,
            self.wheel_depth,
        )
        object.__setattr__(self, "_sd", sd)

    def as_dict(self) -> dict[str, float]:
        """The SDs and the flip probability by name."""
        return {
            k: float(getattr(self, k))
            for k in ("stroke", "stroke_rate", "body_velocity", "body_acceleration", "wheel_depth", "contact_flip")
        }

    def apply(self, obs: np.ndarray, rng: np.random.Generator, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """``obs`` (N, n_obs) with noise drawn from ``rng`` and clipped to the bounds ``[lo, hi]``;
        a new array (the draw order is fixed: the Gaussian draws, then the contact flips). The
        last action and the privileged soil values are left as they are."""
        out = np.array(obs, dtype=float, copy=True)
        n = out.shape[0]
        width = self._sd.size
        out[:, :width] += rng.standard_normal((n, width)) * self._sd
        flip = rng.random(n) < self.contact_flip
        out[flip, OBS_CONTACT] = 1.0 - out[flip, OBS_CONTACT]
        return np.clip(out, lo, hi)


class Actuator:
    """Transport delay, first-order lag and energy budget of ``num`` actuators (numpy state).

    :meth:`applied` turns the commanded actions of a period into the actions the kernel applies
    (times each rover's force limit, the force [N]); see the module docstring for the law.
    """

    def __init__(self, num: int, control_period: float) -> None:
        self.dt = float(control_period)
        self.queue = np.zeros((num, 0))
        self.delay = np.zeros(num, dtype=np.int64)
        self.alpha = np.ones(num)
        self.budget = np.full(num, math.inf)
        self.state = np.zeros(num)
        self.spent = np.zeros(num, dtype=bool)

    def reset(self, idx: Sequence[int] | np.ndarray, variants: Sequence[RoverVariant]) -> None:
        """Start actuators ``idx`` at rest with the lag, delay and budget of ``variants``."""
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        delays = np.array([v.delay for v in variants], dtype=np.int64)
        width = max(int(delays.max(initial=0)), self.queue.shape[1])
        if width > self.queue.shape[1]:
            self.queue = np.hstack([self.queue, np.zeros((self.queue.shape[0], width - self.queue.shape[1]))])
        self.queue[idx] = 0.0
        self.delay[idx] = delays
        lag = np.array([v.actuator_lag for v in variants])
        self.alpha[idx] = np.where(lag > 0.0, -np.expm1(-self.dt / np.maximum(lag, 1e-300)), 1.0)
        self.budget[idx] = [v.energy_budget for v in variants]
        self.state[idx] = 0.0
        self.spent[idx] = False

    def applied(self, commanded: np.ndarray, active: np.ndarray, work: np.ndarray) -> np.ndarray:
        """The applied actions of this period, shape (N,): ``commanded`` (N,) in [-1, 1] delayed,
        lagged and cut to 0 where the actuator work ``work`` [J] has reached the budget."""
        c = np.asarray(commanded, dtype=float)
        act = np.asarray(active, dtype=bool)
        delayed = c.copy()
        if self.queue.shape[1]:
            # queue[:, j] holds the command of j + 1 periods ago
            late = self.delay > 0
            pick = self.queue[np.arange(c.size), np.maximum(self.delay - 1, 0)]
            delayed = np.where(late, pick, c)
            shifted = np.hstack([c[:, None], self.queue[:, :-1]])
            self.queue[act] = shifted[act]
        lagged = np.where(self.alpha >= 1.0, delayed, self.state + self.alpha * (delayed - self.state))
        self.spent |= act & (np.asarray(work, dtype=float) >= self.budget)
        lagged = np.where(self.spent, 0.0, lagged)
        self.state[act] = lagged[act]
        return np.clip(lagged, -1.0, 1.0)
