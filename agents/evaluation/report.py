"""The evaluation's outputs: ``results.md``, ``results.csv``, ``per_scenario.csv`` and the figures."""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import rover_soil_env  # noqa: F401  (registers the env)
from agents.control.scenarios import rows as scenario_rows
from agents.control.suspensions import SUSPENSION_TITLES
from agents.evaluation.labels import Labels
from agents.evaluation.results import COMMON_METRICS, ORACLE, REFERENCE, ZERO_FORCE, Evaluation
from agents.plots import success_vs_soil, timeseries


def _fmt(value: float | None, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{1e3 * value:.1f}" if fmt == "mm" else fmt.format(value)


def _ci(s: dict[str, float], key: str, percent: bool = False) -> str:
    if math.isnan(s.get(key, math.nan)):
        return "-"
    if percent:
        return f"{100 * s[key]:+.1f} [{100 * s[key + '_lo']:+.1f}, {100 * s[key + '_hi']:+.1f}]"
    return f"{s[key]:.2f} [{s[key + '_lo']:.2f}, {s[key + '_hi']:.2f}]"


def markdown_table(result: Evaluation) -> str:
    """The main table of one suspension setting (Markdown)."""
    n_feasible = int(result.oracle.success.sum()) if result.oracle is not None else None
    n_common = int(result.common.sum())
    n_scored = int(np.isfinite(next(iter(result.scores.values()))).sum()) if result.scores else 0
    feas = f"success on oracle-feasible ({n_feasible})" if n_feasible is not None else "success on oracle-feasible"
    head = [
        "controller",
        "success",
        "vs reference [points, 95 % CI]",
        feas,
        f"score mean [95 % CI] ({n_scored} scored)",
        "score IQM [95 % CI]",
        f"t pull-out [s] ({n_common} common)",
        "energy [J]",
        "peak accel [m/s^2]",
        "final rut [mm]",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, s in result.summary.items():
        star = " *" if name in ZERO_FORCE and s["common_count"] < n_common else ""
        cells = [
            result.descriptions.get(name, name),
            f"{s['success_rate']:.1%}",
            _ci(s, "success_vs_ref", percent=True) if name != REFERENCE else "(reference)",
            _fmt(s["success_feasible"], "{:.1%}"),
            _ci(s, "score_mean"),
            _ci(s, "score_iqm"),
            _fmt(s["time_common_s"], "{:.2f}") + star,
            _fmt(s["energy_common_J"], "{:.1f}"),
            _fmt(s["peak_accel_common_mps2"], "{:.1f}"),
            _fmt(s["final_rut_common_m"], "mm"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def oracle_table(result: Evaluation) -> str:
    """Each controller against the oracle on the scenarios both solve (Markdown)."""
    lines = [
        "| controller | solved by both | median energy / oracle's | median time - oracle's [s] |",
        "|---|---|---|---|",
    ]
    for name, s in result.summary.items():
        if name == ORACLE or "both_with_oracle" not in s:
            continue
        lines.append(
            f"| {name} | {int(s['both_with_oracle'])} | {_fmt(s['energy_vs_oracle'], '{:.2f}')} | "
            f"{_fmt(s['time_vs_oracle_s'], '{:+.3f}')} |"
        )
    return "\n".join(lines)


def report_markdown(results: Sequence[Evaluation]) -> str:
    """``results.md``: per suspension, the main table, notes and the oracle comparison."""
    parts = []
    for ev in results:
        n = len(ev.scenarios.n)
        parts.append(f"#### {SUSPENSION_TITLES[ev.suspension]} ({ev.suspension})\n")
        parts.append(f"{n} scenarios, seed {ev.seed}.\n")
        parts.append(markdown_table(ev))
        notes = [
            "Score: (R - R_passive) / (R_oracle - R_passive) per scenario, R_passive = zero force on this rover; "
            "mean and interquartile mean over the scored scenarios (those where the oracle gains at least "
            "0.5 over zero force; agents/evaluation/scores.py) with 95 % percentile bootstrap intervals.",
            f"vs reference: success minus that of {REFERENCE} (no actuator, damping 0), paired over the scenarios, "
            "in percentage points with a 95 % bootstrap interval: an interval above 0 beats the paper's rover.",
            f"Time, energy, peak acceleration and final rut: medians over the {int(ev.common.sum())} scenarios that "
            "every actuated controller and the oracle solve (* a zero-force row: over those of them it solves).",
        ]
        if ev.oracle is not None:
            replay = f" ({ev.oracle.origin}: {ev.oracle_replay.summary()})" if ev.oracle_replay is not None else ""
            notes.append(
                f"Oracle: {ev.summary.get(ORACLE, {}).get('success_rate', float('nan')):.1%} success; "
                f"{int(ev.oracle.success.sum())}/{n} scenarios feasible{replay}."
            )
        parts.append("\n" + "\n".join(f"- {x}" for x in notes) + "\n")
        if ORACLE in ev.summary:
            parts.append("Against the oracle, on the scenarios both solve:\n")
            parts.append(oracle_table(ev) + "\n")
    return "\n".join(parts)


#: Columns of results.csv after ``suspension`` and ``controller``.
SUMMARY_COLUMNS = (
    "success_rate",
    "success_feasible",
    "success_vs_ref",
    "success_vs_ref_lo",
    "success_vs_ref_hi",
    "score_mean",
    "score_mean_lo",
    "score_mean_hi",
    "score_iqm",
    "score_iqm_lo",
    "score_iqm_hi",
    "scored",
    "common_count",
    *[k for k, _ in COMMON_METRICS],
    "both_with_oracle",
    "energy_vs_oracle",
    "time_vs_oracle_s",
    "time_median_s",
    "time_p90_s",
    "impact_sinkage_m",
    "peak_accel_mps2",
    "energy_J",
    "final_rut_m",
    "buried",
    "return_mean",
)


#: Columns of per_scenario.csv.
PER_SCENARIO_COLUMNS = (
    "suspension",
    "scenario",
    "controller",
    "n",
    "k1_Pa",
    "k2_N_per_m3",
    "drop_height_m",
    "success",
    "oracle_feasible",
    "oracle_clearance_shortfall_mm",
    "oracle_cm_shortfall_mm",
    "return",
    "passive_return",
    "score",
    "time_s",
    "energy_J",
    "peak_accel_mps2",
    "impact_sinkage_m",
    "final_rut_m",
    "buried",
    "in_common_set",
)


def _shortfall_mm(labels: Labels | None, i: int, key: str) -> float | str:
    return "" if labels is None else 1e3 * float(labels.results[i][key])


def per_scenario_rows(ev: Evaluation) -> list[dict[str, Any]]:
    """One row per scenario and controller (the columns of :data:`PER_SCENARIO_COLUMNS`)."""
    rows = []
    feasible = ev.oracle.success if ev.oracle is not None else None
    for label, res in ev.per_scenario.items():
        scores = ev.scores.get(label)
        for i, (sc, r) in enumerate(zip(scenario_rows(ev.scenarios), res)):
            rows.append(
                {
                    "suspension": ev.suspension,
                    "scenario": i,
                    "controller": label,
                    "n": sc.n,
                    "k1_Pa": sc.k1,
                    "k2_N_per_m3": sc.k2,
                    "drop_height_m": sc.drop_height,
                    "success": int(r.success),
                    "oracle_feasible": "" if feasible is None else int(feasible[i]),
                    # the oracle's closest approach (0 where it succeeds) [mm]
                    "oracle_clearance_shortfall_mm": _shortfall_mm(ev.oracle, i, "clearance_shortfall"),
                    "oracle_cm_shortfall_mm": _shortfall_mm(ev.oracle, i, "cm_shortfall"),
                    "return": r.ret,
                    "passive_return": float(ev.passive_returns[i]),
                    "score": "" if scores is None or not np.isfinite(scores[i]) else float(scores[i]),
                    "time_s": r.time,
                    "energy_J": r.energy,
                    "peak_accel_mps2": r.peak_accel,
                    "impact_sinkage_m": r.impact_sinkage,
                    "final_rut_m": r.final_rut,
                    "buried": int(r.buried),
                    "in_common_set": int(ev.common[i]),
                }
            )
    return rows


def write_tables(out: Path, results: Sequence[Evaluation]) -> None:
    """The tables: ``results.md``, ``results.csv`` and ``per_scenario.csv``."""
    (out / "results.md").write_text(report_markdown(results))
    with (out / "results.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["suspension", "controller", *SUMMARY_COLUMNS])
        for ev in results:
            for name, s in ev.summary.items():
                w.writerow([ev.suspension, name, *[s.get(k, "") for k in SUMMARY_COLUMNS]])
    with (out / "per_scenario.csv").open("w", newline="") as fh:
        dw = csv.DictWriter(fh, fieldnames=list(PER_SCENARIO_COLUMNS))
        dw.writeheader()
        for ev in results:
            dw.writerows(per_scenario_rows(ev))


def figure_jobs(out: Path, ev: Evaluation) -> list[tuple[Callable[..., Path], dict[str, Any]]]:
    """The figures of one setting as ``(function of agents.plots, keyword arguments)``: plain data,
    so a worker process can draw them (``success_vs_soil_<setting>.png``, ``timeseries_<setting>.png``)."""

    scen, showcase = scenario_rows(ev.scenarios), ev.showcase
    title = f"RoverSoilDrop-v0 evaluation ({ev.suspension}), {len(scen)} scenarios, seed {ev.seed}"
    pullout = {name: res[showcase].time if res[showcase].success else None for name, res in ev.per_scenario.items()}
    return [
        (
            success_vs_soil,
            {
                "successes": {name: [r.success for r in res] for name, res in ev.per_scenario.items()},
                "scenarios": scen,
                "out": out / f"success_vs_soil_{ev.suspension}.png",
                "title": f"Success rate against soil and drop height: {title}",
            },
        ),
        (
            timeseries,
            {
                "traces": ev.traces,
                "scenario": scen[showcase],
                "out": out / f"timeseries_{ev.suspension}.png",
                "pullout": pullout,
                "title": f"Scenario {showcase} of the {title}",
            },
        ),
    ]


def draw_figures(out: Path, results: Sequence[Evaluation]) -> None:
    """Draw every setting's figures in this process."""
    for draw, kwargs in (job for ev in results for job in figure_jobs(out, ev)):
        draw(**kwargs)
