"""Uncertainty and model choice: the bootstrap over whole tests and leave-one-diameter-out
cross-validation.

:func:`bootstrap` refits a model on resamples of whole tests, stratified by diameter (points
within a test are not independent), and gives percentile intervals and bands
(:class:`Bootstrap`). :func:`cross_validate` fits each model on all diameters but one and
predicts the held-out tests (:class:`CrossValidation`). The methods are documented in
:mod:`rover_soil_env.identify`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .fit import DEFAULT_BINS, ModelFit, OffsetMode, fit_model, fit_offsets, relative_errors
from .models import MODELS, PARAMETERS, PlateLength, model_pressure
from .plates import FloatArray, PlateDataError, PlateTest, plate_diameters

__all__ = ["Bootstrap", "CrossValidation", "bootstrap", "cross_validate"]


@dataclass(frozen=True)
class Bootstrap:
    """Bootstrap over whole tests, stratified by diameter.

    Attributes:
        model: The model.
        names: Parameter names, in the column order of ``samples``.
        samples: Parameter values per resample, shape (resamples, parameters).
        point: The fit to all tests.
        seed: Seed of ``numpy.random.default_rng``.
        confidence: Level of the percentile intervals.
        failed: Resamples whose fit did not converge (dropped).
    """

    model: str
    names: tuple[str, ...]
    samples: FloatArray
    point: ModelFit
    seed: int
    confidence: float
    failed: int

    def interval(self, name: str) -> tuple[float, float]:
        """Percentile confidence interval of parameter ``name``."""
        col = self.samples[:, self.names.index(name)]
        a = (1.0 - self.confidence) / 2.0
        lo, hi = np.percentile(col, [100.0 * a, 100.0 * (1.0 - a)])
        return float(lo), float(hi)

    def sample_params(self) -> list[dict[str, float]]:
        """The parameters of each resample (a row of ``samples``) by name."""
        return [dict(zip(self.names, map(float, row))) for row in self.samples]

    def band(self, values: Iterable[FloatArray]) -> tuple[FloatArray, FloatArray]:
        """Pointwise percentile band of per-resample curves ``values`` (each shape (K,))."""
        stack = np.array(list(values))
        a = (1.0 - self.confidence) / 2.0
        lo, hi = np.nanpercentile(stack, [100.0 * a, 100.0 * (1.0 - a)], axis=0)
        return lo, hi

    def force_band(self, diameter: float, sinkage: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Band [N] of the fitted force on a plate of diameter ``diameter`` [m] at ``sinkage`` [m]."""
        area = math.pi * diameter**2 / 4.0
        pl = self.point.plate_length
        return self.band(model_pressure(self.model, p, diameter, sinkage, pl) * area for p in self.sample_params())

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "resamples": int(self.samples.shape[0]),
            "failed": self.failed,
            "seed": self.seed,
            "confidence": self.confidence,
            "scheme": "whole tests resampled with replacement within each diameter; percentile intervals",
            "intervals": {name: list(self.interval(name)) for name in self.names},
        }


def bootstrap(
    tests: Sequence[PlateTest],
    model: str = "bekker",
    *,
    resamples: int = 300,
    seed: int = 0,
    confidence: float = 0.95,
    point: ModelFit | None = None,
    **fit_kwargs: Any,
) -> Bootstrap:
    """Refit ``model`` on ``resamples`` stratified resamples of whole tests.

    Each resample draws, for every diameter, as many tests of that diameter as the data has,
    with replacement (``numpy.random.default_rng(seed)``), so every resample keeps all
    diameters. Fits start from the fit to all data (``point``, computed when None).

    Raises:
        PlateDataError: fewer than two tests.
    """
    if len(tests) < 2:
        raise PlateDataError("the bootstrap over tests needs at least two tests")
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if point is None:
        point = fit_model(tests, model, **fit_kwargs)
    model = point.model
    diam = plate_diameters(tests)
    groups = [np.flatnonzero(np.array([t.diameter for t in tests]) == d) for d in diam]
    d_ref = (float(diam[0]), float(diam[-1]))
    n_shared = 2 if model == "size-independent" else 3
    rng = np.random.default_rng(seed)
    names = tuple(name for name, _ in PARAMETERS[model])
    rows, failed = [], 0
    for _ in range(int(resamples)):
        pick = np.concatenate([rng.choice(g, size=g.size, replace=True) for g in groups])
        sub = [tests[i] for i in pick]
        start = point.theta[:n_shared]
        if point.offset == "fit":
            start = np.concatenate([start, point.offsets[pick]])
        res = fit_model(sub, model, start=start, d_ref=d_ref, **fit_kwargs)
        if not res.success:
            failed += 1
            continue
        rows.append([res.params[name] for name in names])
    if not rows:
        raise RuntimeError(f"no bootstrap fit of model {model!r} converged")
    return Bootstrap(model, names, np.array(rows), point, int(seed), float(confidence), failed)


