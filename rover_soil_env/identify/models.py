"""The pressure-sinkage models fitted to plate tests, ``p = M(d) z^n`` with a size law ``M(d)``.

* ``"bekker"``: ``p = (k_c / b + k_phi) z^n``;
* ``"reece"``: ``p = (k1 + k2 b) (z / b)^n`` (the paper's Eq. 1);
* ``"size-power"``: ``p = (k / d^m) z^n`` (Meirion-Griffith and Spenko 2011);
* ``"size-independent"``: ``p = k_phi z^n``, the one-diameter fallback.

``b`` is the plate radius (Bekker's convention, ``plate_length="radius"``) or its diameter; see
:mod:`rover_soil_env.identify`. Units are SI: pressures [Pa], lengths [m].
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .plates import FloatArray

__all__ = ["MODELS", "PARAMETERS", "Model", "PlateLength", "model_modulus", "model_pressure", "plate_b"]

Model = Literal["bekker", "reece", "size-power", "size-independent"]
PlateLength = Literal["radius", "diameter"]

#: Models fitted across plate sizes (``"size-independent"`` is the one-diameter fallback).
MODELS: tuple[str, ...] = ("bekker", "reece", "size-power")
#: Parameter names and units of each model.
PARAMETERS: dict[str, tuple[tuple[str, str], ...]] = {
    "bekker": (("n", "-"), ("k_c", "N/m^(n+1)"), ("k_phi", "N/m^(n+2)")),
    "reece": (("n", "-"), ("k1", "Pa"), ("k2", "N/m^3")),
    "size-power": (("n", "-"), ("k", "N/m^(n+2-m)"), ("m", "-")),
    "size-independent": (("n", "-"), ("k_phi", "N/m^(n+2)")),
}


def plate_b(diameter: ArrayLike, plate_length: PlateLength) -> FloatArray:
    """Plate length ``b`` [m] of circular plates of diameter ``diameter`` [m] (any shape): the
    radius ``d / 2`` or the diameter, by ``plate_length``; else ``ValueError``."""
    d = np.asarray(diameter, dtype=float)
    if plate_length == "radius":
        return d / 2.0
    if plate_length == "diameter":
        return d
    raise ValueError(f"plate_length must be 'radius' or 'diameter', got {plate_length!r}")


def model_modulus(model: str, params: dict[str, float], diameter: ArrayLike, plate_length: PlateLength) -> FloatArray:
    """``M(d)`` [N/m^(n+2)] with ``p = M(d) z^n`` for plates of diameter ``d`` [m] (any shape)."""
    d = np.asarray(diameter, dtype=float)
    b = plate_b(d, plate_length)
    n = params["n"]
    if model == "bekker":
        return params["k_c"] / b + params["k_phi"]
    if model == "reece":
        return (params["k1"] + params["k2"] * b) * b ** (-n)
    if model == "size-power":
        return params["k"] * d ** (-params["m"])
    if model == "size-independent":
        return np.full_like(d, params["k_phi"])
    raise ValueError(f"model must be one of {MODELS + ('size-independent',)}, got {model!r}")


def model_pressure(
    model: str, params: dict[str, float], diameter: float, sinkage: ArrayLike, plate_length: PlateLength = "radius"
) -> FloatArray:
    """Pressure [Pa] under a circular plate of diameter ``diameter`` [m] at ``sinkage`` [m] (any shape)."""
    z = np.maximum(np.asarray(sinkage, dtype=float), 0.0)
    return model_modulus(model, params, diameter, plate_length) * z ** params["n"]
