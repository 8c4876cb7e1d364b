"""The figures of ``rover-soil identify``: the plate fits with their bands, and the predicted
clamped wheel. matplotlib (the ``plot`` extra) is imported when a figure is drawn
(:func:`rover_soil_env.extras.pyplot`), not with this module."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..extras import pyplot
from .pipeline import Identification
from .plates import plate_diameters

__all__ = ["LEGEND_FONTSIZE", "plot_fits", "plot_wheel_prediction"]

#: Font size [pt] of the legends of :func:`plot_fits` and :func:`plot_wheel_prediction`.
LEGEND_FONTSIZE = 9


def plot_fits(result: Identification, path: str | Path) -> Path:
    """Measured curves (shifted by their fitted offsets), fits and bands: rows models, columns diameters.

    One legend per column (top row; the tests of a column are the same in every row), at
    :data:`LEGEND_FONTSIZE`; a test is labelled by what its name adds to the names of the column
    (``plate_60mm_force-displacement_1`` -> ``test 1``), the full names are in ``report.md``.
    """
    plt = pyplot()

    diam = plate_diameters(result.tests)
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
