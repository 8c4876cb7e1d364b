"""Batched episode core shared by the single and the vector environment.

One :class:`RoverBatch` holds ``N`` rovers as arrays and steps them in one compiled loop
(:func:`_step_all`), so :class:`~rover_soil_env.envs.RoverSoilDropEnv` (``N = 1``) and
:class:`~rover_soil_env.envs.RoverSoilDropVectorEnv` run the very same arithmetic. The physics
is the kernel of :mod:`rover_soil_env._kernel`; this module only adds observation, reward and
termination bookkeeping.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _kernel as kn
from ..dynamics import GRAVITY, RoverParameters
from ..soil import SoilParameters, load_soil, soil_preset
from ..soil import _check_finite as _num
from ..terramechanics import clamped_wheel_kz_paper, series_coefficients

kn.drop_stale_cache(__file__)
jit = kn.jit

# env parameter vector
(
    EP_DT,
    EP_FMAX,
    EP_CLEAR,
    EP_W_SUCCESS,
    EP_W_TIME,
    EP_W_ENERGY,
    EP_W_ACCEL,
    EP_W_PROGRESS,
    EP_W_BURIED,
    EP_PROG_SCALE,
    EP_PRIV,
    EP_DSTATIC,
    EP_ZC_STAR,
) = range(13)
N_EP = 13

# per-env episode values
EV_PHI, EV_LAST, EV_ACC, EV_SOILF, EV_N, EV_LK1, EV_LK2, EV_DROP = range(8)
N_EV = 8

# per-env step outputs
OUT_SUCCESS, OUT_BURIED, OUT_CLIPPED, OUT_STATUS = range(4)
N_OUT = 4

REWARD_KEYS = ("success", "time", "energy", "accel", "progress", "buried")
N_REW = len(REWARD_KEYS)

OBS_DEFAULT = (
    # name, unit, low, high
    ("stroke", "m", -0.5, 0.5),
    ("stroke_rate", "m/s", -20.0, 20.0),
    ("body_velocity", "m/s", -20.0, 20.0),
    ("body_acceleration", "m/s^2", -2000.0, 2000.0),
    ("wheel_depth", "m", -5.0, None),  # high: the wheel radius
    ("contact", "-", 0.0, 1.0),
    ("last_action", "-", -1.0, 1.0),
)
OBS_PRIVILEGED = (
    ("soil_n", "-", 0.0, 2.0),
    ("soil_log10_k1", "log10 Pa", 0.0, 9.0),
    ("soil_log10_k2", "log10 N/m^3", 0.0, 10.0),
)

LAWS = ("series", "exact", "paper")
#: Relative tolerance of the sinkage-stage Runge-Kutta steps inside the env. Stage changes are
#: located exactly whatever the tolerance; at 1e-7 peak sinkage and event times agree with
#: solve_ivp (DOP853, rtol 1e-10) to about 1e-8 (``python -m benchmarks.run``), with a third
#: of the Runge-Kutta steps of 1e-10.
ENV_RTOL = 1e-7
_LAW_TERMS = {"series": 4, "exact": 60, "paper": 1}


def _range(name: str, value: Any, low: float, high: float, positive: bool = False) -> tuple[float, float]:
    """Validate a (lo, hi) pair inside [low, high]."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair, got {value!r}") from None
    lo, hi = _num(f"{name}[0]", lo), _num(f"{name}[1]", hi)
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
    reward_accel: float = 0.01
    reward_progress: float = 1.0
    reward_buried: float = 10.0
    progress_scale: float = 0.05
    observation_mode: str = "default"
    law: str = "series"

    def __post_init__(self) -> None:
        rover = self.rover
        if isinstance(rover, dict):
            try:
                rover = RoverParameters(**rover)
            except TypeError as exc:
                raise ValueError(f"rover: {exc}") from None
        if not isinstance(rover, RoverParameters):
            raise ValueError(f"rover must be a RoverParameters or a dict of its fields, got {type(rover).__name__}")
        g = self.gravity
        if isinstance(g, str):
            if g.lower() not in GRAVITY:
                raise ValueError(f"gravity must be a number [m/s^2] or one of {sorted(GRAVITY)}, got {g!r}")
            g = GRAVITY[g.lower()]
        g = _num("gravity", g)
        if g <= 0:
            raise ValueError(f"gravity must be > 0 m/s^2, got {g!r}")
        zeta = _num("damping_ratio", self.damping_ratio)
        if zeta < 0:
            raise ValueError(f"damping_ratio must be >= 0, got {zeta!r}")
        fmax = _num("force_limit", self.force_limit)
        if fmax <= 0:
            raise ValueError(f"force_limit must be > 0 N, got {fmax!r}")
        rover = rover.with_(gravity=g, force_limit=fmax).with_damping_ratio(zeta)
        object.__setattr__(self, "rover", rover)
        object.__setattr__(self, "gravity", g)
        object.__setattr__(self, "damping_ratio", zeta)
        object.__setattr__(self, "force_limit", fmax)
        dt = _num("control_period", self.control_period)
        if not 0 < dt <= 1.0:
            raise ValueError(f"control_period must be in (0, 1] s, got {dt!r}")
        object.__setattr__(self, "control_period", dt)
        object.__setattr__(self, "n_range", _range("n_range", self.n_range, 0.0, 2.0, positive=True))
        object.__setattr__(self, "k1_range", _range("k1_range", self.k1_range, 0.0, 1e9))
        object.__setattr__(self, "k2_range", _range("k2_range", self.k2_range, 0.0, 1e10))
        if self.moduli_sampling not in ("log-uniform", "uniform"):
            raise ValueError(f"moduli_sampling must be 'log-uniform' or 'uniform', got {self.moduli_sampling!r}")
        if self.moduli_sampling == "log-uniform" and (self.k1_range[0] <= 0 or self.k2_range[0] <= 0):
            raise ValueError("log-uniform moduli_sampling needs k1_range and k2_range with low > 0")
        if self.k1_range[1] == 0 and self.k2_range[1] == 0:
            raise ValueError("k1_range and k2_range must not both be zero")
        object.__setattr__(self, "drop_height_range", _range("drop_height_range", self.drop_height_range, 0.0, 5.0))
        clear = _num("success_clearance", self.success_clearance)
        if not 0 <= clear <= 0.5:
            raise ValueError(f"success_clearance must be in [0, 0.5] m, got {clear!r}")
        object.__setattr__(self, "success_clearance", clear)
        for key in (
            "reward_success",
            "reward_time",
            "reward_energy",
            "reward_accel",
            "reward_progress",
            "reward_buried",
        ):
            v = _num(key, getattr(self, key))
            if v < 0:
                raise ValueError(f"{key} must be >= 0 (it is a weight; signs are fixed), got {v!r}")
            object.__setattr__(self, key, v)
        ps = _num("progress_scale", self.progress_scale)
        if ps <= 0:
            raise ValueError(f"progress_scale must be > 0 m, got {ps!r}")
        object.__setattr__(self, "progress_scale", ps)
        if self.observation_mode not in ("default", "privileged"):
            raise ValueError(f"observation_mode must be 'default' or 'privileged', got {self.observation_mode!r}")
        if self.law not in LAWS:
            raise ValueError(f"law must be one of {LAWS}, got {self.law!r}")

    @property
    def obs_table(self) -> tuple[tuple[str, str, float, float], ...]:
        rows = OBS_DEFAULT + (OBS_PRIVILEGED if self.observation_mode == "privileged" else ())
        return tuple((n, u, lo, self.rover.radius if hi is None else hi) for n, u, lo, hi in rows)

    def obs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        table = self.obs_table
        return np.array([r[2] for r in table]), np.array([r[3] for r in table])

    def env_params(self) -> np.ndarray:
        r = self.rover
        ep = np.zeros(N_EP)
        ep[EP_DT] = self.control_period
        ep[EP_FMAX] = self.force_limit
        ep[EP_CLEAR] = self.success_clearance
        ep[EP_W_SUCCESS] = self.reward_success
        ep[EP_W_TIME] = self.reward_time
        ep[EP_W_ENERGY] = self.reward_energy
        ep[EP_W_ACCEL] = self.reward_accel
        ep[EP_W_PROGRESS] = self.reward_progress
        ep[EP_W_BURIED] = self.reward_buried
        ep[EP_PROG_SCALE] = self.progress_scale
        ep[EP_PRIV] = 1.0 if self.observation_mode == "privileged" else 0.0
        ep[EP_DSTATIC] = r.static_compression
        ep[EP_ZC_STAR] = r.m_s * r.static_compression / r.total_mass
        return ep


