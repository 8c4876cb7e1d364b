"""Plate-test data: one loading curve per test, read from CSV files and checked row by row.

A plate test is the force ``F`` [N] on a rigid circular plate of diameter ``d`` [m] against its
sinkage ``z`` [m] (:class:`PlateTest`). :func:`read_plate_csv` reads the columns ``sinkage_m``
and ``force_N`` of one CSV, :func:`read_plate_tests` several, and :func:`check_tests` checks a
set of tests for identification. Bad input raises :class:`PlateDataError` naming the file (or
array), the data row and the file line.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..files import FileFormatError, read_text, short

__all__ = [
    "FloatArray",
    "MIN_POINTS",
    "PLATE_CSV_MAX_BYTES",
    "PLATE_DIAMETER_RANGE",
    "PLATE_SINKAGE_MAX",
    "PlateDataError",
    "PlateTest",
    "check_tests",
    "parse_diameter",
    "plate_diameters",
    "read_plate_csv",
    "read_plate_tests",
]

FloatArray = NDArray[np.float64]

#: Fewest rows of a loading curve.
MIN_POINTS = 5
_DIAMETER_RE = re.compile(r"plate_(\d+(?:\.\d+)?)\s*mm", re.IGNORECASE)
#: Plate diameters accepted [m]: bevameter plates are 25-300 mm; a value outside is a unit slip.
PLATE_DIAMETER_RANGE = (0.005, 2.0)
#: Largest sinkage accepted in a plate test [m]: tests stop at a few cm to dm of sinkage.
PLATE_SINKAGE_MAX = 1.0
#: Largest plate-test CSV read [bytes]: a test of 10^5 rows is about 4 MB.
PLATE_CSV_MAX_BYTES = 16 * 2**20


class PlateDataError(ValueError):
    """Bad plate-test input; the message names the file (or array) and the row."""


@dataclass(frozen=True)
class PlateTest:
    """One loading curve of a rigid circular plate.

    Attributes:
        sinkage: Sinkage ``z`` [m], shape (N,), >= 0 and non-decreasing (loading only).
        force: Vertical soil reaction [N], shape (N,), upward positive.
        diameter: Plate diameter ``d`` [m], > 0.
        name: Label (the file name for CSV input).
        diameter_source: Where the diameter came from (``"file name"``, ``"--diameter"``, ...).
    """

    sinkage: FloatArray
    force: FloatArray
    diameter: float
    name: str = "test"
    diameter_source: str = "given"

    def __post_init__(self) -> None:
        z = np.array(self.sinkage, dtype=float).ravel()
        f = np.array(self.force, dtype=float).ravel()
        where = self.name
        if z.size != f.size:
            raise PlateDataError(f"{where}: sinkage and force differ in length ({z.size} vs {f.size})")
        if z.size < MIN_POINTS:
            raise PlateDataError(f"{where}: {z.size} data rows; a loading curve needs at least {MIN_POINTS}")
        _check_curve(where, z, f)
        try:
            d = float(self.diameter)
        except (TypeError, ValueError):
            raise PlateDataError(f"{where}: plate diameter must be a number [m], got {self.diameter!r}") from None
        if not (math.isfinite(d) and d > 0.0):
            raise PlateDataError(f"{where}: plate diameter must be > 0 m, got {d!r} (from {self.diameter_source})")
        lo, hi = PLATE_DIAMETER_RANGE
        if not lo <= d <= hi:
            hint = f"; in mm? {d:g} mm is {d / 1000:g} m" if d > hi and lo <= d / 1000 <= hi else ""
            raise PlateDataError(
                f"{where}: plate diameter {d:g} m (from {self.diameter_source}) is outside [{lo:g}, {hi:g}] m{hint}"
            )
        if float(z.max()) > PLATE_SINKAGE_MAX:
            zmax = float(z.max())
            hint = f"; in mm? {zmax:g} mm is {zmax / 1000:g} m" if zmax / 1000 <= PLATE_SINKAGE_MAX else ""
            raise PlateDataError(
                f"{where}: sinkage_m reaches {zmax:g} m, more than a plate test sinks ({PLATE_SINKAGE_MAX:g} m){hint}"
            )
        z.setflags(write=False)
        f.setflags(write=False)
        object.__setattr__(self, "sinkage", z)
        object.__setattr__(self, "force", f)
        object.__setattr__(self, "diameter", d)

    @property
    def area(self) -> float:
        """Plate area ``pi d^2 / 4`` [m^2]."""
        return math.pi * self.diameter**2 / 4.0


def _check_curve(where: str, z: FloatArray, f: FloatArray, first_line: int | None = None) -> None:
    """Row-level checks; rows are 1-based data rows (and file lines when ``first_line`` is given)."""

    def row(i: int) -> str:
        return f"row {i + 1}" + (f" (line {i + first_line})" if first_line is not None else "")

    for name, values in (("sinkage_m", z), ("force_N", f)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise PlateDataError(f"{where}: {row(int(bad[0]))}: {name} is {float(values[bad[0]])!r} (NaN or infinite)")
    neg = np.flatnonzero(z < 0.0)
    if neg.size:
        i = int(neg[0])
        raise PlateDataError(
            f"{where}: {row(i)}: negative sinkage_m {float(z[i])!r} m (sinkage is measured downward from the surface, >= 0)"
        )
    dec = np.flatnonzero(np.diff(z) < 0.0)
    if dec.size:
        i = int(dec[0]) + 1
        raise PlateDataError(
            f"{where}: {row(i)}: sinkage_m decreases from {float(z[i - 1])!r} to {float(z[i])!r} m; give the loading part only "
            "(sinkage non-decreasing)"
        )
    if not np.max(f) > 0.0:
        raise PlateDataError(f"{where}: no positive force in the curve")
    if not z[-1] > z[0]:
        raise PlateDataError(f"{where}: sinkage does not increase (all rows at {float(z[0])!r} m)")


def parse_diameter(path: str | Path) -> float | None:
    """Plate diameter [m] from a file name like ``plate_60mm_...`` (0.060 m), or None."""
    match = _DIAMETER_RE.search(Path(path).name)
    return float(match.group(1)) / 1000.0 if match else None


def read_plate_csv(path: str | Path, diameter: float | None = None) -> PlateTest:
    """Read one plate test from a CSV with the columns ``sinkage_m`` [m] and ``force_N`` [N].

    Args:
        path: CSV file (header row, then one row per sample; other columns are ignored).
        diameter: Plate diameter [m]; None parses it from the file name (``plate_<D>mm_...``).

    Raises:
        PlateDataError: a missing file, missing columns, unparsable/NaN/negative/decreasing values (naming the
            file, the data row and the file line), no diameter, or a diameter <= 0.
    """
    path = Path(path)
    where = str(path)
    if not path.exists():  # before the diameter: a missing file is the first thing to fix
        raise PlateDataError(f"file not found: {where}")
    if diameter is None:
        diameter = parse_diameter(path)
        if diameter is None:
            raise PlateDataError(
                f"{where}: cannot tell the plate diameter: give --diameter (m) or name the file plate_<D>mm_..."
            )
        source = "file name"
    else:
        source = "--diameter"
    try:
        text = read_text(path, "plate test", max_bytes=PLATE_CSV_MAX_BYTES)
    except FileFormatError as exc:
        raise PlateDataError(str(exc)) from None
    try:
        with io.StringIO(text, newline="") as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            if header is None:
                raise PlateDataError(f"{where}: empty file (expected a header with sinkage_m, force_N)")
            names = [h.strip() for h in header]
            missing = [c for c in ("sinkage_m", "force_N") if c not in names]
            if missing:
                raise PlateDataError(
                    f"{where}: row 0 (line 1, the header): missing column(s) {missing}; found {names}, "
                    "expected sinkage_m [m] and force_N [N]"
                )
            iz, jf = names.index("sinkage_m"), names.index("force_N")
            z_list: list[float] = []
            f_list: list[float] = []
            for k, record in enumerate(reader):
                if not record or all(not cell.strip() for cell in record):
                    continue
                values = []
                for col in (iz, jf):
                    cell = record[col].strip() if col < len(record) else ""
                    try:
                        values.append(float(cell))
                    except ValueError:
                        raise PlateDataError(
                            f"{where}: row {k + 1} (line {k + 2}): {names[col]} is {short(cell, 60)}, not a number"
                        ) from None
                z_list.append(values[0])
                f_list.append(values[1])
    except csv.Error as exc:  # e.g. a field longer than csv.field_size_limit()
        raise PlateDataError(f"{where}: not a readable CSV ({short(str(exc), 120)})") from None
    z, f = np.array(z_list), np.array(f_list)
    if z.size < MIN_POINTS:
        raise PlateDataError(f"{where}: {z.size} data rows; a loading curve needs at least {MIN_POINTS}")
    _check_curve(where, z, f, first_line=2)
    return PlateTest(z, f, diameter, name=path.name, diameter_source=source)


def read_plate_tests(paths: Sequence[str | Path], diameters: Sequence[float] | None = None) -> list[PlateTest]:
    """Read several CSVs; ``diameters`` [m] is None, one value for all, or one per file."""
    if not paths:
        raise PlateDataError("no plate test files given")
    if diameters is None or len(diameters) == 0:
        per_file: list[float | None] = [None] * len(paths)
    elif len(diameters) == 1:
        per_file = [float(diameters[0])] * len(paths)
    elif len(diameters) == len(paths):
        per_file = [float(d) for d in diameters]
    else:
        raise PlateDataError(f"give one --diameter for all files or one per file: {len(diameters)} for {len(paths)}")
    return [read_plate_csv(p, d) for p, d in zip(paths, per_file)]


def check_tests(tests: Sequence[PlateTest]) -> list[str]:
    """Validate a set of tests for identification; returns warnings (for the report).

    Raises:
        PlateDataError: fewer than two tests (the uncertainty over tests cannot be estimated), or
            the same test twice (same diameter, sinkage and force: a file given twice).
    """
    if len(tests) == 0:
        raise PlateDataError("no plate tests given")
    if len(tests) == 1:
        raise PlateDataError(
            f"{tests[0].name}: only one plate test: the uncertainty over tests (and the size dependence) cannot be "
            "estimated; give at least two tests, ideally several per diameter and three or more diameters"
        )
    seen: dict[bytes, str] = {}
    for t in tests:
        key = np.concatenate([t.sinkage, t.force, [t.diameter]]).tobytes()
        if key in seen:
            raise PlateDataError(
                f"{t.name}: the same test as {seen[key]} (same diameter, sinkage and force); each test counts once, "
                "so give every file once (repeats would make the bootstrap intervals falsely narrow)"
            )
        seen[key] = t.name
    warnings: list[str] = []
    diam = plate_diameters(tests)
    if diam.size == 1:
        warnings.append(
            f"all {len(tests)} tests have one plate diameter ({diam[0] * 1000:g} mm): the size dependence is not "
            "identifiable; fitting n and one modulus only (p = k_phi z^n, model 'size-independent'), no "
            "cross-validation"
        )
    elif diam.size == 2:
        warnings.append(
            "two plate diameters: every size model fits them exactly alike; leave-one-diameter-out "
            "cross-validation needs three or more diameters and is skipped"
        )
    for d in diam:
        names = [t.name for t in tests if t.diameter == d]
        if len(names) == 1:
            warnings.append(
                f"only one test ({names[0]}) with diameter {d * 1000:g} mm: the bootstrap cannot resample it, "
                "so its repeatability is not in the intervals"
            )
    return warnings


def plate_diameters(tests: Sequence[PlateTest]) -> FloatArray:
    """The distinct plate diameters [m] of ``tests``, sorted ascending, shape (D,)."""
    return np.unique(np.array([t.diameter for t in tests]))
