"""Validation of scalar inputs: one clear ``ValueError`` naming the parameter and its range."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["ParameterTypeError", "check_finite", "check_range", "check_real"]


class ParameterTypeError(TypeError, ValueError):
    """A parameter of the wrong type (a ``TypeError`` that ``except ValueError`` also catches)."""


def check_real(name: str, value: Any) -> float:
    """``float(value)`` for a real number (an int, a float or a numpy real scalar or 0-d array).

    Refused with :class:`ParameterTypeError` naming ``name``: bools (``True`` is not a damping ratio), strings
    (``"0.3"`` is not converted silently), complex numbers and anything else ``float`` would
    coerce. ``inf`` and ``nan`` pass (see :func:`check_finite`).
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
        from .files import short

        raise ParameterTypeError(
            f"{name} must be a real number, got {type(value).__name__} {short(value, 80)}{_yaml_hint(value)}"
        )
    return float(value)


def _yaml_hint(value: Any) -> str:
    """A hint for a number that YAML 1.1 (PyYAML) reads as a string: ``1e3`` needs a point, ``1.0e3``."""
    if not isinstance(value, str) or len(value) > 40:
        return ""
    try:
        float(value)
    except ValueError:
        return ""
    return f" (YAML 1.1, which PyYAML reads, takes {value} for a string: write it with a decimal point and a signed exponent, e.g. 1.0e+3)"


def check_finite(name: str, value: Any) -> float:
    """A finite real number (:func:`check_real`), else an error naming ``name``."""
    value = check_real(name, value)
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


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """``value`` if it is one of ``choices``, else ``ValueError`` naming ``name`` and listing them."""
    if not isinstance(value, str) or value not in choices:
        allowed = f"{choices[0]!r} or {choices[1]!r}" if len(choices) == 2 else f"one of {list(choices)}"
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return value
