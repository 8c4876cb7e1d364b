"""Pressure-sinkage parameters from plate-sinkage tests, with bootstrap uncertainty.

A plate test is a loading curve: force ``F`` [N] on a rigid circular plate of diameter ``d``
[m] against its sinkage ``z`` [m]. Three pressure-sinkage models are fitted jointly over all
tests, ``F = A p(z)`` with the plate area ``A = pi d^2 / 4`` [m^2]:

* ``"bekker"``: ``p = (k_c / b + k_phi) z^n`` (Bekker), ``k_c`` [N/m^(n+1)], ``k_phi`` [N/m^(n+2)];
* ``"reece"``: ``p = (k1 + k2 b) (z / b)^n`` (Reece; the paper's Eq. 1), ``k1`` [Pa], ``k2`` [N/m^3];
* ``"size-power"``: ``p = (k / d^m) z^n`` (Meirion-Griffith and Spenko, J. Terramechanics 48,
  2011, "A modified pressure-sinkage model for small, rigid wheels on deformable terrains"),
  ``k`` [N/m^(n+2-m)], ``m`` dimensionless, ``d`` the plate diameter.

**Which length is b.** Bekker's ``b`` is the smaller dimension of the loaded area; for a
circular plate the usual convention (Bekker's) is its **radius**, ``b = d / 2``. That is the
default (``plate_length="radius"``); ``"diameter"`` is available to compare with data reduced
the other way (it doubles a Bekker ``k_c`` and leaves ``k_phi`` unchanged). The size-power
model is written in the diameter whatever the convention.

**A wheel from a plate fit.** The wheel's ``b`` is its width (Eq. 1). Bekker and Reece fits
convert to :class:`~rover_soil_env.soil.SoilParameters` at that width. The size-power model is
evaluated at the plate that the same convention equates with the wheel: the circular plate whose
``b`` is the wheel width, ``d = 2 b`` with the radius convention (``d = b`` with the diameter
convention); pass ``plate_diameter=`` to :meth:`ModelFit.to_reece` to choose another length
(Meirion-Griffith and Spenko use the wheel diameter for wheels).

**Weights.** Weighted least squares on force (``scipy.optimize.least_squares``). Residual of
point ``i`` of test ``j``: ``sqrt(dz_i / Z_j) (F_model - F_i) / max(|F_i|, f_floor max_j F)``,
with ``dz_i`` the trapezoid share of the point in sinkage and ``Z_j`` the sinkage span of the
test. So the error is *relative* (small and large forces count alike; the floor, default 5 % of
the test's largest force, keeps the near-zero first points from dominating), every test carries
the same total weight whatever its number of rows, and the sinkage range counts uniformly
(densely sampled stretches do not dominate).

**First-contact offset.** By default (``offset="fit"``) each test ``j`` gets its own sinkage
offset ``z0_j``, bounded to ``|z0_j| <= offset_bound`` (default 3 mm), fitted jointly with the
soil: ``z_eff = z - z0_j``, and the force is 0 where ``z_eff <= 0``. The default is to estimate
it because the zero of measured sinkage is uncertain by about a millimetre (soft first contact,
late starts) and a fixed error in the zero biases ``n``. ``offset="none"`` fixes ``z0_j = 0``.

**Uncertainty.** Bootstrap over whole tests (points within a test are not independent),
stratified by diameter (each resample draws, with replacement, as many tests of each diameter as
there are), refitting everything; percentile intervals. With three tests per diameter the
bootstrap has few distinct resamples and tends to make intervals narrow; treat them as a lower
bound of the uncertainty. The band of a fitted curve is the pointwise percentile band of the
bootstrap curves (a confidence band of the mean curve, not the spread of single tests).

**Model choice.** Leave-one-diameter-out cross-validation: fit on all other diameters, predict
the tests of the held-out one (their own offsets are fitted with the soil held fixed: the offset
is a property of a test's zeroing, not of the soil), and report the weighted RMS and the mean of
the relative force error.

**One diameter.** The size dependence is then not identifiable: only ``n`` and one modulus,
``p = k_phi z^n`` (model ``"size-independent"``, Bekker's form with ``k_c = 0``), are fitted.

Units are SI throughout. Only numpy and scipy are needed; matplotlib is imported by
:func:`plot_fits` and :func:`plot_wheel_prediction` only.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from .files import FileFormatError, read_text, short
from .soil import BekkerSoil, SoilParameters

__all__ = [
    "MODELS",
    "PARAMETERS",
    "PlateDataError",
    "PlateTest",
    "parse_diameter",
    "read_plate_csv",
    "read_plate_tests",
    "check_tests",
    "check_wheel_size",
    "ModelFit",
    "Bootstrap",
    "CrossValidation",
    "WheelPrediction",
    "fit_model",
    "bootstrap",
    "cross_validate",
    "predict_wheel",
    "model_modulus",
    "model_pressure",
    "synthetic_plate_tests",
    "write_soil_file",
    "soil_file_values",
    "Identification",
    "identify",
    "write_outputs",
    "report_markdown",
    "plot_fits",
    "plot_wheel_prediction",
]

FloatArray = NDArray[np.float64]
Model = Literal["bekker", "reece", "size-power", "size-independent"]
OffsetMode = Literal["fit", "none"]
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

#: Reference sinkage [m] of the internal parametrisation (pressures at z_ref are well scaled).
Z_REF = 0.01
N_BOUNDS = (0.05, 2.0)
#: Sinkage bins per test in the fit (bin means of sinkage and force); None fits every row.
DEFAULT_BINS = 100
MIN_POINTS = 5
_DIAMETER_RE = re.compile(r"plate_(\d+(?:\.\d+)?)\s*mm", re.IGNORECASE)


#: Plate diameters accepted [m]: bevameter plates are 25-300 mm; a value outside is a unit slip.
PLATE_DIAMETER_RANGE = (0.005, 2.0)
#: Largest sinkage accepted in a plate test [m]: tests stop at a few cm to dm of sinkage.
PLATE_SINKAGE_MAX = 1.0
#: Wheel radius and width accepted by ``--predict-wheel`` [m] (rover wheels are 0.05-1 m; the
#: sinkage grid has radius / 0.5 mm points, so a radius of 1e6 m asked for 15 GB).
WHEEL_SIZE_RANGE = (0.005, 5.0)
#: Largest plate-test CSV read [bytes]: a test of 10^5 rows is about 4 MB.
PLATE_CSV_MAX_BYTES = 16 * 2**20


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


class PlateDataError(ValueError):
    """Bad plate-test input; the message names the file (or array) and the row."""


# --------------------------------------------------------------------------------------
# input
# --------------------------------------------------------------------------------------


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
    diam = _diameters(tests)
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


def _diameters(tests: Sequence[PlateTest]) -> FloatArray:
    return np.unique(np.array([t.diameter for t in tests]))


# --------------------------------------------------------------------------------------
# models
# --------------------------------------------------------------------------------------


def _plate_b(diameter: ArrayLike, plate_length: PlateLength) -> FloatArray:
    d = np.asarray(diameter, dtype=float)
    if plate_length == "radius":
        return d / 2.0
    if plate_length == "diameter":
        return d
    raise ValueError(f"plate_length must be 'radius' or 'diameter', got {plate_length!r}")


def model_modulus(model: str, params: dict[str, float], diameter: ArrayLike, plate_length: PlateLength) -> FloatArray:
    """``M(d)`` [N/m^(n+2)] with ``p = M(d) z^n`` for plates of diameter ``d`` [m] (any shape)."""
    d = np.asarray(diameter, dtype=float)
    b = _plate_b(d, plate_length)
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


def _theta_to_params(
    model: str, theta: FloatArray, d_ref: tuple[float, float], plate_length: PlateLength
) -> dict[str, float]:
    """Internal coordinates ``(n, ln P_s, ln P_l)`` -> physical parameters.

    ``P_s``, ``P_l`` are the pressures [Pa] at sinkage ``Z_REF`` under the smallest and the
    largest plate of the fit; each model is a two-parameter law between sizes through them
    (Bekker linear in 1/b, Reece ``P b^n`` linear in b, size-power linear in log-log).
    """
    n = float(theta[0])
    zn = Z_REF**n
    if model == "size-independent":
        return {"n": n, "k_phi": math.exp(theta[1]) / zn}
    p_s, p_l = math.exp(theta[1]), math.exp(theta[2])
    d_s, d_l = d_ref
    b_s, b_l = (float(x) for x in _plate_b(np.array(d_ref), plate_length))
    if model == "bekker":
        alpha = (p_s - p_l) / (1.0 / b_s - 1.0 / b_l)
        beta = p_s - alpha / b_s
        return {"n": n, "k_c": alpha / zn, "k_phi": beta / zn}
    if model == "reece":
        q_s, q_l = p_s * b_s**n, p_l * b_l**n
        delta = (q_l - q_s) / (b_l - b_s)
        gamma = q_s - delta * b_s
        return {"n": n, "k1": gamma / zn, "k2": delta / zn}
    if model == "size-power":
        m = -(theta[2] - theta[1]) / (math.log(d_l) - math.log(d_s))
        return {"n": n, "k": p_s * d_s**m / zn, "m": float(m)}
    raise ValueError(f"model must be one of {MODELS}, got {model!r}")


@dataclass
class _Data:
    """Concatenated tests: values per point and the test index of each point."""

    z: FloatArray
    f: FloatArray
    share: FloatArray  # sinkage share of each point in its test, sums to 1 per test
    scale: FloatArray  # force scale of the relative error [N]
    idx: NDArray[np.int64]
    diameters: FloatArray  # per test
    areas: FloatArray  # per test

    @classmethod
    def build(cls, tests: Sequence[PlateTest], force_floor: float, bins: int | None = DEFAULT_BINS) -> _Data:
        zs, fs, shares, scales, ids = [], [], [], [], []
        for j, t in enumerate(tests):
            z, f = t.sinkage, t.force
            dz = np.empty_like(z)
            dz[1:-1] = (z[2:] - z[:-2]) / 2.0
            dz[0] = (z[1] - z[0]) / 2.0
            dz[-1] = (z[-1] - z[-2]) / 2.0
            share = dz / (z[-1] - z[0])
            if bins is not None and z.size > bins:
                # equal-width sinkage bins: mean sinkage and force, the bin's sinkage share
                edges = np.linspace(z[0], z[-1], bins + 1)
                k = np.clip(np.searchsorted(edges, z, side="right") - 1, 0, bins - 1)
                count = np.bincount(k, minlength=bins)
                keep = count > 0
                z = (np.bincount(k, weights=z, minlength=bins)[keep]) / count[keep]
                f = (np.bincount(k, weights=f, minlength=bins)[keep]) / count[keep]
                share = np.bincount(k, weights=share, minlength=bins)[keep]
            zs.append(z)
            fs.append(f)
            shares.append(share)
            scales.append(np.maximum(np.abs(f), force_floor * np.max(t.force)))
            ids.append(np.full(z.size, j))
        return cls(
            np.concatenate(zs),
            np.concatenate(fs),
            np.concatenate(shares),
            np.concatenate(scales),
            np.concatenate(ids),
            np.array([t.diameter for t in tests]),
            np.array([t.area for t in tests]),
        )

    @property
    def w(self) -> FloatArray:
        """Residual weights ``sqrt(share) / scale`` [1/N]."""
        return np.sqrt(self.share) / self.scale

    def predict(self, model: str, params: dict[str, float], z0: FloatArray, plate_length: PlateLength) -> FloatArray:
        modulus = model_modulus(model, params, self.diameters, plate_length) * self.areas
        z_eff = np.maximum(self.z - z0[self.idx], 0.0)
        return modulus[self.idx] * z_eff ** params["n"]


# --------------------------------------------------------------------------------------
# fitting
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ModelFit:
    """A fitted pressure-sinkage model.

    Attributes:
        model: ``"bekker"``, ``"reece"``, ``"size-power"`` or ``"size-independent"``.
        params: Physical parameters (names and units in :data:`PARAMETERS`).
        offsets: Fitted first-contact offset ``z0_j`` [m] per test, shape (tests,) (zeros with
            ``offset="none"``).
        test_names: Test labels, in the order of ``offsets``.
        test_diameters: Plate diameters [m] of the tests.
        offset: ``"fit"`` or ``"none"``.
        plate_length: Which plate length is ``b`` (``"radius"``, the default, or ``"diameter"``).
        rms_rel_error: Weighted RMS relative force error of the fit (fraction).
        success: Whether ``least_squares`` reported convergence.
        at_bound: Parameter names that ended on a bound (``n`` limits or an offset bound).
    """

    model: str
    params: dict[str, float]
    offsets: FloatArray
    test_names: tuple[str, ...]
    test_diameters: tuple[float, ...]
    offset: OffsetMode
    plate_length: PlateLength
    rms_rel_error: float
    success: bool
    at_bound: tuple[str, ...] = ()
    theta: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)

    def pressure(self, diameter: float, sinkage: ArrayLike) -> FloatArray:
        """Pressure [Pa] under a plate of diameter ``diameter`` [m] at ``sinkage`` [m]."""
        return model_pressure(self.model, self.params, diameter, sinkage, self.plate_length)

    def force(self, diameter: float, sinkage: ArrayLike) -> FloatArray:
        """Force [N] on a plate of diameter ``diameter`` [m] at (offset-corrected) ``sinkage`` [m]."""
        return self.pressure(diameter, sinkage) * math.pi * diameter**2 / 4.0

    def wheel_plate_diameter(self, width: float) -> float:
        """Diameter [m] of the plate equated with a wheel of width ``width`` [m] (``2 b`` or ``b``)."""
        return 2.0 * width if self.plate_length == "radius" else width

    def to_bekker(self, width: float, plate_diameter: float | None = None, **fields: Any) -> BekkerSoil:
        """The Bekker-form soil; size-power and size-independent fits as ``k_c = 0`` at the wheel's plate.

        ``fields`` sets ``c`` [Pa], ``phi_deg`` [deg], ``K`` [m], ``name``, ``source`` (not
        identified by plate tests; defaults c = 0, phi = 30 deg, K = 0.01 m).
        """
        n = self.params["n"]
        if self.model == "bekker":
            k_c, k_phi = self.params["k_c"], self.params["k_phi"]
        elif self.model == "reece":
            # exact at this width only: (k1 + k2 b)(z/b)^n = (k_c/b + k_phi) z^n
            scale = width ** (1.0 - n)
            k_c, k_phi = self.params["k1"] * scale, self.params["k2"] * scale
        else:
            d = self.wheel_plate_diameter(width) if plate_diameter is None else float(plate_diameter)
            k_c, k_phi = 0.0, float(model_modulus(self.model, self.params, d, self.plate_length))
        return BekkerSoil(
            n=n,
            k_c=k_c,
            k_phi=k_phi,
            c=float(fields.get("c", 0.0)),
            phi_deg=float(fields.get("phi_deg", 30.0)),
            K=float(fields.get("K", 0.01)),
            name=str(fields.get("name", f"identified_{self.model}")),
            source=str(fields.get("source", "")),
        )

    def to_reece(self, width: float, plate_diameter: float | None = None, **fields: Any) -> SoilParameters:
        """:class:`SoilParameters` for a wheel of width ``width`` [m] (Eq. 1 form).

        Bekker fits convert with :func:`~rover_soil_env.soil.from_bekker` at ``width``; Reece fits
        are width-independent and used as fitted; size-power fits are evaluated at the plate of
        diameter :meth:`wheel_plate_diameter` (or ``plate_diameter``) and stored with ``k1 = 0``,
        so they are exact at this width only. ``c``, ``phi_deg``, ``K``, ``name`` as in :meth:`to_bekker`.

        Raises:
            ValueError: the modulus is not positive at this width.
        """
        extra = {k: fields[k] for k in ("c1", "c2") if k in fields}
        if self.model == "reece":
            k1, k2 = self.params["k1"], self.params["k2"]
            soil = SoilParameters(
                n=self.params["n"],
                k1=k1,
                k2=k2,
                c=float(fields.get("c", 0.0)),
                phi=math.radians(float(fields.get("phi_deg", 30.0))),
                K=float(fields.get("K", 0.01)),
                name=str(fields.get("name", f"identified_{self.model}")),
                **extra,
            )
            soil.check_width(width)
            return soil
        return self.to_bekker(width, plate_diameter, **fields).to_reece(width, **extra)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "model": self.model,
            "params": dict(self.params),
            "units": dict(PARAMETERS[self.model]),
            "offsets_m": {name: float(z0) for name, z0 in zip(self.test_names, self.offsets)},
            "offset": self.offset,
            "plate_length_b": self.plate_length,
            "rms_rel_error": self.rms_rel_error,
            "success": self.success,
            "at_bound": list(self.at_bound),
        }


def _initial_theta(
    tests: Sequence[PlateTest], model: str, d_ref: tuple[float, float]
) -> tuple[float, dict[float, float]]:
    """Per-test log-log line over the upper part of each curve: n and ln P(z_ref) per diameter."""
    ns: list[float] = []
    lps: dict[float, list[float]] = {}
    for t in tests:
        keep = (t.force > 0.2 * t.force.max()) & (t.sinkage > 0.0)
        if np.count_nonzero(keep) < 3:
            keep = (t.force > 0.0) & (t.sinkage > 0.0)
        slope, icpt = np.polyfit(np.log(t.sinkage[keep] / Z_REF), np.log(t.force[keep] / t.area), 1)
        ns.append(slope)
        lps.setdefault(t.diameter, []).append(icpt)
    n0 = float(np.clip(np.median(ns), 0.3, 1.8))
    return n0, {d: float(np.median(v)) for d, v in lps.items()}


def fit_model(
    tests: Sequence[PlateTest],
    model: str = "bekker",
    *,
    offset: OffsetMode = "fit",
    offset_bound: float = 0.003,
    plate_length: PlateLength = "radius",
    force_floor: float = 0.05,
    bins: int | None = DEFAULT_BINS,
    start: FloatArray | None = None,
    d_ref: tuple[float, float] | None = None,
) -> ModelFit:
    """Fit one model jointly over ``tests`` by weighted nonlinear least squares on force.

    Args:
        tests: Plate tests (two or more diameters for the size models; with one diameter the
            model becomes ``"size-independent"``).
        model: ``"bekker"``, ``"reece"``, ``"size-power"`` or ``"size-independent"``.
        offset: ``"fit"`` (a sinkage offset per test, ``|z0| <= offset_bound``) or ``"none"``.
        offset_bound: Largest offset magnitude [m].
        plate_length: ``"radius"`` (Bekker's convention for circular plates) or ``"diameter"``.
        force_floor: Relative-error floor as a fraction of each test's largest force.
        bins: Each test is reduced to this many equal-width sinkage bins (means of sinkage and
            force; the fit is about ten times faster and the parameters move by well under
            their intervals); None fits every row.
        start: Optional internal start vector (from a previous fit of the same tests).
        d_ref: Reference diameters (smallest, largest) of the internal coordinates.

    Returns:
        The :class:`ModelFit`.
    """
    if len(tests) == 0:
        raise PlateDataError("no plate tests given")
    if offset not in ("fit", "none"):
        raise ValueError(f"offset must be 'fit' or 'none', got {offset!r}")
    if not (math.isfinite(offset_bound) and offset_bound > 0.0):
        raise ValueError(f"offset_bound must be > 0 m, got {offset_bound!r}")
    _plate_b(1.0, plate_length)
    diam = _diameters(tests)
    if diam.size == 1:
        model = "size-independent"
    elif model not in MODELS and model != "size-independent":
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    if d_ref is None:
        d_ref = (float(diam[0]), float(diam[-1]))
    n_shared = 2 if model == "size-independent" else 3
    data = _Data.build(tests, force_floor, bins)
    n_tests = len(tests)
    if start is None:
        n0, lp = _initial_theta(tests, model, d_ref)
        if model == "size-independent":
            x0 = [n0, float(np.mean(list(lp.values())))]
        else:
            # ln P at the reference sizes: log-log line through the per-diameter values
            ds = np.array(sorted(lp))
            vals = np.array([lp[d] for d in ds])
            slope, icpt = np.polyfit(np.log(ds), vals, 1) if ds.size > 1 else (0.0, vals[0])
            x0 = [n0, icpt + slope * math.log(d_ref[0]), icpt + slope * math.log(d_ref[1])]
        start = np.array(x0 + ([0.0] * n_tests if offset == "fit" else []))
    start = np.asarray(start, dtype=float).copy()
    lo = [N_BOUNDS[0]] + [-np.inf] * (n_shared - 1)
    hi = [N_BOUNDS[1]] + [np.inf] * (n_shared - 1)
    if offset == "fit":
        lo += [-offset_bound] * n_tests
        hi += [offset_bound] * n_tests
    lo_a, hi_a = np.array(lo), np.array(hi)
    start = np.clip(start, lo_a, hi_a)
    zeros = np.zeros(n_tests)

    def residual(x: FloatArray) -> FloatArray:
        try:
            params = _theta_to_params(model, x[:n_shared], d_ref, plate_length)
        except (OverflowError, ZeroDivisionError):
            return np.full(data.z.size, 1e6)
        z0 = x[n_shared:] if offset == "fit" else zeros
        with np.errstate(all="ignore"):
            r = data.w * (data.predict(model, params, z0, plate_length) - data.f)
        return np.where(np.isfinite(r), r, 1e6)

    diam_idx = np.searchsorted(diam, data.diameters)

    def jacobian(x: FloatArray) -> FloatArray:
        # analytic in the offsets and in z^n; the moduli M(d) differentiated numerically in theta
        theta = x[:n_shared]
        params = _theta_to_params(model, theta, d_ref, plate_length)
        mod = model_modulus(model, params, diam, plate_length)
        dmod = np.empty((n_shared, diam.size))
        for k in range(n_shared):
            h = 1e-6 * max(1.0, abs(theta[k]))
            tp, tm = theta.copy(), theta.copy()
            tp[k] += h
            tm[k] -= h
            mp = model_modulus(model, _theta_to_params(model, tp, d_ref, plate_length), diam, plate_length)
            mm = model_modulus(model, _theta_to_params(model, tm, d_ref, plate_length), diam, plate_length)
            dmod[k] = (mp - mm) / (2.0 * h)
        z0 = x[n_shared:] if offset == "fit" else zeros
        z_eff = np.maximum(data.z - z0[data.idx], 0.0)
        pos = z_eff > 0.0
        n = params["n"]
        with np.errstate(all="ignore"):
            zn = np.where(pos, z_eff**n, 0.0)
            log_z = np.where(pos, np.log(np.where(pos, z_eff, 1.0)), 0.0)
            dzn = np.where(pos, n * z_eff ** (n - 1.0), 0.0)
        aw = data.w * data.areas[data.idx]
        jac = np.zeros((data.z.size, x.size))
        for k in range(n_shared):
            jac[:, k] = aw * zn * dmod[k][diam_idx][data.idx]
        jac[:, 0] += aw * mod[diam_idx][data.idx] * zn * log_z
        if offset == "fit":
            jac[np.arange(data.z.size), n_shared + data.idx] = -aw * mod[diam_idx][data.idx] * dzn
        return np.where(np.isfinite(jac), jac, 0.0)

    sol = least_squares(residual, start, jac=jacobian, bounds=(lo_a, hi_a), x_scale="jac", method="trf")
    params = _theta_to_params(model, sol.x[:n_shared], d_ref, plate_length)
    z0 = sol.x[n_shared:] if offset == "fit" else zeros
    rms = float(np.sqrt(np.sum(sol.fun**2) / n_tests))
    names = (
        ["n"] + [f"ln P{k}" for k in range(n_shared - 1)] + [f"z0[{t.name}]" for t in tests][: len(sol.x) - n_shared]
    )
    tol = 1e-9
    at_bound = tuple(
        nm
        for nm, v, a, b in zip(names, sol.x, lo_a, hi_a)
        if (np.isfinite(a) and v - a <= tol * max(1.0, abs(a))) or (np.isfinite(b) and b - v <= tol * max(1.0, abs(b)))
    )
    return ModelFit(
        model=model,
        params=params,
        offsets=np.array(z0, dtype=float),
        test_names=tuple(t.name for t in tests),
        test_diameters=tuple(t.diameter for t in tests),
        offset=offset,
        plate_length=plate_length,
        rms_rel_error=rms,
        success=bool(sol.success),
        at_bound=at_bound,
        theta=np.array(sol.x),
    )


def _rel_errors(fit: ModelFit, tests: Sequence[PlateTest], force_floor: float, bins: int | None) -> tuple[float, float]:
    """Weighted RMS and weighted mean relative force error (fractions) of ``fit`` on ``tests``."""
    data = _Data.build(tests, force_floor, bins)
    pred = data.predict(fit.model, fit.params, fit.offsets, fit.plate_length)
    rel = (pred - data.f) / data.scale
    rms = float(np.sqrt(np.sum(data.share * rel**2) / len(tests)))
    mean = float(np.sum(data.share * rel) / len(tests))
    return rms, mean


def _fit_offsets_only(
    fit: ModelFit, tests: Sequence[PlateTest], offset_bound: float, force_floor: float, bins: int | None
) -> FloatArray:
    """First-contact offsets of ``tests`` with the soil of ``fit`` held fixed."""
    out = np.zeros(len(tests))
    if fit.offset != "fit":
        return out
    for j, t in enumerate(tests):
        data = _Data.build([t], force_floor, bins)

        def residual(x: FloatArray, data: _Data = data) -> FloatArray:
            return data.w * (data.predict(fit.model, fit.params, x, fit.plate_length) - data.f)

        sol = least_squares(residual, np.zeros(1), bounds=([-offset_bound], [offset_bound]))
        out[j] = sol.x[0]
    return out


# --------------------------------------------------------------------------------------
# bootstrap
# --------------------------------------------------------------------------------------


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
    diam = _diameters(tests)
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


# --------------------------------------------------------------------------------------
# cross-validation
# --------------------------------------------------------------------------------------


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
    diam = _diameters(tests)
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
            z0 = _fit_offsets_only(fit, held, offset_bound, force_floor, bins)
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
            r, b = _rel_errors(held_fit, held, force_floor, bins)
            rms[m].append(r)
            bias[m].append(b)
    return CrossValidation(
        tuple(float(d) for d in diam), {m: tuple(v) for m, v in rms.items()}, {m: tuple(v) for m, v in bias.items()}
    )


# --------------------------------------------------------------------------------------
# wheel prediction
# --------------------------------------------------------------------------------------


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
    from .terramechanics import clamped_wheel_force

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


# --------------------------------------------------------------------------------------
# synthetic data (tests, examples)
# --------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------
# soil files
# --------------------------------------------------------------------------------------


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
    import json

    return json.dumps(str(value))


def write_soil_file(values: dict[str, Any], path: str | Path, comment: str = "") -> Path:
    """Write a flat soil mapping as JSON (``.json``) or YAML (``.yml``/``.yaml``, no PyYAML needed).

    ``values`` holds scalars only (what :meth:`SoilParameters.from_dict` or
    :func:`~rover_soil_env.soil.load_soil` reads back). ``comment`` goes into YAML files only.
    """
    import json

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


# --------------------------------------------------------------------------------------
# the whole identification: fits, bootstrap, cross-validation, wheel, outputs
# --------------------------------------------------------------------------------------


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
    single = _diameters(tests).size == 1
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
    if _diameters(tests).size >= 3:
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


def _fmt(value: float) -> str:
    return f"{value:.4g}"


def write_outputs(
    result: Identification,
    out: str | Path,
    *,
    width: float,
    name: str = "identified",
    source: str = "",
    command: str = "",
    predict_at: Sequence[float] = (0.01, 0.02, 0.03, 0.04),
    plots: bool = True,
) -> dict[str, Path]:
    """Write the fit (``fit.json``), soil files, ``report.md``, plots and the wheel curve into ``out``.

    Soil files (``soil_<model>.json``/``.yml``, and ``soil.json``/``soil.yml`` for the model with
    the smallest cross-diameter error) hold :class:`SoilParameters` fields at the wheel width
    ``width`` [m]; :meth:`SoilParameters.from_dict`, :func:`~rover_soil_env.soil.load_soil` and
    the env's ``reset(options={"soil": path})`` read them. ``c``, ``phi`` and ``K`` are not
    identified by plate tests and keep the defaults (0 Pa, 30 deg, 0.01 m).
    """
    import json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    best = result.best
    soils: dict[str, SoilParameters] = {}
    for m, boot in result.fits.items():
        label = f"{name}_{m}" if len(result.fits) > 1 else name
        try:
            soils[m] = boot.point.to_reece(width, name=label)
        except ValueError as exc:
            result.warnings.append(f"{m}: no soil file at width {width:g} m: {exc}")
            continue
        comment = (
            f"{m} fit of {len(result.tests)} plate tests, Reece form at wheel width {width:g} m"
            + (f"\nsource: {source}" if source else "")
            + (f"\ncommand: {command}" if command else "")
            + "\nc, phi, K: defaults (not identified by plate tests)"
        )
        for ext in ("json", "yml"):
            written[f"soil_{m}.{ext}"] = write_soil_file(soil_file_values(soils[m]), out / f"soil_{m}.{ext}", comment)
    if best in soils:
        for ext in ("json", "yml"):
            written[f"soil.{ext}"] = write_soil_file(
                soil_file_values(soils[best]), out / f"soil.{ext}", f"model: {best} (smallest cross-diameter error)"
            )
    summary: dict[str, Any] = {
        "tests": [
            {
                "name": t.name,
                "diameter_m": t.diameter,
                "diameter_from": t.diameter_source,
                "rows": int(t.sinkage.size),
                "max_sinkage_m": float(t.sinkage[-1]),
                "max_force_N": float(t.force.max()),
            }
            for t in result.tests
        ],
        "settings": result.settings,
        "warnings": result.warnings,
        "models": {},
        "cross_validation": result.cv.to_dict() if result.cv else None,
        "soil_file_model": best if best in soils else None,
        "soil_width_m": width,
        "source": source,
        "command": command,
    }
    for m, boot in result.fits.items():
        entry = boot.point.to_dict()
        entry["bootstrap"] = boot.to_dict()
        if m in soils:
            entry["soil_at_width"] = soils[m].as_dict()
            entry["bekker_at_width"] = {
                k: v for k, v in boot.point.to_bekker(width).__dict__.items() if k in ("n", "k_c", "k_phi")
            }
        if m in result.wheel:
            w = result.wheel[m]
            entry["wheel"] = {
                "radius_m": w.radius,
                "width_m": w.width,
                "invalid_resamples": w.invalid,
                "at": {
                    f"{z:g}": [float(np.interp(z, w.sinkage, c)) for c in (w.force, w.lo, w.hi)]
                    for z in predict_at
                    if z <= w.radius
                },
            }
        summary["models"][m] = entry
    written["fit.json"] = out / "fit.json"
    written["fit.json"].write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    if result.wheel:
        path = out / "wheel_prediction.csv"
        models = list(result.wheel)
        z = result.wheel[models[0]].sinkage
        with path.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(["sinkage_m"] + [f"{m}_{c}" for m in models for c in ("force_N", "lo_N", "hi_N")])
            for i, zi in enumerate(z):
                row = [f"{zi:.6g}"]
                for m in models:
                    w = result.wheel[m]
                    row += [f"{w.force[i]:.6g}", f"{w.lo[i]:.6g}", f"{w.hi[i]:.6g}"]
                writer.writerow(row)
        written["wheel_prediction.csv"] = path
    if plots:
        written["fits.png"] = plot_fits(result, out / "fits.png")
        if result.wheel:
            written["wheel_prediction.png"] = plot_wheel_prediction(result, out / "wheel_prediction.png")
    written["report.md"] = out / "report.md"
    written["report.md"].write_text(report_markdown(result, soils, width, predict_at, command, source, written))
    return written


def report_markdown(
    result: Identification,
    soils: dict[str, SoilParameters],
    width: float,
    predict_at: Sequence[float],
    command: str = "",
    source: str = "",
    written: dict[str, Path] | None = None,
) -> str:
    """The fit report in Markdown."""
    s = result.settings
    pct = int(round(100 * s["confidence"]))
    lines = ["# Pressure-sinkage identification from plate tests", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    if source:
        lines += [f"Data: {source}", ""]
    lines += [
        "## Tests",
        "",
        "| test | diameter [mm] | diameter from | rows | max sinkage [mm] | max force [N] |"
        + "".join(f" z0 {m} [mm] |" for m in result.fits),
        "|---|---|---|---|---|---|" + "---|" * len(result.fits),
    ]
    for j, t in enumerate(result.tests):
        lines.append(
            f"| {t.name} | {t.diameter * 1000:g} | {t.diameter_source} | {t.sinkage.size} | "
            f"{t.sinkage[-1] * 1000:.1f} | {t.force.max():.1f} |"
            + "".join(f" {b.point.offsets[j] * 1000:+.2f} |" for b in result.fits.values())
        )
    offset_txt = (
        f"estimated per test (z_eff = z - z0, |z0| <= {s['offset_bound_m'] * 1000:g} mm, force 0 for z_eff <= 0)"
        if s["offset"] == "fit"
        else "not estimated (z0 = 0, the recorded zero)"
    )
    lines += [
        "",
        "## Method",
        "",
        f"* Plate length b of a circular plate: its **{s['plate_length_b']}** (Bekker's convention is the radius); "
        "the size-power model uses the diameter d.",
        f"* First-contact offset: {offset_txt}.",
        f"* Weighted least squares on force: relative error with a floor of {s['force_floor']:.0%} of each test's "
        "largest force, every test the same total weight, sinkage range weighted uniformly "
        f"({s['bins_per_test']} sinkage bins per test).",
        f"* Uncertainty: {s['bootstrap_resamples']} bootstrap resamples of whole tests, stratified by diameter "
        f"(seed {s['seed']}), {pct} % percentile intervals. With few tests per diameter these intervals are "
        "optimistic; the band is that of the mean curve, not the spread of single tests.",
        "",
    ]
    if result.warnings:
        lines += ["## Warnings", ""] + [f"* {w}" for w in result.warnings] + [""]
    lines += ["## Fitted parameters", ""]
    lines += [f"| model | parameter | unit | estimate | {pct} % CI |", "|---|---|---|---|---|"]
    for m, boot in result.fits.items():
        for pname, unit in PARAMETERS[m]:
            lo, hi = boot.interval(pname)
            lines.append(f"| {m} | {pname} | {unit} | {_fmt(boot.point.params[pname])} | [{_fmt(lo)}, {_fmt(hi)}] |")
    lines += ["", "| model | weighted RMS relative error (all tests) | soil at b = " + f"{width:g} m (Reece form) |"]
    lines += ["|---|---|---|"]
    for m, boot in result.fits.items():
        soil = soils.get(m)
        soil_txt = (
            f"n = {soil.n:.4g}, k1 = {soil.k1:.4g} Pa, k2 = {soil.k2:.4g} N/m^3, modulus {soil.modulus(width):.4g} Pa"
            if soil
            else "none (modulus not positive)"
        )
        lines.append(f"| {m} | {boot.point.rms_rel_error:.1%} | {soil_txt} |")
    lines.append("")
    if result.cv is not None:
        cv = result.cv
        head = "".join(f" {d * 1000:g} mm held out |" for d in cv.diameters)
        lines += [
            "## Cross-validation (leave one diameter out)",
            "",
            "Fit on the other diameters, predict the held-out tests"
            + (" (only their own offsets fitted). " if s["offset"] == "fit" else " (offsets 0). ")
            + "Weighted RMS relative force error, with the weighted mean error (bias; > 0 over-predicts) in brackets.",
            "",
            "| model |" + head + " mean RMS |",
            "|---|" + "---|" * (len(cv.diameters) + 1),
        ]
        for m in cv.rms:
            cells = "".join(f" {r:.1%} ({b:+.1%}) |" for r, b in zip(cv.rms[m], cv.bias[m]))
            lines.append(f"| {m} |{cells} {cv.mean_rms(m):.1%} |")
        lines += ["", f"Smallest cross-diameter error: **{cv.best}** (used for `soil.yml`).", ""]
    else:
        lines += ["## Cross-validation", "", "Not possible: fewer than three plate diameters.", ""]
    if result.wheel:
        any_w = next(iter(result.wheel.values()))
        zs = [z for z in predict_at if z <= any_w.radius]
        lines += [
            f"## Predicted clamped wheel, radius {any_w.radius:g} m, width {any_w.width:g} m",
            "",
            "Eq. (17) clamped-wheel law (60-term series) with the soil converted at the wheel width; "
            f"{pct} % bootstrap band. Size-power: plate of diameter "
            f"{2 * any_w.width if s['plate_length_b'] == 'radius' else any_w.width:g} m "
            "(the circular plate whose b is the wheel width).",
            "",
            "| model |" + "".join(f" F at {z * 1000:g} mm [N] |" for z in zs),
            "|---|" + "---|" * len(zs),
        ]
        for m, w in result.wheel.items():
            cells = "".join(
                f" {np.interp(z, w.sinkage, w.force):.1f} [{np.interp(z, w.sinkage, w.lo):.1f}, "
                f"{np.interp(z, w.sinkage, w.hi):.1f}] |"
                for z in zs
            )
            lines.append(f"| {m} |{cells}")
        lines.append("")
    if written:
        lines += ["## Files", ""] + [f"* `{k}`" for k in written if k != "report.md"] + [""]
        if "fits.png" in written:
            lines += ["![fits](fits.png)", ""]
        if "wheel_prediction.png" in written:
            lines += ["![wheel](wheel_prediction.png)", ""]
    return "\n".join(lines)


#: Font size [pt] of the legends of :func:`plot_fits` and :func:`plot_wheel_prediction`.
LEGEND_FONTSIZE = 9


def plot_fits(result: Identification, path: str | Path) -> Path:
    """Measured curves (shifted by their fitted offsets), fits and bands: rows models, columns diameters.

    One legend per column (top row; the tests of a column are the same in every row), at
    :data:`LEGEND_FONTSIZE`; a test is labelled by what its name adds to the names of the column
    (``plate_60mm_force-displacement_1`` -> ``test 1``), the full names are in ``report.md``.
    """
    import os

    from .extras import pyplot

    plt = pyplot()

    diam = _diameters(result.tests)
    models = list(result.fits)
    fig, axes = plt.subplots(
        len(models), diam.size, figsize=(3.6 * diam.size, 2.8 * len(models)), squeeze=False, sharex="col"
    )
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    labels: dict[int, str] = {}
    for d in diam:
        idx = [j for j, t in enumerate(result.tests) if t.diameter == d]
        stems = [result.tests[j].name.removesuffix(".csv") for j in idx]
        prefix = os.path.commonprefix(stems) if len(stems) > 1 else ""
        for j, stem in zip(idx, stems):
            labels[j] = f"test {stem[len(prefix) :]}" if prefix and stem[len(prefix) :] else stem
    for i, m in enumerate(models):
        boot = result.fits[m]
        for k, d in enumerate(diam):
            ax = axes[i][k]
            z_top = 0.0
            for j, t in enumerate(result.tests):
                if t.diameter != d:
                    continue
                step = max(1, t.sinkage.size // 300)
                ax.plot(
                    (t.sinkage[::step] - boot.point.offsets[j]) * 1000,
                    t.force[::step],
                    ".",
                    ms=1.5,
                    color=colors[j % len(colors)],
                    label=labels[j],
                )
                z_top = max(z_top, t.sinkage[-1] - boot.point.offsets[j])
            z = np.linspace(0.0, z_top, 120)
            lo, hi = boot.force_band(d, z)
            ax.fill_between(z * 1000, lo, hi, color="k", alpha=0.2, lw=0, label=f"{int(100 * boot.confidence)} % band")
            ax.plot(z * 1000, boot.point.force(d, z), "k-", lw=1.2, label="fit")
            ax.set_title(f"{m}, d = {d * 1000:g} mm", fontsize=10)
            if i == len(models) - 1:
                ax.set_xlabel("sinkage - fitted offset [mm]")
            if k == 0:
                ax.set_ylabel("force [N]")
            if i == 0:
                ax.legend(fontsize=LEGEND_FONTSIZE, loc="upper left", markerscale=4, framealpha=0.9)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_wheel_prediction(result: Identification, path: str | Path) -> Path:
    """Predicted clamped-wheel force-sinkage curves with their bands, one line per model."""
    from .extras import pyplot

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(5.0, 3.6))
    for m, w in result.wheel.items():
        (line,) = ax.plot(w.sinkage * 1000, w.force, label=m)
        ax.fill_between(w.sinkage * 1000, w.lo, w.hi, color=line.get_color(), alpha=0.2, lw=0)
    any_w = next(iter(result.wheel.values()))
    ax.set_title(f"clamped wheel r = {any_w.radius:g} m, b = {any_w.width:g} m (Eq. 17)", fontsize=9)
    ax.set_xlabel("sinkage [mm]")
    ax.set_ylabel("vertical force [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=LEGEND_FONTSIZE)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
