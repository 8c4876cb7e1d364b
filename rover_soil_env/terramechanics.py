"""Rigid-wheel terramechanics of the reference paper, vectorised over numpy arrays.

Equation numbers are those of the paper (``shared/paper``). Angles are in radians and are
measured from the downward vertical through the wheel axle, positive towards the front
(entry) side: the entry angle ``theta_1 > 0``, the rear (exit) angle ``theta_2 <= 0``.

Decisions where the paper is ambiguous:

* **Sign of theta_2 in Eq. (6).** The paper writes the rear zone with ``theta + theta_2`` over
  ``theta_m + theta_2``, i.e. with ``theta_2`` the *magnitude* of the rear angle. Here
  ``theta_2`` is the *signed* Wong-Reece angle (``<= 0`` behind the vertical), so the rear
  zone reads ``sigma_2 = (k1 + k2 b) (r/b)^n [cos(theta_1 - (theta - theta_2) /
  (theta_m - theta_2) (theta_1 - theta_m)) - cos theta_1]^n`` on ``theta_2 <= theta <=
  theta_m``. The paper's magnitude is ``-theta_2``; with the default ``theta_2 = 0`` both agree.
* **Eq. (16)** is garbled in the text. The shear triangle used here is the one the text
  describes: zone 1 falls linearly from ``S_tm`` at ``theta_m`` to 0 at ``theta_1``; zone 2 runs
  linearly from ``S_tm`` at ``theta_m`` to ``tau(theta_2)`` at ``theta_2`` (shear at the exit is
  not zero when the soil has cohesion, Eq. (9) with ``sigma = 0``).
* **Triangle heights.** ``S_nm = fac_ns sigma(theta_m)`` and ``S_tm = fac_ss tau(theta_m)`` with
  the factors of Eq. (13).
* **Negative shear displacement** (braking, ``i < 0``) gives shear of the opposite sign,
  ``tau = sign(j) (c + sigma tan phi)(1 - exp(-|j|/K))``; Eq. (2) itself is for ``j >= 0``.

The clamped (non-rotating) wheel pressed vertically, Eq. (17), has an exact series solution
derived in :func:`clamped_wheel_coefficients`; the paper's closed form Eqs. (24)-(26) is kept
as ``method="paper"``.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from .checks import check_range, check_real
from .soil import SoilParameters

__all__ = [
    "F_PAPER",
    "FIT_GRADIENT_PAPER",
    "pressure_sinkage",
    "janosi_shear",
    "slip_ratio",
    "entry_angle",
    "max_stress_angle",
    "normal_stress",
    "shear_displacement",
    "shear_stress",
    "modifying_factors",
    "driven_wheel_forces",
    "stress_areas",
    "clamped_wheel_force",
    "clamped_wheel_coefficients",
    "series_coefficients",
    "clamped_wheel_kz_paper",
    "clamped_wheel_work",
    "fit_eq19_gradient",
]

FloatArray = NDArray[np.float64]
#: Methods of :func:`clamped_wheel_force`.
ClampedMethod = Literal["series", "exact", "integral", "paper", "triangle"]

#: Gradient of the straight line the paper fits to ``2 (1 - cos t) / t`` on 0-45 deg, Eq. (19).
FIT_GRADIENT_PAPER = 0.98
#: The paper's factor f of Eq. (21): ``f = 2 / 0.98``.
F_PAPER = 2.0 / FIT_GRADIENT_PAPER

_QUAD_NODES = 48
#: Terms of the clamped-wheel series: the default closed form (within 1.5e-4 of Eq. 17 for
#: z/r <= 0.5, n in [0.2, 1.6]) and the round-off-exact one. The soil-law registry
#: (:mod:`rover_soil_env.laws`) and :func:`clamped_wheel_force` both read these.
SERIES_TERMS = 4
EXACT_SERIES_TERMS = 60
_SERIES_TERMS = {"series": SERIES_TERMS, "exact": EXACT_SERIES_TERMS}


def _positive(name: str, value: float, unit: str) -> float:
    value = check_real(name, value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0 {unit}, got {value!r}")
    return value


def _finite(name: str, values: ArrayLike) -> FloatArray:
    """``values`` as a float array; ``ValueError`` naming ``name`` if any entry is NaN or infinite."""
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr[~np.isfinite(arr)].ravel()[:3].tolist()} among its values")
    return arr


def _as_sinkage(sinkage: ArrayLike, radius: float) -> FloatArray:
    z = np.asarray(sinkage, dtype=float)
    if not np.all(np.isfinite(z)):
        raise ValueError("sinkage must be finite")
    if np.any(z < 0.0) or np.any(z > radius):
        raise ValueError(
            f"sinkage must be in [0, radius] = [0, {radius:g}] m (entry angle <= 90 deg), "
            f"got values in [{z.min():g}, {z.max():g}] m"
        )
    return z


def pressure_sinkage(sinkage: ArrayLike, soil: SoilParameters, width: float) -> FloatArray:
    """Normal pressure under a plate of width ``b`` at sinkage ``z``, Eq. (1) [Pa].

    Args:
        sinkage: Sinkage ``z`` [m], any shape; values <= 0 give zero pressure.
        soil: Soil parameters (``n``, ``k1``, ``k2``).
        width: Plate or wheel width ``b`` [m].

    Returns:
        ``(k1 + k2 b) (z / b)^n`` [Pa], same shape as ``sinkage``.
    """
    width = _positive("width", width, "m")
    z = np.maximum(_finite("sinkage", sinkage), 0.0)
    return soil.modulus(width) * (z / width) ** soil.n


def janosi_shear(normal_stress: ArrayLike, shear_disp: ArrayLike, soil: SoilParameters) -> FloatArray:
    """Janosi-Hanamoto shear stress, Eq. (2) [Pa].

    Args:
        normal_stress: Normal stress ``sigma`` [Pa] (broadcast with ``shear_disp``).
        shear_disp: Shear displacement ``j`` [m]; negative ``j`` gives negative shear.

    Returns:
        ``sign(j) (c + sigma tan phi) (1 - exp(-|j| / K))`` [Pa].
    """
    sigma = _finite("normal_stress", normal_stress)
    j = _finite("shear_disp", shear_disp)
    return np.sign(j) * (soil.c + sigma * math.tan(soil.phi)) * -np.expm1(-np.abs(j) / soil.K)


def slip_ratio(travel_speed: ArrayLike, wheel_speed: ArrayLike) -> FloatArray:
    """Longitudinal slip, Eq. (3): ``i = 1 - v / (r omega)`` (dimensionless).

    Args:
        travel_speed: Forward speed of the axle ``v`` [m/s].
        wheel_speed: Rim speed ``r omega`` [m/s], non-zero.
    """
    v = _finite("travel_speed", travel_speed)
    w = _finite("wheel_speed", wheel_speed)
    if np.any(w == 0.0):
        raise ValueError("wheel_speed (r * omega) must be non-zero for the slip of Eq. (3)")
    return 1.0 - v / w


def entry_angle(sinkage: ArrayLike, radius: float) -> FloatArray:
    """Entry angle ``theta_1 = arccos(1 - z / r)`` [rad] for sinkage ``z`` in [0, r] [m]."""
    radius = _positive("radius", radius, "m")
    z = _as_sinkage(sinkage, radius)
    return np.arccos(1.0 - z / radius)


def max_stress_angle(theta_1: ArrayLike, slip: ArrayLike, soil: SoilParameters) -> FloatArray:
    """Angle of the maximum normal stress, Eq. (4): ``theta_m = (c1 + c2 i) theta_1`` [rad]."""
    return (soil.c1 + soil.c2 * _finite("slip", slip)) * _finite("theta_1", theta_1)


def _shape_stress(x: FloatArray, theta_1: FloatArray, span_1: FloatArray, scale: float, n: float) -> FloatArray:
    """``scale * (cos(theta_1 - span_1 x) - cos theta_1)^n`` written without cancellation."""
    diff = 2.0 * np.sin(theta_1 - 0.5 * span_1 * x) * np.sin(0.5 * span_1 * x)
    return scale * np.maximum(diff, 0.0) ** n


def normal_stress(
    theta: ArrayLike,
    theta_1: ArrayLike,
    theta_m: ArrayLike,
    soil: SoilParameters,
    radius: float,
    width: float,
    theta_2: ArrayLike = 0.0,
) -> FloatArray:
    """Two-zone normal stress on the rim, Eqs. (5)-(6) [Pa].

    ``sigma_1`` (Eq. 5) on ``theta_m <= theta <= theta_1`` and ``sigma_2`` (Eq. 6, signed
    ``theta_2``, see module docstring) on ``theta_2 <= theta < theta_m``; zero outside the
    contact. All arguments broadcast; angles in rad, ``radius`` and ``width`` in m.
    """
    radius = _positive("radius", radius, "m")
    width = _positive("width", width, "m")
    th, th1, thm, th2 = np.broadcast_arrays(
        *(
            _finite(name, a)
            for name, a in (("theta", theta), ("theta_1", theta_1), ("theta_m", theta_m), ("theta_2", theta_2))
        )
    )
    scale = soil.modulus(width) * (radius / width) ** soil.n
    front = (th >= thm) & (th <= th1)
    rear = (th >= th2) & (th < thm)
    with np.errstate(invalid="ignore", divide="ignore"):
        equivalent = np.where(rear, th1 - (th - th2) / (thm - th2) * (th1 - thm), th)
    diff = np.cos(equivalent) - np.cos(th1)
    return np.where(front | rear, scale * np.maximum(diff, 0.0) ** soil.n, 0.0)


def shear_displacement(theta: ArrayLike, theta_1: ArrayLike, slip: ArrayLike, radius: float) -> FloatArray:
    """Shear displacement along the rim, Eq. (8): ``j = r [theta_1 - theta - (1 - i)(sin theta_1 - sin theta)]`` [m]."""
    radius = _positive("radius", radius, "m")
    th = _finite("theta", theta)
    th1 = _finite("theta_1", theta_1)
    i = _finite("slip", slip)
    return radius * (th1 - th - (1.0 - i) * (np.sin(th1) - np.sin(th)))


def shear_stress(
    theta: ArrayLike,
    theta_1: ArrayLike,
    theta_m: ArrayLike,
    slip: ArrayLike,
    soil: SoilParameters,
    radius: float,
    width: float,
    theta_2: ArrayLike = 0.0,
) -> FloatArray:
    """Shear stress on the rim, Eq. (9) with the normal stress of Eqs. (5)-(6) [Pa]; zero outside the contact."""
    sigma = normal_stress(theta, theta_1, theta_m, soil, radius, width, theta_2)
    j = shear_displacement(theta, theta_1, slip, radius)
    th, th1, th2 = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (theta, theta_1, theta_2)))
    inside = (th >= th2) & (th <= th1)
    return np.where(inside, janosi_shear(sigma, j, soil), 0.0)


def modifying_factors(n: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Triangle height factors of Eq. (13): ``(fac_ns, fac_ss) = (-0.49 n + 1.6683, 0.1381 n + 0.815)``."""
    n = np.asarray(n, dtype=float)
    return -0.49 * n + 1.6683, 0.1381 * n + 0.815


