"""The whole identification of ``rover-soil identify``: fits, bootstrap, cross-validation and the
wheel prediction (:func:`identify`, :class:`Identification`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .fit import DEFAULT_BINS, Z_REF, OffsetMode, fit_model
from .models import MODELS, PlateLength
from .plates import PlateTest, check_tests, plate_diameters
from .uncertainty import Bootstrap, CrossValidation, bootstrap, cross_validate
from .wheel import WheelPrediction, check_wheel_size, predict_wheel

__all__ = ["Identification", "identify"]


@dataclass
class Identification:
    """Everything ``rover-soil identify`` computes.

    Attributes:
        tests: The plate tests.
        fits: Bootstrap (with the point fit) per model name.
        cv: Cross-validation, or None with fewer than three diameters.
        warnings: Notes for the report (one diameter, one test per diameter, bounds hit, ...).
        settings: The fit settings (offset, bounds, weights, bootstrap).
        wheel: Wheel predictions per model (empty unless requested).
    """

    tests: list[PlateTest]
    fits: dict[str, Bootstrap]
    cv: CrossValidation | None
    warnings: list[str]
    settings: dict[str, Any]
    wheel: dict[str, WheelPrediction] = field(default_factory=dict)

    @property
    def best(self) -> str:
        """Model of the main soil file: smallest cross-diameter error, else the first fitted."""
        if self.cv is not None:
            return min((m for m in self.fits), key=self.cv.mean_rms)
        return next(iter(self.fits))


def identify(
    tests: Sequence[PlateTest],
    models: Sequence[str] = MODELS,
    *,
    offset: OffsetMode = "fit",
    offset_bound: float = 0.003,
    plate_length: PlateLength = "radius",
    force_floor: float = 0.05,
    bins: int | None = DEFAULT_BINS,
    resamples: int = 300,
    seed: int = 0,
    confidence: float = 0.95,
    wheel: tuple[float, float] | None = None,
    wheel_sinkage: ArrayLike | None = None,
) -> Identification:
    """Fit ``models`` to ``tests``, bootstrap them, cross-validate across diameters.

    Args:
        tests: Plate tests (at least two).
        models: Model names (one diameter: a single ``"size-independent"`` fit instead).
        wheel: ``(radius, width)`` [m] of a wheel whose clamped-wheel curve is predicted.
        wheel_sinkage: Sinkage grid [m] of the prediction (default 0 to the radius, 0.5 mm steps).
        Other arguments: see :func:`fit_model` and :func:`bootstrap`.
    """
    tests = list(tests)
    warnings = check_tests(tests)
    for m in models:
        if m not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {m!r}")
    if not models:
        raise ValueError("give at least one model")
    kw: dict[str, Any] = dict(
        offset=offset, offset_bound=offset_bound, plate_length=plate_length, force_floor=force_floor, bins=bins
    )
    single = plate_diameters(tests).size == 1
    names = ["size-independent"] if single else list(dict.fromkeys(models))
    fits: dict[str, Bootstrap] = {}
    for m in names:
        point = fit_model(tests, m, **kw)
        if not point.success:
            warnings.append(f"{m}: the least-squares fit did not report convergence")
        if point.at_bound:
            warnings.append(f"{m}: ended on a bound: {', '.join(point.at_bound)}")
        fits[m] = bootstrap(tests, m, resamples=resamples, seed=seed, confidence=confidence, point=point, **kw)
        if fits[m].failed:
            warnings.append(f"{m}: {fits[m].failed} of {resamples} bootstrap fits did not converge (left out)")
    cv = None
    if plate_diameters(tests).size >= 3:
        cv = cross_validate(tests, names, **kw)
    settings = {
        "models": names,
        "offset": offset,
        "offset_bound_m": offset_bound,
        "plate_length_b": plate_length,
        "force_floor": force_floor,
        "bins_per_test": bins,
        "bootstrap_resamples": resamples,
        "seed": seed,
        "confidence": confidence,
        "z_ref_m": Z_REF,
    }
    result = Identification(tests, fits, cv, warnings, settings)
    if wheel is not None:
        radius, width = check_wheel_size(*wheel)
        z = np.linspace(0.0, radius, int(round(radius / 0.0005)) + 1) if wheel_sinkage is None else wheel_sinkage
        for m, boot in fits.items():
            try:
                result.wheel[m] = predict_wheel(boot, radius, width, z)
            except ValueError as exc:
                warnings.append(f"{m}: no wheel prediction: {exc}")
    return result
