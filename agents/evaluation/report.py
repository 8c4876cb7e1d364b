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
from agents.control.suspensions import SUSPENSION_TITLES, tier_of
from agents.evaluation.labels import Labels
from agents.evaluation.results import COMMON_METRICS, ORACLE, REFERENCE, ZERO_FORCE, Evaluation, feasible_terms
from agents.evaluation.scores import SCORES, TAUS
from agents.evaluation.scores import performance_profiles as profile_estimates
from agents.plots import performance_profiles, success_vs_soil, timeseries


def _fmt(value: float | None, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{1e3 * value:.1f}" if fmt == "mm" else fmt.format(value)


def _ci(s: dict[str, float], key: str, percent: bool = False, signed: bool = False) -> str:
    if math.isnan(s.get(key, math.nan)):
        return "-"
    if percent:
        return f"{100 * s[key]:+.1f} [{100 * s[key + '_lo']:+.1f}, {100 * s[key + '_hi']:+.1f}]"
    f = "{:+.2f}" if signed else "{:.2f}"
    return f"{f.format(s[key])} [{f.format(s[key + '_lo'])}, {f.format(s[key + '_hi'])}]"


def markdown_table(result: Evaluation) -> str:
    """The main table of one suspension setting (Markdown)."""
    n_feasible = int(result.oracle.success.sum()) if result.oracle is not None else None
    n_common = int(result.common.sum())
    feas = f" ({n_feasible} feasible)" if n_feasible is not None else ""
    head = [
        "controller",
        "success",
        "vs reference [points, 95 % CI]",
        f"success on oracle-feasible{feas}",
        "SWC [95 % CI]",
        "SWC - reference's",
        "SWC - oracle's",
        "SWE [95 % CI]",
        "SWT [95 % CI]",
        "task return",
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
            _fmt(s.get("success_feasible", math.nan), "{:.1%}"),
            _ci(s, "swc"),
            _ci(s, "swc_vs_ref", signed=True) if name != REFERENCE else "(reference)",
            _ci(s, "swc_vs_oracle", signed=True) if name != ORACLE else "(oracle)",
            _ci(s, "swe"),
            _ci(s, "swt"),
            _fmt(s["task_return_mean"], "{:.2f}"),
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
        contact = ev.env_kwargs.get("contact_model", "full")
        parts.append(
            f"{n} scenarios, seed {ev.seed}" + ("" if contact == "full" else f", contact model {contact}") + ".\n"
        )
        parts.append(markdown_table(ev))
        notes = [
            "SWC, SWE, SWT: success weighted by the oracle's task cost, energy (at least 1 J) and time, "
            "S C*/max(C, C*) per oracle-feasible scenario (0 on a failure), averaged over all of them "
            "(agents/evaluation/scores.py); 95 % stratified-bootstrap intervals (rliable); the differences to "
            f"{REFERENCE} and to the oracle are paired over the scenarios. Task return: the return without the "
            "shaping term, mean over all scenarios.",
            f"vs reference: success minus that of {REFERENCE} (no actuator, damping 0), paired over the scenarios, "
            "in percentage points with a 95 % bootstrap interval: an interval above 0 beats the paper's rover.",
            f"Time, energy, peak acceleration and final rut: medians over the {int(ev.common.sum())} scenarios that "
            "every actuated controller and the oracle solve (* a zero-force row: over those of them it solves).",
        ]
        if ev.oracle is not None:
            replay = f" ({ev.oracle.origin}: {ev.oracle_replay.summary()})" if ev.oracle_replay is not None else ""
            rate = ev.summary.get(ORACLE, {}).get("success_rate")
            played = (
                f"{rate:.1%} success; "
                if rate is not None
                else "labels read, not replayed (not among the controllers); "
            )
            notes.append(f"Oracle: {played}{int(ev.oracle.success.sum())}/{n} scenarios feasible{replay}.")
        parts.append("\n" + "\n".join(f"- {x}" for x in notes) + "\n")
        if ORACLE in ev.summary:
            parts.append("Against the oracle, on the scenarios both solve:\n")
            parts.append(oracle_table(ev) + "\n")
    return "\n".join(parts)


#: Columns of results.csv after ``suspension`` and ``controller``.
SUMMARY_COLUMNS = (
    "success_rate",
    "success_feasible",
    "success_feasible_lo",
    "success_feasible_hi",
    "success_vs_ref",
    "success_vs_ref_lo",
    "success_vs_ref_hi",
    "success_feasible_vs_oracle",
    "success_feasible_vs_oracle_lo",
    "success_feasible_vs_oracle_hi",
    *[f"{name}{suffix}" for name in SCORES for suffix in ("", "_lo", "_hi")],
    *[f"{name}_vs_{other}{suffix}" for other in ("ref", "oracle") for name in SCORES for suffix in ("", "_lo", "_hi")],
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
    "task_return_mean",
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
    "task_return",
    "task_cost",
    *SCORES,
    "oracle_task_cost",
    "oracle_energy_J",
    "oracle_time_s",
    "time_s",
    "energy_J",
    "peak_accel_mps2",
    "impact_sinkage_m",
    "final_rut_m",
    "buried",
    "in_common_set",
)


def _oracle_value(labels: Labels | None, i: int, key: str, scale: float = 1.0) -> float | str:
    return "" if labels is None else scale * float(labels.results[i][key])


def _full_terms(ev: Evaluation, label: str) -> dict[str, np.ndarray]:
    """The score terms of ``label`` on every scenario of ``ev`` (NaN off the feasible ones)."""
    out = {name: np.full(len(ev.scenarios.n), np.nan) for name in SCORES}
    if ev.oracle is not None and label in ev.terms:
        for name in SCORES:
            out[name][ev.oracle.success] = ev.terms[label][name]
    return out


def per_scenario_rows(ev: Evaluation) -> list[dict[str, Any]]:
    """One row per scenario and controller (the columns of :data:`PER_SCENARIO_COLUMNS`)."""
    rows = []
    feasible = ev.oracle.success if ev.oracle is not None else None
    for label, res in ev.per_scenario.items():
        terms = _full_terms(ev, label)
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
                    "oracle_clearance_shortfall_mm": _oracle_value(ev.oracle, i, "clearance_shortfall", 1e3),
                    "oracle_cm_shortfall_mm": _oracle_value(ev.oracle, i, "cm_shortfall", 1e3),
                    "return": r.ret,
                    "task_return": r.task_return,
                    "task_cost": r.task_cost,
                    # the score terms of the oracle-feasible scenarios (empty elsewhere)
                    **{name: "" if not np.isfinite(t[i]) else float(t[i]) for name, t in terms.items()},
                    "oracle_task_cost": _oracle_value(ev.oracle, i, "task_cost"),
                    "oracle_energy_J": _oracle_value(ev.oracle, i, "energy"),
                    "oracle_time_s": _oracle_value(ev.oracle, i, "time"),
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
    so a worker process can draw them (``success_vs_soil_<setting>.png``, ``timeseries_<setting>.png``
    and, with oracle labels, ``performance_profiles_<setting>.png``)."""

    scen, showcase = scenario_rows(ev.scenarios), ev.showcase
    terms = ev.terms or feasible_terms(ev)  # the figures may be drawn before the scoring
    title = f"{tier_of(ev.suspension)} evaluation ({ev.suspension}), {len(scen)} scenarios, seed {ev.seed}"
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
        *(
            [
                (
                    draw_profiles,
                    {
                        "terms": {name: t["swc"].tolist() for name, t in terms.items()},
                        "out": out / f"performance_profiles_{ev.suspension}.png",
                        "score": "SWC",
                        "title": f"Performance profiles of SWC on the oracle-feasible scenarios\n{title}",
                    },
                )
            ]
            if terms
            else []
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


def draw_profiles(terms: dict[str, list[float]], out: Path, score: str, title: str) -> Path:
    """The performance profiles of ``terms`` (per controller, its term per feasible scenario) with
    their bootstrap bands (:func:`agents.evaluation.scores.performance_profiles`), drawn to ``out``."""
    points, bands = profile_estimates({k: np.asarray(v, dtype=float) for k, v in terms.items()})
    count = len(next(iter(terms.values()))) if terms else 0
    return performance_profiles(TAUS, points, bands, count, out, score, title)


def draw_figures(out: Path, results: Sequence[Evaluation]) -> None:
    """Draw every setting's figures in this process."""
    for draw, kwargs in (job for ev in results for job in figure_jobs(out, ev)):
        draw(**kwargs)