@lru_cache(maxsize=64)
def _jacobi_01(n_nodes: int, beta: float) -> tuple[FloatArray, FloatArray]:
    """Nodes and weights for ``int_0^1 x^beta f(x) dx``."""
    t, w = special.roots_jacobi(n_nodes, 0.0, beta)
    return 0.5 * (t + 1.0), w * 0.5 ** (beta + 1.0)


@lru_cache(maxsize=8)
def _legendre_01(n_nodes: int) -> tuple[FloatArray, FloatArray]:
    t, w = np.polynomial.legendre.leggauss(n_nodes)
    return 0.5 * (t + 1.0), 0.5 * w


def _check_slip(slip: FloatArray) -> None:
    if not np.all(np.isfinite(slip)) or np.any(slip < -1.0) or np.any(slip >= 1.0):
        raise ValueError("slip must be in [-1, 1) (Eq. 3)")


def driven_wheel_forces(
    sinkage: ArrayLike,
    slip: ArrayLike,
    soil: SoilParameters,
    radius: float,
    width: float,
    theta_2: float = 0.0,
    method: Literal["integral", "triangular"] = "integral",
    n_nodes: int = _QUAD_NODES,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Drawbar pull, vertical load and driving torque of a driven rigid wheel.

    ``method="integral"`` integrates Eqs. (10), (11)/(14) and (12) numerically: each stress
    zone is mapped to ``x in [0, 1]`` so that the ``(.)^n`` end singularity of Eqs. (5)-(6)
    becomes a Gauss-Jacobi weight ``x^n`` (the cohesive part of the shear uses Gauss-Legendre).
    ``method="triangular"`` uses the triangular equivalents of Eqs. (15)-(16) scaled by the
    factors of Eq. (13), integrated in closed form.

    Args:
        sinkage: Sinkage ``z`` of the lowest rim point [m], in [0, radius]; broadcast with ``slip``.
        slip: Slip ``i`` of Eq. (3), in [-1, 1).
        soil: Soil parameters.
        radius: Wheel radius ``r`` [m].
        width: Wheel width ``b`` [m].
        theta_2: Signed rear (exit) angle [rad], ``<= 0`` (see module docstring); default 0.
        method: ``"integral"`` or ``"triangular"``.
        n_nodes: Quadrature nodes per zone for ``"integral"``.

    Returns:
        ``(F_x, F_z, T)``: drawbar pull [N] (positive forwards), vertical load [N] (positive up
        on the wheel) and driving torque [N m], each of the broadcast shape.
    """
    radius = _positive("radius", radius, "m")
    width = _positive("width", width, "m")
    fx, fz, tq, _ = _driven_integrals(sinkage, slip, soil, radius, width, theta_2, method, n_nodes)
    rb = radius * width
    return rb * fx, rb * fz, radius * rb * tq


def _driven_integrals(sinkage, slip, soil, radius, width, theta_2, method, n_nodes=_QUAD_NODES):
    """Validated dimensionless integrals of the driven wheel: ``(F_x, F_z, T, sigma area)``
    divided by ``r b``, ``r b``, ``r^2 b`` and 1 (areas in Pa rad)."""
    theta_2 = float(theta_2)
    if not (math.isfinite(theta_2) and -math.pi / 2 <= theta_2 <= 0.0):
        raise ValueError(f"theta_2 must be in [-pi/2, 0] rad (signed rear angle), got {theta_2!r}")
    if method not in ("integral", "triangular"):
        raise ValueError(f"method must be 'integral' or 'triangular', got {method!r}")
    if isinstance(n_nodes, bool) or not isinstance(n_nodes, int | np.integer) or not 2 <= n_nodes <= 1000:
        raise ValueError(f"n_nodes must be an integer in [2, 1000] (quadrature nodes per zone), got {n_nodes!r}")
    z, i = np.broadcast_arrays(_as_sinkage(sinkage, radius), np.asarray(slip, dtype=float))
    _check_slip(i)
    th1 = np.arccos(1.0 - z / radius)
    thm = max_stress_angle(th1, i, soil)
    if np.any(thm < theta_2):
        raise ValueError("theta_2 must not exceed theta_m = (c1 + c2 i) theta_1")
    scale = soil.modulus(width) * (radius / width) ** soil.n
    if method == "integral":
        return _driven_integral(th1, thm, i, theta_2, soil, radius, scale, int(n_nodes))
    return _driven_triangular(th1, thm, i, theta_2, soil, radius, scale)


def stress_areas(
    sinkage: ArrayLike,
    slip: ArrayLike,
    soil: SoilParameters,
    radius: float,
    width: float,
    theta_2: float = 0.0,
    method: Literal["integral", "triangular"] = "integral",
) -> tuple[FloatArray, FloatArray]:
    """Areas under the normal and shear stress distributions, ``int sigma dtheta`` and
    ``int tau dtheta`` over the contact [Pa rad] (the quantity of the paper's Fig. 4)."""
    radius = _positive("radius", radius, "m")
    width = _positive("width", width, "m")
    _, _, tau_area, sigma_area = _driven_integrals(sinkage, slip, soil, radius, width, theta_2, method)
    return sigma_area, tau_area


def _driven_integral(th1, thm, i, th2, soil, radius, scale, n_nodes):
    """Dimensionless integrals ``(int tau cos - sigma sin, int sigma cos + tau sin, int tau)``."""
    n = soil.n
    tan_phi = math.tan(soil.phi)
    xj, wj = _jacobi_01(n_nodes, n)
    xl, wl = _legendre_01(n_nodes)
    th1e, thme, ie = th1[..., None], thm[..., None], i[..., None]
    span_1 = th1e - thme
    span_2 = thme - th2
    out = [np.zeros(th1.shape) for _ in range(4)]
    # zone 1: theta = theta_1 - span_1 x; zone 2: theta = theta_2 + span_2 x, equivalent angle theta_1 - span_1 x
    for span, theta_of in ((span_1, lambda x: th1e - span_1 * x), (span_2, lambda x: th2 + span_2 * x)):
        # sigma / x^n at the Jacobi nodes (smooth), and the angle there
        th_j = theta_of(xj)
        sig_over = _shape_stress(xj, th1e, span_1, scale, n) / xj**n
        j_j = radius * (th1e - th_j - (1.0 - ie) * (np.sin(th1e) - np.sin(th_j)))
        mob_j = np.sign(j_j) * -np.expm1(-np.abs(j_j) / soil.K)
        th_l = theta_of(xl)
        j_l = radius * (th1e - th_l - (1.0 - ie) * (np.sin(th1e) - np.sin(th_l)))
        mob_l = np.sign(j_l) * -np.expm1(-np.abs(j_l) / soil.K)
        tau_sig = tan_phi * sig_over * mob_j  # frictional shear / x^n
        tau_coh = soil.c * mob_l  # cohesive shear
        sig_cos = np.sum(wj * sig_over * np.cos(th_j), axis=-1)
        sig_sin = np.sum(wj * sig_over * np.sin(th_j), axis=-1)
        tau_cos = np.sum(wj * tau_sig * np.cos(th_j), axis=-1) + np.sum(wl * tau_coh * np.cos(th_l), axis=-1)
        tau_sin = np.sum(wj * tau_sig * np.sin(th_j), axis=-1) + np.sum(wl * tau_coh * np.sin(th_l), axis=-1)
        tau_int = np.sum(wj * tau_sig, axis=-1) + np.sum(wl * tau_coh, axis=-1)
        s = span[..., 0]
        out[0] += s * (tau_cos - sig_sin)
        out[1] += s * (sig_cos + tau_sin)
        out[2] += s * tau_int
        out[3] += s * np.sum(wj * sig_over, axis=-1)
    return tuple(out)


def _linear_moments(a: FloatArray, b: FloatArray, fa: FloatArray, fb: FloatArray):
    """``int_a^b L cos``, ``int_a^b L sin`` and ``int_a^b L`` for the line L with L(a)=fa, L(b)=fb."""
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(b > a, (fb - fa) / (b - a), 0.0)
    m_cos = (fb * np.sin(b) + slope * np.cos(b)) - (fa * np.sin(a) + slope * np.cos(a))
    m_sin = (-fb * np.cos(b) + slope * np.sin(b)) - (-fa * np.cos(a) + slope * np.sin(a))
    m_one = 0.5 * (fa + fb) * (b - a)
    return m_cos, m_sin, m_one


def _driven_triangular(th1, thm, i, th2, soil, radius, scale):
    fac_ns, fac_ss = modifying_factors(soil.n)
    sig_m = scale * np.maximum(np.cos(thm) - np.cos(th1), 0.0) ** soil.n
    j_m = radius * (th1 - thm - (1.0 - i) * (np.sin(th1) - np.sin(thm)))
    tau_m = janosi_shear(sig_m, j_m, soil)
    th2a = np.full_like(th1, th2)
    j_2 = radius * (th1 - th2a - (1.0 - i) * (np.sin(th1) - np.sin(th2a)))
    tau_2 = janosi_shear(0.0, j_2, soil)
    s_nm = fac_ns * sig_m
    s_tm = fac_ss * tau_m
    zero = np.zeros_like(th1)
    n1c, n1s, _ = _linear_moments(thm, th1, s_nm, zero)
    n2c, n2s, _ = _linear_moments(th2a, thm, zero, s_nm)
    t1c, t1s, t1 = _linear_moments(thm, th1, s_tm, zero)
    t2c, t2s, t2 = _linear_moments(th2a, thm, tau_2, s_tm)
    fx = (t1c + t2c) - (n1s + n2s)
    fz = (n1c + n2c) + (t1s + t2s)
    return fx, fz, t1 + t2, 0.5 * s_nm * (th1 - th2a)


# --------------------------------------------------------------------------------------
# Clamped wheel pressed vertically (Sec. 3 of the paper)
# --------------------------------------------------------------------------------------


def clamped_wheel_kz_paper(soil: SoilParameters, radius: float, width: float, f: float = F_PAPER) -> float:
    """The paper's vertical soil stiffness ``k_z = (k1 + k2 b) sqrt(f r) / b^(n-1)``, Eq. (25) [N/m^(n+1/2)]."""
    radius = _positive("radius", radius, "m")
    width = _positive("width", width, "m")
    return soil.modulus(width) * math.sqrt(f * radius) / width ** (soil.n - 1.0)


def series_coefficients(
    n: ArrayLike, modulus: ArrayLike, radius: float, width: float, terms: int = 4
) -> tuple[FloatArray, FloatArray]:
    """Vectorised coefficients of :func:`clamped_wheel_coefficients` for many soils.

    Args:
        n: Sinkage exponents, shape (N,).
        modulus: ``k1 + k2 b`` [Pa], shape (N,).
        radius, width: Wheel radius and width [m].
        terms: Number of series terms.

    Returns:
        ``(p, C)``: exponents ``n + 1/2``, shape (N,), and coefficients, shape (N, terms).
    """
    n = np.atleast_1d(_finite("n", n))
    modulus = np.atleast_1d(_finite("modulus", modulus))
    if np.any(n <= 0.0) or np.any(n > 2.0):
        raise ValueError(f"n must be in (0, 2], got values in [{n.min():g}, {n.max():g}]")
    if np.any(modulus <= 0.0):
        raise ValueError(f"modulus k1 + k2 b must be > 0 Pa, got values down to {modulus.min():g}")
    radius = _positive("radius", radius, "m")
    width = _positive("width", width, "m")
    terms = int(check_range("terms", terms, 1, 10_000))
    j0 = math.sqrt(math.pi) * np.exp(special.gammaln(n + 1.0) - special.gammaln(n + 1.5)) / 2.0
    lead = 2.0**1.5 * modulus * width ** (1.0 - n) * math.sqrt(radius) * j0
    coef = np.empty((n.size, int(terms)))
    c_prev, c_k, j_ratio = 0.0, 1.0, np.ones_like(n)
    for k in range(int(terms)):
        if k > 0:
            c_prev, c_k = c_k, c_k * (k - 0.5) / k
            j_ratio = j_ratio * (k - 0.5) / (k + n + 0.5)
        coef[:, k] = lead * (c_k - 2.0 * c_prev) * j_ratio * (2.0 * radius) ** -k
    return n + 0.5, coef


def clamped_wheel_coefficients(
    soil: SoilParameters, radius: float, width: float, terms: int = 4
) -> tuple[float, FloatArray]:
    """Exact series of Eq. (17): ``F_z(z) = sum_k C_k z^(n + 1/2 + k)``.

    Derivation. With ``s = sin(theta/2)``, ``s_1 = sin(theta_1/2)`` and ``m = s_1^2 = z/(2r)``
    (Eq. 20 gives ``1 - cos theta_1 = 2 s_1^2 = z/r``), ``cos theta - cos theta_1 = 2(s_1^2 - s^2)``
    and ``d theta = 2 ds / sqrt(1 - s^2)``. Substituting ``s = s_1 u`` in Eq. (17) with
    ``sigma_1`` of Eq. (5)::

        F_z = 2 r b (k1 + k2 b)(r/b)^n 2^(n+1) m^(n+1/2)
              * int_0^1 (1 - u^2)^n (1 - 2 m u^2) (1 - m u^2)^(-1/2) du.

    Expanding ``(1 - 2 m x)(1 - m x)^(-1/2) = sum_k a_k m^k x^k`` with
    ``a_k = c_k - 2 c_(k-1)``, ``c_k = (1/2)_k / k!``, and using
    ``int_0^1 (1 - u^2)^n u^(2k) du = J_k = B(k + 1/2, n + 1) / 2`` gives::

        F_z = 2^(3/2) (k1 + k2 b) b^(1-n) sqrt(r) J_0 z^(n+1/2) sum_k (a_k J_k / J_0) (z / 2r)^k

    with ``J_0 = sqrt(pi) Gamma(n+1) / (2 Gamma(n + 3/2))`` and ``J_k / J_(k-1) =
    (k - 1/2) / (k + n + 1/2)``. The series converges for ``z < 2r``; at ``z <= r/2``
    (``m <= 1/4``) four terms are within 1e-4 of the integral and 60 terms reach round-off.
    The leading term alone is the small-sinkage limit; the paper's Eq. (24) has the same
    power ``n + 1/2`` but the coefficient ``sqrt(f) = 1.43`` in place of ``2^(3/2) J_0``
    (2.53 at n = 0.2, 1.89 at n = 1, 1.63 at n = 1.6), because its triangle of Eq. (18) does not
    have the area of the real stress distribution.

    Returns:
        ``(p, C)`` with ``p = n + 1/2`` and ``C`` the coefficients [N/m^(p+k)], shape ``(terms,)``.
    """
    radius = _positive("radius", radius, "m")
    width = _positive("width", width, "m")
    p, coef = series_coefficients(soil.n, soil.modulus(width), radius, width, terms)
    return float(p[0]), coef[0]


def _clamped_integral(z: FloatArray, soil: SoilParameters, radius: float, width: float, n_nodes: int = _QUAD_NODES):
    """Eq. (17) by Gauss-Jacobi quadrature in ``u`` (the form of the derivation above)."""
    n = soil.n
    # int_0^1 (1-u^2)^n g(u) du = int_0^1 (1-u)^n [(1+u)^n g(u)] du
    x, w = _jacobi_01(n_nodes, n)
    u = 1.0 - x
    m = (z / (2.0 * radius))[..., None]
    g = (1.0 + u) ** n * (1.0 - 2.0 * m * u**2) / np.sqrt(1.0 - m * u**2)
    integral = np.sum(w * g, axis=-1)
    pref = 2.0 * radius * width * soil.modulus(width) * (radius / width) ** n * 2.0 ** (n + 1.0)
    return pref * (z / (2.0 * radius)) ** (n + 0.5) * integral


def clamped_wheel_force(
    sinkage: ArrayLike,
    soil: SoilParameters,
    radius: float,
    width: float,
    method: ClampedMethod = "series",
) -> FloatArray:
    """Vertical soil reaction on a clamped rigid wheel pressed to sinkage ``z`` [N].

    Methods:
        ``"paper"``: Eqs. (24)-(26) exactly as written, ``F = k_z z^(n+1/2)`` with ``f = 2.0408``.
        ``"triangle"``: Eq. (18) without the straight-line fit of Eq. (19),
            ``F = 2 r b sigma_m (1 - cos theta_1) / theta_1``.
        ``"integral"``: Eq. (17) with ``sigma_1`` of Eq. (5), Gauss-Jacobi quadrature.
        ``"series"``: four-term closed form of :func:`clamped_wheel_coefficients`
            (within 1e-4 of the integral for z/r <= 0.5, n in [0.2, 1.6]); the default.
        ``"exact"``: the same series to 60 terms (round-off agreement with the integral).

    Args:
        sinkage: Sinkage ``z`` [m], in [0, radius], any shape.
        soil: Soil parameters.
        radius: Wheel radius ``r`` [m].
        width: Wheel width ``b`` [m].

    Returns:
        Vertical force [N], same shape as ``sinkage``.
    """
    radius = _positive("radius", radius, "m")
    width = _positive("width", width, "m")
    z = _as_sinkage(sinkage, radius)
    if method == "paper":
        return clamped_wheel_kz_paper(soil, radius, width) * z ** (soil.n + 0.5)
    if method == "triangle":
        th1 = np.arccos(1.0 - z / radius)
        sigma_m = pressure_sinkage(z, soil, width)
        with np.errstate(invalid="ignore", divide="ignore"):
            shape = np.where(th1 > 0, 2.0 * (1.0 - np.cos(th1)) / th1, 0.0)
        return radius * width * sigma_m * shape
    if method == "integral":
        return _clamped_integral(z, soil, radius, width)
    if method in _SERIES_TERMS:
        p, coef = clamped_wheel_coefficients(soil, radius, width, _SERIES_TERMS[method])
        return z**p * np.polynomial.polynomial.polyval(z, coef)
    raise ValueError(f"method must be one of 'series', 'exact', 'integral', 'paper', 'triangle'; got {method!r}")


def clamped_wheel_work(
    sinkage: ArrayLike,
    soil: SoilParameters,
    radius: float,
    width: float,
    method: Literal["series", "exact", "paper"] = "series",
) -> FloatArray:
    """Plastic work ``int_0^z F_z dz`` [J] done on the soil by pressing the wheel to sinkage ``z``."""
    radius = _positive("radius", radius, "m")
    width = _positive("width", width, "m")
    z = _as_sinkage(sinkage, radius)
    if method == "paper":
        p = soil.n + 0.5
        return clamped_wheel_kz_paper(soil, radius, width) * z ** (p + 1.0) / (p + 1.0)
    if method in _SERIES_TERMS:
        p, coef = clamped_wheel_coefficients(soil, radius, width, _SERIES_TERMS[method])
        k = np.arange(coef.size)
        return z ** (p + 1.0) * np.polynomial.polynomial.polyval(z, coef / (p + 1.0 + k))
    raise ValueError(f"method must be one of 'series', 'exact', 'paper'; got {method!r}")


def fit_eq19_gradient(max_angle_deg: float = 45.0, n_points: int = 2001, through_origin: bool = True) -> float:
    """Least-squares gradient of ``2 (1 - cos t) / t`` against ``t`` on ``(0, max_angle]`` (Eq. 19).

    With ``through_origin=True`` (the form of Eq. 19, no intercept) the line is ``a t``; with
    ``False`` an intercept is fitted too and only the gradient is returned. Uniform samples in t.
    """
    t = np.linspace(0.0, math.radians(max_angle_deg), n_points)[1:]
    y = 2.0 * (1.0 - np.cos(t)) / t
    if through_origin:
        return float(np.dot(t, y) / np.dot(t, t))
    return float(np.polyfit(t, y, 1)[0])
