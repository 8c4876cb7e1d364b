"""Plate tests generated from a known model (for tests and examples)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .models import PlateLength, model_pressure
from .plates import PlateTest

__all__ = ["synthetic_plate_tests"]


def synthetic_plate_tests(
    model: str,
    params: dict[str, float],
    diameters: Sequence[float],
    *,
    repeats: int = 3,
    z_max: float = 0.03,
    points: int = 200,
    noise: float = 0.02,
    test_spread: float = 0.0,
    offsets: Sequence[float] | None = None,
    plate_length: PlateLength = "radius",
    seed: int = 0,
) -> list[PlateTest]:
    """Plate tests generated from a known model.

    Each test: sinkage uniform on [0, z_max] [m] (``points`` rows), force = model force at the
    true sinkage ``z - z0`` times a per-test factor ``exp(N(0, test_spread))`` (repeatability)
    times pointwise ``1 + N(0, noise)``. ``offsets`` [m] gives ``z0`` per test (order: diameter,
    then repeat), zeros when None.
    """
    rng = np.random.default_rng(seed)
    tests = []
    k = 0
    for d in diameters:
        for r in range(repeats):
            z = np.linspace(0.0, z_max, points)
            z0 = 0.0 if offsets is None else float(offsets[k])
            area = math.pi * d**2 / 4.0
            level = math.exp(rng.normal(0.0, test_spread)) if test_spread > 0 else 1.0
            f = model_pressure(model, params, d, z - z0, plate_length) * area * level
            f = f * (1.0 + rng.normal(0.0, noise, size=z.size))
            tests.append(PlateTest(z, f, d, name=f"synthetic_{d * 1000:g}mm_{r + 1}", diameter_source="synthetic"))
            k += 1
    return tests