@dataclass(frozen=True)
class CrossValidation:
    """Leave-one-diameter-out errors.

    Attributes:
        diameters: Held-out diameters [m].
        rms: ``rms[model]`` weighted RMS relative force error per held-out diameter (fractions).
        bias: ``bias[model]`` weighted mean relative error per held-out diameter (fractions;
            > 0: the model over-predicts the force).
    """

    diameters: tuple[float, ...]
    rms: dict[str, tuple[float, ...]]
    bias: dict[str, tuple[float, ...]]

    def mean_rms(self, model: str) -> float:
        return float(np.mean(self.rms[model]))

    @property
    def best(self) -> str:
        """The model with the smallest mean RMS error over held-out diameters."""
        return min(self.rms, key=self.mean_rms)

    def to_dict(self) -> dict[str, Any]:
        return {
            "held_out_diameters_m": list(self.diameters),
            "rms_rel_error": {m: list(v) for m, v in self.rms.items()},
            "mean_rel_error": {m: list(v) for m, v in self.bias.items()},
            "mean_rms_rel_error": {m: self.mean_rms(m) for m in self.rms},
            "best": self.best,
        }


def cross_validate(
    tests: Sequence[PlateTest],
    models: Sequence[str] = MODELS,
    *,
    offset: OffsetMode = "fit",
    offset_bound: float = 0.003,
    plate_length: PlateLength = "radius",
    force_floor: float = 0.05,
    bins: int | None = DEFAULT_BINS,
) -> CrossValidation:
    """Fit each model on all diameters but one and predict the held-out tests.

    The held-out tests' own first-contact offsets are fitted with the soil held fixed (none
    with ``offset="none"``). Needs three or more diameters (two training sizes per fold).

    Raises:
        PlateDataError: fewer than three diameters.
    """
    diam = plate_diameters(tests)
    if diam.size < 3:
        raise PlateDataError(
            f"leave-one-diameter-out cross-validation needs three or more plate diameters, got {diam.size}"
        )
    kw: dict[str, Any] = dict(offset=offset, offset_bound=offset_bound, plate_length=plate_length, bins=bins)
    rms: dict[str, list[float]] = {m: [] for m in models}
    bias: dict[str, list[float]] = {m: [] for m in models}
    for d in diam:
        train = [t for t in tests if t.diameter != d]
        held = [t for t in tests if t.diameter == d]
        for m in models:
            fit = fit_model(train, m, force_floor=force_floor, **kw)
            z0 = fit_offsets(fit, held, offset_bound, force_floor, bins)
            held_fit = ModelFit(
                fit.model,
                fit.params,
                z0,
                tuple(t.name for t in held),
                tuple(t.diameter for t in held),
                fit.offset,
                fit.plate_length,
                fit.rms_rel_error,
                fit.success,
            )
            r, b = relative_errors(held_fit, held, force_floor, bins)
            rms[m].append(r)
            bias[m].append(b)
    return CrossValidation(
        tuple(float(d) for d in diam), {m: tuple(v) for m, v in rms.items()}, {m: tuple(v) for m, v in bias.items()}
    )
