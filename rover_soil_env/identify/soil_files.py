"""Soil files: a flat mapping of :class:`~rover_soil_env.soil.SoilParameters` fields as JSON or YAML.

What :meth:`SoilParameters.from_dict`, :func:`~rover_soil_env.soil.load_soil` and the env's
``reset(options={"soil": path})`` read back; YAML is written without PyYAML.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..soil import SoilParameters

__all__ = ["soil_file_values", "write_soil_file"]


def _yaml_scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value)
        mantissa, _, exponent = text.partition("e")
        if "." not in mantissa and mantissa not in ("inf", "-inf", "nan"):
            mantissa += ".0"  # YAML 1.1 (PyYAML) reads 1e-05 as a string, 1.0e-05 as a float
        return mantissa + ("e" + exponent if exponent else "")
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value))


def write_soil_file(values: dict[str, Any], path: str | Path, comment: str = "") -> Path:
    """Write a flat soil mapping as JSON (``.json``) or YAML (``.yml``/``.yaml``, no PyYAML needed).

    ``values`` holds scalars only (what :meth:`SoilParameters.from_dict` or
    :func:`~rover_soil_env.soil.load_soil` reads back). ``comment`` goes into YAML files only.
    """
    path = Path(path)
    if path.suffix.lower() == ".json":
        path.write_text(json.dumps(values, indent=2) + "\n", encoding="utf-8")
    elif path.suffix.lower() in (".yml", ".yaml"):
        lines = [f"# {line}" for line in comment.splitlines()] if comment else []
        lines += [f"{key}: {_yaml_scalar(value)}" for key, value in values.items()]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    else:
        raise ValueError(f"soil file {str(path)!r} must end in .json, .yml or .yaml")
    return path


def soil_file_values(soil: SoilParameters) -> dict[str, Any]:
    """The fields written to a soil file (``phi`` as ``phi_deg``)."""
    values: dict[str, Any] = {}
    for key, value in soil.as_dict().items():
        if key == "phi":
            values["phi_deg"] = float(f"{math.degrees(value):.12g}")  # 30.0, not 29.999999999999996
        else:
            values[key] = value
    return values