def resolve_soil(value: Any, width: float) -> SoilParameters:
    """A soil from ``options["soil"]``: a preset name, a soil file path (.yml/.yaml/.json, see
    :func:`~rover_soil_env.soil.load_soil`), a SoilParameters, an object with ``to_reece(width)``
    (a BekkerSoil or an identified fit) or a dict of SoilParameters fields; the modulus is checked at ``width``."""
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


def check_options(options: dict | None, cfg: EnvConfig) -> tuple[SoilParameters | None, float | None]:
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
        h = _num("options['drop_height']", options["drop_height"])
        if not 0 <= h <= 5.0:
            raise ValueError(f"options['drop_height'] must be in [0, 5] m, got {h!r}")
    return soil, h


def sample_scenarios(rng: np.random.Generator, k: int, cfg: EnvConfig, soil=None, drop_height=None):
    """Draw ``k`` scenarios: arrays n, k1 [Pa], k2 [N/m^3], drop height [m] (draw order fixed)."""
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
    return n, k1, k2, h


# --------------------------------------------------------------------------------------
# compiled step
# --------------------------------------------------------------------------------------


@jit
def _potential(y, ep, prm):
    mt = prm[kn.M_S] + prm[kn.M_US]
    zc = (prm[kn.M_S] * y[0] + prm[kn.M_US] * y[1]) / mt
    return -(max(0.0, y[1] + ep[EP_CLEAR]) + max(0.0, zc - ep[EP_ZC_STAR])) / ep[EP_PROG_SCALE]


