"""Soil-law registry: the one place where the clamped wheel's loading curve is built.

A soil law turns a soil (exponent ``n``, modulus ``k1 + k2 b`` at the wheel width) and a wheel
(radius, width) into the loading curve the dynamics integrate,
``F(z) = z^p sum_k C_k z^k`` [N], as ``(p, C)``. The simulator
(:mod:`rover_soil_env.dynamics`), the environment core and the solve_ivp reference all build
their curve through :func:`law_coefficients`.

| law | terms | curve |
|---|---|---|
| ``"series"`` (default) | 4 | closed-form series of Eq. (17), within 1.5e-4 of it for z/r <= 0.5 |
| ``"exact"`` | 60 | the same series to round-off (Eq. 17 with sigma_1 of Eq. 5) |
| ``"paper"`` | 1 | Eqs. (24)-(26) as printed, ``k_z z^(n+1/2)`` with f = 2.0408 (7-44 % low) |

To add a law: write a vectorised builder ``(n, modulus, radius, width) -> (p, C)`` with
``C`` of shape ``(N, terms)`` and register it in :data:`LAWS`; the env's ``law`` argument
and :func:`rover_soil_env.simulate` accept it from then on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .soil import SoilParameters
from .terramechanics import EXACT_SERIES_TERMS, F_PAPER, SERIES_TERMS, series_coefficients

__all__ = ["LAWS", "SoilLaw", "law_coefficients", "law_names", "soil_law", "soil_law_curve"]

FloatArray = NDArray[np.float64]
Builder = Callable[[FloatArray, FloatArray, float, float], tuple[FloatArray, FloatArray]]


@dataclass(frozen=True)
class SoilLaw:
    """One registered loading law.

    Attributes:
        name: Registry key.
        terms: Number of coefficients ``C_k`` (the width of the kernel's parameter tail).
        description: One line for tables and errors.
        build: Vectorised builder ``(n (N,), modulus [Pa] (N,), radius [m], width [m])`` ->
            ``(p (N,), C (N, terms))``.
    """

    name: str
    terms: int
    description: str
    build: Builder


def _series(terms: int) -> Builder:
    def build(n: FloatArray, modulus: FloatArray, radius: float, width: float) -> tuple[FloatArray, FloatArray]:
        return series_coefficients(n, modulus, radius, width, terms)

    return build


def _paper(n: FloatArray, modulus: FloatArray, radius: float, width: float) -> tuple[FloatArray, FloatArray]:
    # Eq. (25): k_z = (k1 + k2 b) sqrt(f r) / b^(n - 1), with the scalar pow of
    # terramechanics.clamped_wheel_kz_paper (numpy's vectorised pow may differ in the last bit)
    root = math.sqrt(F_PAPER * radius)
    kz = np.array([float(m) * root / width ** (float(e) - 1.0) for e, m in zip(n, modulus)])
    return n + 0.5, kz.reshape(-1, 1)


LAWS: dict[str, SoilLaw] = {
    law.name: law
    for law in (
        SoilLaw("series", SERIES_TERMS, "closed-form series of Eq. (17), 4 terms", _series(SERIES_TERMS)),
        SoilLaw("exact", EXACT_SERIES_TERMS, "series of Eq. (17) to round-off, 60 terms", _series(EXACT_SERIES_TERMS)),
        SoilLaw("paper", 1, "Eqs. (24)-(26) as printed (f = 2.0408)", _paper),
    )
}


def law_names() -> tuple[str, ...]:
    """Registered law names."""
    return tuple(LAWS)


def soil_law(name: str) -> SoilLaw:
    """The registered law ``name``; ``ValueError`` naming the known laws otherwise."""
    if not isinstance(name, str) or name not in LAWS:
        raise ValueError(f"law must be one of {list(LAWS)}, got {name!r}")
    return LAWS[name]


def law_coefficients(
    law: str, n: ArrayLike, modulus: ArrayLike, radius: float, width: float
) -> tuple[FloatArray, FloatArray]:
    """Loading curves ``F(z) = z^p sum_k C_k z^k`` of many soils under one wheel.

    Args:
        law: Registered law name (:data:`LAWS`).
        n: Sinkage exponents, shape (N,) or scalar.
        modulus: ``k1 + k2 b`` at the wheel width [Pa], shape (N,) or scalar.
        radius: Wheel radius [m].
        width: Wheel width [m].

    Returns:
        ``(p, C)``: exponents, shape (N,), and coefficients [N/m^(p+k)], shape (N, terms).
    """
    spec = soil_law(law)
    n_arr = np.atleast_1d(np.asarray(n, dtype=float))
    modulus_arr = np.atleast_1d(np.asarray(modulus, dtype=float))
    return spec.build(n_arr, modulus_arr, float(radius), float(width))


def soil_law_curve(soil: SoilParameters, radius: float, width: float, law: str = "series") -> tuple[float, FloatArray]:
    """``(p, C)`` of one soil under one wheel: the scalar form of :func:`law_coefficients`."""
    p, coef = law_coefficients(law, soil.n, soil.modulus(width), radius, width)
    return float(p[0]), coef[0]
