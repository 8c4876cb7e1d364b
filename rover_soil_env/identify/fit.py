"""Weighted least-squares fits of the pressure-sinkage models to plate tests (:func:`fit_model`).

The residual of point ``i`` of test ``j`` is ``sqrt(dz_i / Z_j) (F_model - F_i) / max(|F_i|,
f_floor max_j F)`` (relative force error, every test the same total weight, the sinkage range
weighted uniformly); each test may get its own first-contact offset ``z0_j`` [m]. The fit works in
internal coordinates ``(n, ln P_s, ln P_l)``: the pressures [Pa] at sinkage :data:`Z_REF` under
the smallest and the largest plate. The methods are documented in :mod:`rover_soil_env.identify`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from ..soil import BekkerSoil, SoilParameters
from .models import MODELS, PARAMETERS, PlateLength, model_modulus, model_pressure, plate_b
from .plates import FloatArray, PlateDataError, PlateTest, plate_diameters

__all__ = [
    "DEFAULT_BINS",
    "N_BOUNDS",
    "Z_REF",
    "ModelFit",
    "OffsetMode",
    "fit_model",
    "fit_offsets",
    "relative_errors",
]

OffsetMode = Literal["fit", "none"]

#: Reference sinkage [m] of the internal parametrisation (pressures at z_ref are well scaled).
Z_REF = 0.01
#: Bounds of the exponent ``n`` in the fit (dimensionless).
N_BOUNDS = (0.05, 2.0)
#: Sinkage bins per test in the fit (bin means of sinkage and force); None fits every row.
DEFAULT_BINS = 100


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
    b_s, b_l = (float(x) for x in plate_b(np.array(d_ref), plate_length))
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
    model, diam = _checked_model(tests, model, offset, offset_bound, plate_length)
    if d_ref is None:
        d_ref = (float(diam[0]), float(diam[-1]))
    data = _Data.build(tests, force_floor, bins)
    n_shared = 2 if model == "size-independent" else 3
    diam_idx = np.searchsorted(diam, data.diameters)
    problem = _Problem(model, data, d_ref, plate_length, n_shared, offset, diam, diam_idx, np.zeros(len(tests)))
    if start is None:
        start = _start_vector(tests, model, d_ref, offset)
    lo, hi = _bounds(n_shared, len(tests), offset, offset_bound)
    start = np.clip(np.asarray(start, dtype=float).copy(), lo, hi)
    sol = least_squares(problem.residual, start, jac=problem.jacobian, bounds=(lo, hi), x_scale="jac", method="trf")
    return _model_fit(problem, tests, sol, lo, hi)


def _checked_model(
    tests: Sequence[PlateTest], model: str, offset: OffsetMode, offset_bound: float, plate_length: PlateLength
) -> tuple[str, FloatArray]:
    """The model fitted (``"size-independent"`` with one diameter) and the distinct diameters [m],
    shape (D,); bad arguments raise ``ValueError`` (:class:`PlateDataError` for no tests)."""
    if len(tests) == 0:
        raise PlateDataError("no plate tests given")
    if offset not in ("fit", "none"):
        raise ValueError(f"offset must be 'fit' or 'none', got {offset!r}")
    if not (math.isfinite(offset_bound) and offset_bound > 0.0):
        raise ValueError(f"offset_bound must be > 0 m, got {offset_bound!r}")
    plate_b(1.0, plate_length)
    diam = plate_diameters(tests)
    if diam.size == 1:
        model = "size-independent"
    elif model not in MODELS and model != "size-independent":
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    return model, diam


def _start_vector(tests: Sequence[PlateTest], model: str, d_ref: tuple[float, float], offset: OffsetMode) -> FloatArray:
    """Start of the fit, shape (shared + tests,) or (shared,): ``n`` and ``ln P`` [ln Pa] at the
    reference plates ``d_ref`` [m] from per-test log-log lines, then zero offsets [m] with ``offset="fit"``."""
    n0, lp = _initial_theta(tests, model, d_ref)
    if model == "size-independent":
        x0 = [n0, float(np.mean(list(lp.values())))]
    else:
        # ln P at the reference sizes: log-log line through the per-diameter values
        ds = np.array(sorted(lp))
        vals = np.array([lp[d] for d in ds])
        slope, icpt = np.polyfit(np.log(ds), vals, 1) if ds.size > 1 else (0.0, vals[0])
        x0 = [n0, icpt + slope * math.log(d_ref[0]), icpt + slope * math.log(d_ref[1])]
    return np.array(x0 + ([0.0] * len(tests) if offset == "fit" else []))


def _bounds(n_shared: int, n_tests: int, offset: OffsetMode, offset_bound: float) -> tuple[FloatArray, FloatArray]:
    """Lower and upper bounds of ``x = (theta, z0 per test)``: :data:`N_BOUNDS` on ``n``, none on
    ``ln P``, ``+-offset_bound`` [m] on the offsets (with ``offset="fit"``)."""
    lo = [N_BOUNDS[0]] + [-np.inf] * (n_shared - 1)
    hi = [N_BOUNDS[1]] + [np.inf] * (n_shared - 1)
    if offset == "fit":
        lo += [-offset_bound] * n_tests
        hi += [offset_bound] * n_tests
    return np.array(lo), np.array(hi)


@dataclass(frozen=True)
class _Problem:
    """The least-squares problem of one model on a set of tests, in ``x = (theta, z0 per test)``."""

    model: str
    data: _Data
    d_ref: tuple[float, float]  # reference diameters [m] of the internal coordinates
    plate_length: PlateLength
    n_shared: int  # internal coordinates theta shared by all tests (2 or 3)
    offset: OffsetMode
    diam: FloatArray  # distinct diameters [m], shape (D,)
    diam_idx: NDArray[np.int64]  # index into diam of each test, shape (tests,)
    zeros: FloatArray  # the offsets [m] with offset="none", shape (tests,)

    def params(self, theta: FloatArray) -> dict[str, float]:
        """Physical parameters (:data:`PARAMETERS`) of the internal coordinates ``theta``, shape (n_shared,)."""
        return _theta_to_params(self.model, theta, self.d_ref, self.plate_length)

    def offsets(self, x: FloatArray) -> FloatArray:
        """First-contact offsets [m] of ``x``, shape (tests,)."""
        return x[self.n_shared :] if self.offset == "fit" else self.zeros

    def residual(self, x: FloatArray) -> FloatArray:
        """Weighted residuals (relative force errors), shape (points,); 1e6 where not finite."""
        try:
            params = self.params(x[: self.n_shared])
        except (OverflowError, ZeroDivisionError):
            return np.full(self.data.z.size, 1e6)
        z0 = self.offsets(x)
        with np.errstate(all="ignore"):
            r = self.data.w * (self.data.predict(self.model, params, z0, self.plate_length) - self.data.f)
        return np.where(np.isfinite(r), r, 1e6)

    def modulus_derivatives(self, theta: FloatArray) -> FloatArray:
        """``dM(d)/dtheta`` at the distinct diameters by central differences, shape (n_shared, D)."""
        dmod = np.empty((self.n_shared, self.diam.size))
        for k in range(self.n_shared):
            h = 1e-6 * max(1.0, abs(theta[k]))
            tp, tm = theta.copy(), theta.copy()
            tp[k] += h
            tm[k] -= h
            mp = model_modulus(self.model, self.params(tp), self.diam, self.plate_length)
            mm = model_modulus(self.model, self.params(tm), self.diam, self.plate_length)
            dmod[k] = (mp - mm) / (2.0 * h)
        return dmod

    def jacobian(self, x: FloatArray) -> FloatArray:
        """Jacobian of :meth:`residual`, shape (points, x.size); 0 where not finite."""
        # analytic in the offsets and in z^n; the moduli M(d) differentiated numerically in theta
        data, n_shared, diam_idx = self.data, self.n_shared, self.diam_idx
        theta = x[:n_shared]
        params = self.params(theta)
        mod = model_modulus(self.model, params, self.diam, self.plate_length)
        dmod = self.modulus_derivatives(theta)
        z0 = self.offsets(x)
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
        if self.offset == "fit":
            jac[np.arange(data.z.size), n_shared + data.idx] = -aw * mod[diam_idx][data.idx] * dzn
        return np.where(np.isfinite(jac), jac, 0.0)


def _model_fit(problem: _Problem, tests: Sequence[PlateTest], sol: Any, lo: FloatArray, hi: FloatArray) -> ModelFit:
    """The :class:`ModelFit` of the ``least_squares`` solution ``sol`` within the bounds ``lo``, ``hi``."""
    n_shared = problem.n_shared
    params = problem.params(sol.x[:n_shared])
    z0 = problem.offsets(sol.x)
    rms = float(np.sqrt(np.sum(sol.fun**2) / len(tests)))
    names = (
        ["n"] + [f"ln P{k}" for k in range(n_shared - 1)] + [f"z0[{t.name}]" for t in tests][: len(sol.x) - n_shared]
    )
    tol = 1e-9
    at_bound = tuple(
        nm
        for nm, v, a, b in zip(names, sol.x, lo, hi)
        if (np.isfinite(a) and v - a <= tol * max(1.0, abs(a))) or (np.isfinite(b) and b - v <= tol * max(1.0, abs(b)))
    )
    return ModelFit(
        model=problem.model,
        params=params,
        offsets=np.array(z0, dtype=float),
        test_names=tuple(t.name for t in tests),
        test_diameters=tuple(t.diameter for t in tests),
        offset=problem.offset,
        plate_length=problem.plate_length,
        rms_rel_error=rms,
        success=bool(sol.success),
        at_bound=at_bound,
        theta=np.array(sol.x),
    )


def relative_errors(
    fit: ModelFit, tests: Sequence[PlateTest], force_floor: float, bins: int | None
) -> tuple[float, float]:
    """Weighted RMS and weighted mean relative force error (fractions) of ``fit`` on ``tests``."""
    data = _Data.build(tests, force_floor, bins)
    pred = data.predict(fit.model, fit.params, fit.offsets, fit.plate_length)
    rel = (pred - data.f) / data.scale
    rms = float(np.sqrt(np.sum(data.share * rel**2) / len(tests)))
    mean = float(np.sum(data.share * rel) / len(tests))
    return rms, mean


def fit_offsets(
    fit: ModelFit, tests: Sequence[PlateTest], offset_bound: float, force_floor: float, bins: int | None
) -> FloatArray:
    """First-contact offsets [m] of ``tests``, shape (tests,), fitted one test at a time within
    ``+-offset_bound`` [m] with the soil of ``fit`` held fixed (zeros when ``fit.offset`` is ``"none"``)."""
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
