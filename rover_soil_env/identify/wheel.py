"""The clamped-wheel force-sinkage curve (Eq. 17) predicted from a plate fit, with its bootstrap band.

A wheel's ``b`` is its width (Eq. 1): each bootstrap parameter set is converted to
:class:`~rover_soil_env.soil.SoilParameters` at the wheel width (:meth:`ModelFit.to_reece`) and
fed to :func:`~rover_soil_env.terramechanics.clamped_wheel_force`. Lengths [m], forces [N].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ..soil import SoilParameters
from ..terramechanics import clamped_wheel_force
from .fit import ModelFit
from .plates import FloatArray
from .uncertainty import Bootstrap

__all__ = ["WHEEL_SIZE_RANGE", "WheelPrediction", "check_wheel_size", "predict_wheel"]

#: Wheel radius and width accepted by ``--predict-wheel`` [m] (rover wheels are 0.05-1 m; the
#: sinkage grid has radius / 0.5 mm points, so a radius of 1e6 m asked for 15 GB).
WHEEL_SIZE_RANGE = (0.005, 5.0)


def check_wheel_size(radius: float, width: float) -> tuple[float, float]:
    """The wheel of ``--predict-wheel`` as floats [m], each within :data:`WHEEL_SIZE_RANGE`, else ``ValueError``."""
    radius, width = float(radius), float(width)
    lo, hi = WHEEL_SIZE_RANGE
    if not (lo <= radius <= hi and lo <= width <= hi):
        hint = "; in mm? give metres" if radius > hi or width > hi else ""
        raise ValueError(
            f"--predict-wheel RADIUS WIDTH must each be in [{lo:g}, {hi:g}] m, got {radius!r} {width!r}{hint}"
        )
    return radius, width


@dataclass(frozen=True)
class WheelPrediction:
    """Clamped-wheel force-sinkage curve (Eq. 17) predicted from a plate fit.

    Attributes:
        model: The plate model.
        radius, width: Wheel radius and width [m].
        sinkage: Sinkage grid [m], shape (K,).
        force: Force of the fit to all tests [N], shape (K,).
        lo, hi: Bootstrap percentile band [N], shape (K,).
        soil: The Reece-form soil of the point fit at the wheel width.
        invalid: Bootstrap resamples without a positive modulus at this width (left out).
    """

    model: str
    radius: float
    width: float
    sinkage: FloatArray
    force: FloatArray
    lo: FloatArray
    hi: FloatArray
    soil: SoilParameters
    invalid: int = 0


def predict_wheel(
    boot: Bootstrap,
    radius: float,
    width: float,
    sinkage: ArrayLike,
    method: Literal["series", "exact", "integral"] = "exact",
) -> WheelPrediction:
    """Predicted vertical force [N] of a smooth clamped wheel pressed to ``sinkage`` [m].

    Each bootstrap parameter set is converted with :meth:`ModelFit.to_reece` at ``width`` and
    fed to :func:`~rover_soil_env.terramechanics.clamped_wheel_force` (Eq. 17, ``method``;
    ``"exact"`` is the 60-term series, valid to ``z = radius``); the band is the pointwise
    percentile band. Size-power fits use the plate of diameter ``2 width`` (radius convention).
    """
    z = np.asarray(sinkage, dtype=float)
    point = boot.point
    soil = point.to_reece(width)
    force = clamped_wheel_force(z, soil, radius, width, method=method)
    curves, invalid = [], 0
    for p in boot.sample_params():
        fit = ModelFit(point.model, p, point.offsets, (), (), point.offset, point.plate_length, 0.0, True)
        try:
            s = fit.to_reece(width)
        except ValueError:
            invalid += 1
            continue
        curves.append(clamped_wheel_force(z, s, radius, width, method=method))
    lo, hi = boot.band(curves) if curves else (np.full_like(z, np.nan), np.full_like(z, np.nan))
    return WheelPrediction(point.model, float(radius), float(width), z, force, lo, hi, soil, invalid)
