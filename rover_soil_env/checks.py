"""Validation of scalar inputs: one clear ``ValueError`` naming the parameter and its range."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["check_finite", "check_range"]


def check_finite(name: str, value: Any) -> float:
    """``float(value)`` if it is a finite real number, else ``ValueError`` naming ``name``."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def check_range(
    name: str,
    value: Any,
    low: float,
    high: float,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
) -> float:
    """A finite real number in the interval from ``low`` to ``high``, else ``ValueError`` naming both."""
    value = check_finite(name, value)
    bad_low = value <= low if low_open else value < low
    bad_high = value >= high if high_open else value > high
    if bad_low or bad_high:
        lo = "(" if low_open else "["
        hi = ")" if high_open else "]"
        unit_txt = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be in {lo}{low:g}, {high:g}{hi}{unit_txt}, got {value!r}")
    return value
