"""The outputs of ``rover-soil identify``: ``fit.json``, soil files, ``report.md``, the wheel curve
(``wheel_prediction.csv``) and the figures (:func:`write_outputs`, :func:`report_markdown`)."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..soil import SoilParameters
from .models import PARAMETERS
from .pipeline import Identification
from .plots import plot_fits, plot_wheel_prediction
from .soil_files import soil_file_values, write_soil_file
from .uncertainty import Bootstrap, CrossValidation

__all__ = ["report_markdown", "write_outputs"]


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
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    soils, written = _write_soil_files(result, out, width, name, source, command)
    summary = _summary(result, soils, width, source, command, predict_at)
    written["fit.json"] = out / "fit.json"
    written["fit.json"].write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    if result.wheel:
        written["wheel_prediction.csv"] = _write_wheel_csv(result, out / "wheel_prediction.csv")
    if plots:
        written["fits.png"] = plot_fits(result, out / "fits.png")
        if result.wheel:
            written["wheel_prediction.png"] = plot_wheel_prediction(result, out / "wheel_prediction.png")
    written["report.md"] = out / "report.md"
    written["report.md"].write_text(report_markdown(result, soils, width, predict_at, command, source, written))
    return written


def _write_soil_files(
    result: Identification, out: Path, width: float, name: str, source: str, command: str
) -> tuple[dict[str, SoilParameters], dict[str, Path]]:
    """The soil of each model at the wheel width ``width`` [m] and the soil files written.

    A model whose modulus is not positive at ``width`` gets no soil (a warning in ``result``)."""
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
    return soils, written


def _summary(
    result: Identification,
    soils: dict[str, SoilParameters],
    width: float,
    source: str,
    command: str,
    predict_at: Sequence[float],
) -> dict[str, Any]:
    """The content of ``fit.json``: tests, settings, warnings, each model, the cross-validation."""
    best = result.best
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
        summary["models"][m] = _model_summary(result, m, boot, soils.get(m), width, predict_at)
    return summary


def _model_summary(
    result: Identification,
    m: str,
    boot: Bootstrap,
    soil: SoilParameters | None,
    width: float,
    predict_at: Sequence[float],
) -> dict[str, Any]:
    """The entry of model ``m`` in ``fit.json``: fit, bootstrap, soil at ``width`` [m], wheel
    forces [N] (point, low, high) at the sinkages ``predict_at`` [m]."""
    entry = boot.point.to_dict()
    entry["bootstrap"] = boot.to_dict()
    if soil is not None:
        entry["soil_at_width"] = soil.as_dict()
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
    return entry


def _write_wheel_csv(result: Identification, path: Path) -> Path:
    """``wheel_prediction.csv``: sinkage [m], then force, low and high band [N] of each model."""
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
    return path


def report_markdown(
    result: Identification,
    soils: dict[str, SoilParameters],
    width: float,
    predict_at: Sequence[float],
    command: str = "",
    source: str = "",
    written: dict[str, Path] | None = None,
) -> str:
    """The fit report in Markdown.

    ``soils`` holds the soil of each model at the wheel width ``width`` [m]; the predicted wheel
    forces are tabulated at the sinkages ``predict_at`` [m]; ``written`` lists the files.
    """
    s = result.settings
    pct = int(round(100 * s["confidence"]))
    lines = ["# Pressure-sinkage identification from plate tests", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    if source:
        lines += [f"Data: {source}", ""]
    lines += _tests_section(result)
    lines += _method_section(s, pct)
    if result.warnings:
        lines += ["## Warnings", ""] + [f"* {w}" for w in result.warnings] + [""]
    lines += _parameters_section(result, soils, width, pct)
    lines += _cv_section(result.cv, s["offset"])
    if result.wheel:
        lines += _wheel_section(result, predict_at, s["plate_length_b"], pct)
    if written:
        lines += _files_section(written)
    return "\n".join(lines)


def _tests_section(result: Identification) -> list[str]:
    """The table of tests: diameter, rows, largest sinkage and force, fitted offset per model."""
    lines = [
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
    return lines


def _method_section(s: dict[str, Any], pct: int) -> list[str]:
    """The fit settings ``s`` (:attr:`Identification.settings`) in words; ``pct`` the interval level [%]."""
    offset_txt = (
        f"estimated per test (z_eff = z - z0, |z0| <= {s['offset_bound_m'] * 1000:g} mm, force 0 for z_eff <= 0)"
        if s["offset"] == "fit"
        else "not estimated (z0 = 0, the recorded zero)"
    )
    return [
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


def _parameters_section(result: Identification, soils: dict[str, SoilParameters], width: float, pct: int) -> list[str]:
    """The fitted parameters with their ``pct`` % intervals, and each model's error and soil at ``width`` [m]."""
    lines = ["## Fitted parameters", ""]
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
    return lines


def _cv_section(cv: CrossValidation | None, offset: str) -> list[str]:
    """The leave-one-diameter-out errors per model and held-out diameter (or why there are none)."""
    if cv is None:
        return ["## Cross-validation", "", "Not possible: fewer than three plate diameters.", ""]
    head = "".join(f" {d * 1000:g} mm held out |" for d in cv.diameters)
    lines = [
        "## Cross-validation (leave one diameter out)",
        "",
        "Fit on the other diameters, predict the held-out tests"
        + (" (only their own offsets fitted). " if offset == "fit" else " (offsets 0). ")
        + "Weighted RMS relative force error, with the weighted mean error (bias; > 0 over-predicts) in brackets.",
        "",
        "| model |" + head + " mean RMS |",
        "|---|" + "---|" * (len(cv.diameters) + 1),
    ]
    for m in cv.rms:
        cells = "".join(f" {r:.1%} ({b:+.1%}) |" for r, b in zip(cv.rms[m], cv.bias[m]))
        lines.append(f"| {m} |{cells} {cv.mean_rms(m):.1%} |")
    lines += ["", f"Smallest cross-diameter error: **{cv.best}** (used for `soil.yml`).", ""]
    return lines


def _wheel_section(result: Identification, predict_at: Sequence[float], plate_length: str, pct: int) -> list[str]:
    """The predicted clamped-wheel forces [N] with their ``pct`` % band at the sinkages ``predict_at`` [m]."""
    any_w = next(iter(result.wheel.values()))
    zs = [z for z in predict_at if z <= any_w.radius]
    lines = [
        f"## Predicted clamped wheel, radius {any_w.radius:g} m, width {any_w.width:g} m",
        "",
        "Eq. (17) clamped-wheel law (60-term series) with the soil converted at the wheel width; "
        f"{pct} % bootstrap band. Size-power: plate of diameter "
        f"{2 * any_w.width if plate_length == 'radius' else any_w.width:g} m "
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
    return lines


def _files_section(written: dict[str, Path]) -> list[str]:
    """The files written (all but ``report.md``) and the figures embedded."""
    lines = ["## Files", ""] + [f"* `{k}`" for k in written if k != "report.md"] + [""]
    if "fits.png" in written:
        lines += ["![fits](fits.png)", ""]
    if "wheel_prediction.png" in written:
        lines += ["![wheel](wheel_prediction.png)", ""]
    return lines