@jit
def _observe(y, js, ev, ep, lo, hi, obs):
    """Fill ``obs`` and clip it to [lo, hi]; returns True when a value was clipped."""
    d = y[0] - y[1]
    obs[0] = d - ep[EP_DSTATIC]
    obs[1] = y[2] - y[3]
    obs[2] = y[2]
    obs[3] = ev[EV_ACC]
    obs[4] = y[1]
    obs[5] = 0.0 if js[kn.J_STAGE] == kn.AIR else 1.0
    obs[6] = ev[EV_LAST]
    if ep[EP_PRIV] != 0.0:
        obs[7] = ev[EV_N]
        obs[8] = ev[EV_LK1]
        obs[9] = ev[EV_LK2]
    clipped = False
    for j in range(obs.shape[0]):
        if obs[j] < lo[j]:
            obs[j] = lo[j]
            clipped = True
        elif obs[j] > hi[j]:
            obs[j] = hi[j]
            clipped = True
    return clipped


@jit
def _soil_force_now(y, fs, js, u, prm):
    if js[kn.J_STAGE] == kn.SINKAGE:
        return kn.soil_force(y[1], prm)
    if js[kn.J_STAGE] == kn.STUCK:
        return kn.reaction(y, u, js[kn.J_ZONE], prm)
    return 0.0


@jit
def _step_all(Y, FS, JS, PRM, EV, ep, actions, active, lo, hi, OBS, REWC, OUT):
    """One control period for every active rover: physics, observation, reward, termination."""
    K = np.empty((7, 4))
    V = np.empty((kn.N_V, 5))
    dt = ep[EP_DT]
    for i in range(Y.shape[0]):
        if not active[i]:
            continue
        prm, y, fs, js, ev, rew = PRM[i], Y[i], FS[i], JS[i], EV[i], REWC[i]
        a = actions[i]
        u = a * ep[EP_FMAX]
        v_s0 = y[2]
        w0 = fs[kn.F_ABSWORK]
        status = kn.advance_state(y, fs, js, fs[kn.F_T] + dt, u, prm, K, V, False)
        buried = status == kn.BURIED
        OUT[i, OUT_STATUS] = status
        acc = (y[2] - v_s0) / dt
        ev[EV_ACC] = acc
        ev[EV_LAST] = a
        ev[EV_SOILF] = _soil_force_now(y, fs, js, u, prm)
        mt = prm[kn.M_S] + prm[kn.M_US]
        zc = (prm[kn.M_S] * y[0] + prm[kn.M_US] * y[1]) / mt
        success = (
            not buried
            and (js[kn.J_FLAGS] & kn.FLAG_LANDED) != 0
            and js[kn.J_STAGE] == kn.AIR
            and y[1] <= -ep[EP_CLEAR]
            and zc <= ep[EP_ZC_STAR]
        )
        phi = _potential(y, ep, prm)
        g = prm[kn.GRAV]
        rew[0] = ep[EP_W_SUCCESS] if success else 0.0
        rew[1] = -ep[EP_W_TIME] * dt
        rew[2] = -ep[EP_W_ENERGY] * (fs[kn.F_ABSWORK] - w0)
        rew[3] = -ep[EP_W_ACCEL] * (acc / g) ** 2 * dt
        rew[4] = ep[EP_W_PROGRESS] * (phi - ev[EV_PHI])
        rew[5] = -ep[EP_W_BURIED] if buried else 0.0
        ev[EV_PHI] = phi
        OUT[i, OUT_SUCCESS] = 1 if success else 0
        OUT[i, OUT_BURIED] = 1 if buried else 0
        OUT[i, OUT_CLIPPED] = 1 if _observe(y, js, ev, ep, lo, hi, OBS[i]) else 0


@jit
def _observe_all(Y, JS, PRM, EV, ep, idx, lo, hi, OBS, OUT):
    for k in range(idx.shape[0]):
        i = idx[k]
        EV[i, EV_PHI] = _potential(Y[i], ep, PRM[i])
        OUT[i, OUT_CLIPPED] = 1 if _observe(Y[i], JS[i], EV[i], ep, lo, hi, OBS[i]) else 0


class RoverBatch:
    """``N`` rovers of one :class:`EnvConfig` as arrays, reset and stepped together."""

    def __init__(self, cfg: EnvConfig, num: int) -> None:
        self.cfg = cfg
        self.num = int(num)
        self.ep = cfg.env_params()
        self.lo, self.hi = cfg.obs_bounds()
        terms = _LAW_TERMS[cfg.law]
        self.Y = np.zeros((num, 4))
        self.FS = np.zeros((num, kn.N_FS))
        self.JS = np.zeros((num, kn.N_JS), dtype=np.int64)
        self.PRM = np.zeros((num, kn.N_FIXED + terms))
        self.EV = np.zeros((num, N_EV))
        self.OBS = np.zeros((num, self.lo.size))
        self.REWC = np.zeros((num, N_REW))
        self.OUT = np.zeros((num, N_OUT), dtype=np.int64)
        self.SOIL = np.zeros((num, 3))  # n, k1, k2
        self.DROP = np.zeros(num)
        r = cfg.rover
        fixed = np.zeros(kn.N_FIXED)
        fixed[kn.M_S], fixed[kn.M_US], fixed[kn.K_S], fixed[kn.C_S] = r.m_s, r.m_us, r.k_s, r.c_s
        fixed[kn.GRAV], fixed[kn.D_MIN], fixed[kn.D_MAX] = r.gravity, r.stroke_min, r.stroke_max
        fixed[kn.K_BUMP], fixed[kn.RADIUS] = r.bump_stiffness, r.radius
        fixed[kn.RTOL], fixed[kn.ATOL_Z], fixed[kn.ATOL_V] = ENV_RTOL, 1e-13, 1e-11
        self.PRM[:, : kn.N_FIXED] = fixed

    def reset(self, idx: np.ndarray, n: np.ndarray, k1: np.ndarray, k2: np.ndarray, h: np.ndarray) -> None:
        """Start rovers ``idx`` from rest at drop heights ``h`` [m] over soils (n, k1, k2)."""
        cfg, r = self.cfg, self.cfg.rover
        modulus = k1 + k2 * r.width
        if cfg.law == "paper":
            p = n + 0.5
            coef = np.array(
                [
                    [
                        clamped_wheel_kz_paper(
                            SoilParameters(n=a, k1=b, k2=c, allow_negative_k1=bool(b < 0)), r.radius, r.width
                        )
                    ]
                    for a, b, c in zip(n, k1, k2)
                ]
            )
        else:
            p, coef = series_coefficients(n, modulus, r.radius, r.width, _LAW_TERMS[cfg.law])
        self.PRM[idx, kn.P_EXP] = p
        self.PRM[idx, kn.N_FIXED :] = coef
        d = r.static_compression
        self.Y[idx] = np.stack([-h + d, -h, np.zeros_like(h), np.zeros_like(h)], axis=1)
        self.FS[idx] = 0.0
        self.JS[idx] = 0
        self.JS[idx, kn.J_STAGE] = np.where(h > 0.0, kn.AIR, kn.SINKAGE)
        self.JS[idx, kn.J_ZONE] = 1 if d > r.stroke_max else (-1 if d < r.stroke_min else 0)
        self.JS[idx, kn.J_BND] = np.where(h > 0.0, 0, 1)  # on the surface at rest: v = 0 on its boundary
        self.EV[idx] = 0.0
        self.EV[idx, EV_N] = n
        self.EV[idx, EV_LK1] = np.log10(np.maximum(k1, 1.0))
        self.EV[idx, EV_LK2] = np.log10(np.maximum(k2, 1.0))
        self.EV[idx, EV_DROP] = h
        self.SOIL[idx] = np.stack([n, k1, k2], axis=1)
        self.DROP[idx] = h
        self.REWC[idx] = 0.0
        self.OUT[idx] = 0
        _observe_all(
            self.Y,
            self.JS,
            self.PRM,
            self.EV,
            self.ep,
            np.asarray(idx, dtype=np.int64),
            self.lo,
            self.hi,
            self.OBS,
            self.OUT,
        )

    def step(self, actions: np.ndarray, active: np.ndarray) -> None:
        """Advance the active rovers by one control period with normalised actions in [-1, 1]."""
        _step_all(
            self.Y,
            self.FS,
            self.JS,
            self.PRM,
            self.EV,
            self.ep,
            actions,
            active,
            self.lo,
            self.hi,
            self.OBS,
            self.REWC,
            self.OUT,
        )
        bad = (self.OUT[:, OUT_STATUS] != kn.OK) & (self.OUT[:, OUT_STATUS] != kn.BURIED) & active
        if np.any(bad):
            i = int(np.argmax(bad))
            raise RuntimeError(
                f"integrator failed (status {int(self.OUT[i, OUT_STATUS])}) in env {i} at t = {self.FS[i, kn.F_T]:.6g} s "
                f"(soil n={self.SOIL[i, 0]:.4g}, k1={self.SOIL[i, 1]:.4g}, k2={self.SOIL[i, 2]:.4g}, drop {self.DROP[i]:.4g} m)"
            )

    def info_arrays(self) -> dict[str, np.ndarray]:
        """Per-rover info as arrays of shape (N,)."""
        y, fs, js = self.Y, self.FS, self.JS
        out = {
            "t": fs[:, kn.F_T].copy(),
            "z_s": y[:, 0].copy(),
            "z_us": y[:, 1].copy(),
            "v_s": y[:, 2].copy(),
            "v_us": y[:, 3].copy(),
            "soil_force": self.EV[:, EV_SOILF].copy(),
            "stage": np.array(kn.STAGE_NAMES, dtype=object)[js[:, kn.J_STAGE]],
            "rut_depth": fs[:, kn.F_ZMAX].copy(),
            "pulled_out": self.OUT[:, OUT_SUCCESS] == 1,
            "is_success": self.OUT[:, OUT_SUCCESS] == 1,
            "buried": self.OUT[:, OUT_BURIED] == 1,
            "actuator_work": fs[:, kn.F_ABSWORK].copy(),
            "actuator_net_work": fs[:, kn.F_WORK].copy(),
            "obs_clipped": self.OUT[:, OUT_CLIPPED] == 1,
            "soil_n": self.SOIL[:, 0].copy(),
            "soil_k1": self.SOIL[:, 1].copy(),
            "soil_k2": self.SOIL[:, 2].copy(),
            "drop_height": self.DROP.copy(),
        }
        for j, key in enumerate(REWARD_KEYS):
            out[f"reward_{key}"] = self.REWC[:, j].copy()
        return out

    def info_one(self, i: int = 0) -> dict[str, Any]:
        """Info of rover ``i`` as Python scalars (the single env's ``info``)."""
        y, fs, js = self.Y[i], self.FS[i], self.JS[i]
        out: dict[str, Any] = {
            "t": float(fs[kn.F_T]),
            "z_s": float(y[0]),
            "z_us": float(y[1]),
            "v_s": float(y[2]),
            "v_us": float(y[3]),
            "soil_force": float(self.EV[i, EV_SOILF]),
            "stage": kn.STAGE_NAMES[int(js[kn.J_STAGE])],
            "rut_depth": float(fs[kn.F_ZMAX]),
            "pulled_out": bool(self.OUT[i, OUT_SUCCESS]),
            "is_success": bool(self.OUT[i, OUT_SUCCESS]),
            "buried": bool(self.OUT[i, OUT_BURIED]),
            "actuator_work": float(fs[kn.F_ABSWORK]),
            "actuator_net_work": float(fs[kn.F_WORK]),
            "obs_clipped": bool(self.OUT[i, OUT_CLIPPED]),
            "soil_n": float(self.SOIL[i, 0]),
            "soil_k1": float(self.SOIL[i, 1]),
            "soil_k2": float(self.SOIL[i, 2]),
            "drop_height": float(self.DROP[i]),
        }
        for j, key in enumerate(REWARD_KEYS):
            out[f"reward_{key}"] = float(self.REWC[i, j])
        return out
