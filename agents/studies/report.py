"""Statistics of a study of ``rover-soil sweep``: ``rover-soil sweep-report STUDY_DIR``.

Usage::

    rover-soil sweep-report STUDY_DIR [--reps 50000] [--seed 0] [--no-baselines]

A **configuration** is an algorithm with its swept hyperparameters and env kwargs; its trials
differ only in the seed. Per configuration, over the seeds of its finished trials, the
held-out success rate (``rover-soil evaluate`` of the trial on the study's held-out scenarios):
mean and interquartile mean (IQM, :func:`rliable.metrics.aggregate_iqm`) with 95 % stratified
bootstrap confidence intervals (:func:`rliable.library.get_interval_estimates`, percentile
method, ``--reps`` resamples, seeded by ``--seed``: the same study gives the same numbers),
the wall and CPU time per trial [s]; the probability of improvement P(X > Y)
(:func:`rliable.metrics.probability_of_improvement`) between configurations of different
algorithms at the same env setting, and of each against the classical ``evaluation.baselines``
of the sweep file evaluated on the same scenarios (deterministic: one value each); learning
curves (the intermediate evaluations, mean over seeds with 95 % bootstrap bands) and
performance profiles (fraction of seeds with held-out success above tau, with 95 % bands).

Written into ``STUDY_DIR/report/``: ``report.md``, ``configurations.csv``,
``improvement.csv``, ``trials.csv``, ``learning_curves.png``, ``performance_profiles.png``;
the baselines are kept in ``STUDY_DIR/baselines.json`` (evaluated once per env setting).
"""

from __future__ import annotations

import csv
from collections import Counter
import json
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rover_soil_env.envs.spec import ENV_ID
from rover_soil_env.extras import BAD_INPUT

from agents.training.schema import ConfigError
from agents.evaluation.evaluate import run_evaluation
from agents.evaluation.scores import interval_estimates, mean_and_iqm
from agents.control.suspensions import setting_for
from agents.files import atomic_write_text
from rover_soil_env.extras import pyplot
from agents.plots import pretty_label, style
from agents.commandline import command_parser
from agents.commandline import run_command
import warnings

__all__ = [
    "Configuration",
    "aggregate",
    "configurations",
    "interval_estimates",
    "load_trials",
    "main",
    "write_report",
]

#: Bootstrap resamples of the per-configuration estimates: arch's bootstrap calls the statistic
#: once per resample in Python (mean and IQM: about 0.4 ms), so 10,000 take about 4 s per
#: configuration; the Monte-Carlo error of a 2.5 % / 97.5 % percentile is then a few tenths of
#: a point of success rate. rliable's default of 50,000 is ``--reps 50000``.
DEFAULT_REPS = 10_000
#: Resamples of the curves, profiles and improvement probabilities (a statistic per threshold,
#: per evaluation or a Mann-Whitney U per resample: costlier; 2,000 as in rliable's examples).
CURVE_REPS = 2_000
TAUS = np.linspace(0.0, 1.0, 101)
#: Configurations at one env setting up to which every pair is compared (learners of a study,
#: ``ppo frame_stack=4`` against ``ppo frame_stack=1`` included).
ALL_PAIRS_UP_TO = 8


@dataclass
class Configuration:
    """The finished trials of one configuration.

    Attributes:
        label: ``algo`` and its swept values, e.g. ``ppo damping_ratio=0.3``.
        algo: ``ppo`` or ``sac``.
        env: The swept env kwargs (the env setting the comparisons pair on).
        env_kwargs: The full env kwargs of its trials.
        trials: Trial names, in seed order.
        seeds: The seeds.
        heldout: Held-out success rate per seed, in [0, 1].
        wall_time_s: Wall time per trial [s] (all attempts).
        cpu_time_s: CPU time per trial [s] (all attempts).
        curves: ``(timesteps, successes per seed and evaluation)``; truncated to the evaluations
            every seed has.
        scores: Held-out SWC and SWE per seed (:mod:`agents.evaluation.scores`), by name; only
            the scores every trial of the configuration reported.
    """

    label: str
    algo: str
    env: dict[str, Any]
    env_kwargs: dict[str, Any]
    trials: list[str] = field(default_factory=list)
    seeds: list[int] = field(default_factory=list)
    heldout: list[float] = field(default_factory=list)
    wall_time_s: list[float] = field(default_factory=list)
    cpu_time_s: list[float] = field(default_factory=list)
    curves: tuple[np.ndarray, np.ndarray] | None = None
    scores: dict[str, list[float]] = field(default_factory=dict)


#: The held-out scores a study reports besides success (the trials' ``heldout_<name>``).
SCORES = ("swc", "swe")


def _label(algo: str, swept: Mapping[str, Any]) -> str:
    return " ".join([algo, *(f"{k}={swept[k]}" for k in sorted(swept))])


def load_trials(study: Path) -> list[dict[str, Any]]:
    """The records of the study's trials (``records/*.json``), in name order."""
    folder = study / "records"
    if not folder.is_dir():
        raise ConfigError(f"{study}: not a study folder (no records/)")
    return [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]


def _curve(run: Path) -> tuple[np.ndarray, np.ndarray] | None:
    path = run / "evaluations.npz"
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as ev:
        if "successes" not in ev.files or not ev["successes"].size:
            return None
        return np.asarray(ev["timesteps"], dtype=float), np.nanmean(np.asarray(ev["successes"], dtype=float), axis=1)


def configurations(study: Path, records: Sequence[dict[str, Any]]) -> list[Configuration]:
    """Group the finished trials (a ``final`` entry) by algorithm and swept values, in seed order."""
    groups: dict[str, Configuration] = {}
    for rec in records:
        if not rec.get("final"):
            continue
        swept = rec.get("swept", {})
        env = {k: v for k, v in swept.items() if k in rec.get("env_kwargs", {})}
        label = _label(rec["algo"], swept)
        cfg = groups.setdefault(label, Configuration(label, rec["algo"], env, dict(rec.get("env_kwargs", {}))))
        cfg.trials.append(rec["trial"])
        cfg.seeds.append(int(rec["seed"]))
        cfg.heldout.append(float(rec["final"]["heldout_success_rate"]))
        for name in SCORES:
            cfg.scores.setdefault(name, []).append(rec["final"].get(f"heldout_{name}", math.nan))
        cfg.wall_time_s.append(sum(a.get("wall_time_s") or 0.0 for a in rec.get("attempts", [])))
        cfg.cpu_time_s.append(sum(a.get("cpu_time_s") or 0.0 for a in rec.get("attempts", [])))
    for cfg in groups.values():
        order = np.argsort(cfg.seeds, kind="stable")
        for name in ("trials", "seeds", "heldout", "wall_time_s", "cpu_time_s"):
            values = getattr(cfg, name)
            setattr(cfg, name, [values[i] for i in order])
        cfg.scores = {k: [float(v[i]) for i in order] for k, v in cfg.scores.items() if not np.isnan(v).any()}
        curves = [_curve(study / "trials" / t) for t in cfg.trials]
        if curves and all(c is not None for c in curves):
            usable = [c for c in curves if c is not None]
            n = min(len(c[0]) for c in usable)
            cfg.curves = (usable[0][0][:n], np.stack([c[1][:n] for c in usable]))
    return sorted(groups.values(), key=lambda c: c.label)


def aggregate(configs: Sequence[Configuration], reps: int = DEFAULT_REPS, seed: int = 0) -> list[dict[str, Any]]:
    """Per configuration: seeds, mean and IQM of the held-out success with 95 % CIs, times [s]."""
    scores = {c.label: np.asarray(c.heldout, dtype=float).reshape(-1, 1) for c in configs}
    points, cis = interval_estimates(scores, mean_and_iqm, reps, seed) if scores else ({}, {})
    rows = []
    for c in configs:
        p, ci = points[c.label], cis[c.label]
        rows.append(
            {
                "configuration": c.label,
                "algo": c.algo,
                "env": json.dumps(c.env, sort_keys=True),
                "seeds": len(c.seeds),
                "mean": float(p[0]),
                "mean_ci_low": float(ci[0, 0]),
                "mean_ci_high": float(ci[1, 0]),
                "iqm": float(p[1]),
                "iqm_ci_low": float(ci[0, 1]),
                "iqm_ci_high": float(ci[1, 1]),
                "min": float(np.min(c.heldout)),
                "max": float(np.max(c.heldout)),
                "wall_time_s_mean": float(np.mean(c.wall_time_s)),
                "cpu_time_s_mean": float(np.mean(c.cpu_time_s)),
            }
        )
    for name in SCORES:
        held = {c.label: np.asarray(c.scores[name]).reshape(-1, 1) for c in configs if name in c.scores}
        if not held:
            continue
        points, cis = interval_estimates(held, lambda x: np.array([np.mean(x)]), reps, seed)
        for row in rows:
            label = str(row["configuration"])
            found = label in held
            row[f"{name}_mean"] = float(points[label][0]) if found else math.nan
            row[f"{name}_ci_low"] = float(cis[label][0, 0]) if found else math.nan
            row[f"{name}_ci_high"] = float(cis[label][1, 0]) if found else math.nan
    return rows


def improvement(
    configs: Sequence[Configuration],
    baselines: Mapping[str, Mapping[str, float]],
    seed: int = 0,
    reps: int = CURVE_REPS,
) -> list[dict[str, Any]]:
    """P(X > Y) with 95 % CIs for each pair of configurations at the same env setting (of different
    algorithms only, when there are more than :data:`ALL_PAIRS_UP_TO` there: a hyperparameter
    search), and for each configuration against each baseline at its env setting."""
    from rliable import metrics

    pairs: dict[str, list[np.ndarray]] = {}
    meta: dict[str, tuple[str, str]] = {}
    per_env = Counter(json.dumps(c.env_kwargs, sort_keys=True) for c in configs)
    for i, x in enumerate(configs):
        key_env = json.dumps(x.env_kwargs, sort_keys=True)
        every = per_env[key_env] <= ALL_PAIRS_UP_TO
        for y in configs[i + 1 :]:
            if (every or y.algo != x.algo) and json.dumps(y.env_kwargs, sort_keys=True) == key_env:
                name = f"{x.label} > {y.label}"
                pairs[name] = [np.asarray(x.heldout).reshape(-1, 1), np.asarray(y.heldout).reshape(-1, 1)]
                meta[name] = (x.label, y.label)
        for base, value in baselines.get(key_env, {}).items():
            name = f"{x.label} > {base}"
            pairs[name] = [np.asarray(x.heldout).reshape(-1, 1), np.array([[float(value)]])]
            meta[name] = (x.label, base)
    if not pairs:
        return []
    points, cis = interval_estimates(pairs, metrics.probability_of_improvement, reps, seed)
    return [
        {
            "x": meta[k][0],
            "y": meta[k][1],
            "probability": float(points[k][0]),
            "ci_low": float(cis[k][0, 0]),
            "ci_high": float(cis[k][1, 0]),
        }
        for k in pairs
    ]


def evaluate_baselines(study: Path, configs: Sequence[Configuration]) -> dict[str, dict[str, float]]:
    """``{env kwargs (JSON): {baseline: held-out success}}``: the sweep's ``evaluation.baselines``
    on the study's scenarios at each env setting; cached in ``STUDY_DIR/baselines.json``."""

    spec = json.loads((study / "study.json").read_text())
    names = list(spec.get("baselines", []))
    cache_path = study / "baselines.json"
    cache = json.loads(cache_path.read_text()) if cache_path.is_file() else {}
    stamp = f"{spec['scenarios']}:{spec['eval_seed']}"
    out: dict[str, dict[str, float]] = {}
    env_id = next(iter(spec["algorithms"].values())).get("env_id", ENV_ID)
    for env_json in sorted({json.dumps(c.env_kwargs, sort_keys=True) for c in configs}):
        out[env_json] = {}
        for name in names:
            key = f"{stamp}:{name}:{env_json}" + ("" if env_id == ENV_ID else f":{env_id}")
            if key not in cache:
                kwargs = json.loads(env_json)
                result = run_evaluation(
                    [name],
                    spec["scenarios"],
                    spec["eval_seed"],
                    progress=False,
                    env_kwargs=kwargs,
                    suspension=setting_for(env_id, kwargs),
                )
                cache[key] = float(next(iter(result.summary.values()))["success_rate"])
            out[env_json][name] = cache[key]
    atomic_write_text(cache_path, json.dumps(cache, indent=2) + "\n")
    return out


def _plots(configs: Sequence[Configuration], out: Path, seed: int, reps: int = CURVE_REPS) -> None:
    from rliable import library as rly



    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    curves = {c.label: c.curves for c in configs if c.curves is not None}
    if curves:
        points, cis = interval_estimates({k: v[1] for k, v in curves.items()}, lambda s: np.mean(s, axis=0), reps, seed)
        for j, (label, (steps, _)) in enumerate(curves.items()):
            st = style(j)
            ax.plot(steps, 100 * points[label], label=pretty_label(label), markersize=3, **st)
            ax.fill_between(steps, 100 * cis[label][0], 100 * cis[label][1], color=st["color"], alpha=0.2)
    ax.set_xscale("log")  # SAC runs 30 k steps, PPO 1 M: a linear axis hides SAC
    ax.set_xlabel("training timesteps (log scale)")
    ax.set_ylabel("evaluation success [%]")
    ax.set_ylim(0, 100)
    ax.set_title("Learning curves: mean over seeds, 95 % bootstrap band")
    ax.grid(alpha=0.3)
    if curves:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "learning_curves.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    scores = {c.label: np.asarray(c.heldout).reshape(-1, 1) for c in configs}
    if scores:
        profiles, bands = interval_estimates(scores, lambda s: rly.score_distributions(s, TAUS), reps, seed)
        for j, label in enumerate(scores):
            st = style(j)
            ax.plot(TAUS * 100, profiles[label], label=pretty_label(label), color=st["color"], ls=st["ls"])
            ax.fill_between(TAUS * 100, bands[label][0], bands[label][1], color=st["color"], alpha=0.2)
        ax.legend(fontsize=8)
    ax.set_xlabel("held-out success rate threshold tau [%]")
    ax.set_ylabel("fraction of seeds with success > tau")
    ax.set_ylim(0, 1.02)
    ax.set_title("Performance profiles (95 % bootstrap bands)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "performance_profiles.png", dpi=120)
    plt.close(fig)


def _write_csv(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns))
        writer.writeheader()
        writer.writerows(rows)


def _pct(value: float) -> str:
    return "-" if value is None or math.isnan(value) else f"{100 * value:.1f}"


def write_report(
    study: str | Path, reps: int = DEFAULT_REPS, seed: int = 0, baselines: bool = True, curve_reps: int = CURVE_REPS
) -> Path:
    """Write ``STUDY_DIR/report/`` (see the module docstring); returns the report folder.

    ``reps`` resamples for mean and IQM, ``curve_reps`` for the curves, profiles and P(X > Y).
    """
    study = Path(study)
    records = load_trials(study)
    configs = configurations(study, records)
    if not configs:
        raise ConfigError(f"{study}: no finished trial to report on")
    rows = aggregate(configs, reps, seed)
    base = evaluate_baselines(study, configs) if baselines else {}
    poi = improvement(configs, base, seed, curve_reps)
    out = study / "report"
    out.mkdir(exist_ok=True)
    _write_tables(out, configs, rows, poi)
    _plots(configs, out, seed, curve_reps)

    spec = json.loads((study / "study.json").read_text())
    unfinished = len(records) - sum(len(c.trials) for c in configs)
    lines = [
        f"# Study {study.name}",
        "",
        f"Held-out success rate [%] on {spec['scenarios']} scenarios (evaluation seed {spec['eval_seed']}), "
        f"over the seeds of each configuration: mean and interquartile mean (IQM) with 95 % stratified "
        f"bootstrap confidence intervals (rliable, percentile method, {reps} resamples, seed {seed}). "
        f"Trials without a held-out result (stopped early, failed, unfinished): {unfinished}.",
        "",
        *_report_tables(rows, base, poi, curve_reps),
        "",
        "![learning curves](learning_curves.png)",
        "",
        "![performance profiles](performance_profiles.png)",
        "",
        "Per trial: trials.csv (held-out success, wall and CPU time over all attempts); per configuration: "
        "configurations.csv; P(X > Y): improvement.csv.",
        "",
    ]
    (out / "report.md").write_text("\n".join(lines))
    return out


def _write_tables(
    out: Path,
    configs: Sequence[Configuration],
    rows: Sequence[Mapping[str, Any]],
    poi: Sequence[Mapping[str, Any]],
) -> None:
    """The report's CSV files: one row per configuration, per P(X > Y) pair and per trial."""
    _write_csv(out / "configurations.csv", rows, list(rows[0]))
    _write_csv(out / "improvement.csv", poi, ["x", "y", "probability", "ci_low", "ci_high"])
    trial_rows = [
        {
            "trial": t,
            "configuration": c.label,
            "seed": s,
            "heldout_success_rate": h,
            "wall_time_s": round(w, 1),
            "cpu_time_s": round(u, 1),
        }
        for c in configs
        for t, s, h, w, u in zip(c.trials, c.seeds, c.heldout, c.wall_time_s, c.cpu_time_s)
    ]
    _write_csv(out / "trials.csv", trial_rows, list(trial_rows[0]))


def _report_tables(
    rows: Sequence[Mapping[str, Any]],
    base: Mapping[str, Mapping[str, float]],
    poi: Sequence[Mapping[str, Any]],
    curve_reps: int,
) -> list[str]:
    """The Markdown tables of ``report.md``: the configurations, the baselines and P(X > Y) (when any)."""
    lines = [
        "| configuration | seeds | mean [95 % CI] | IQM [95 % CI] | min - max | wall time / trial [s] | CPU time / trial [s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['configuration']} | {r['seeds']} | {_pct(r['mean'])} [{_pct(r['mean_ci_low'])}, "
            f"{_pct(r['mean_ci_high'])}] | {_pct(r['iqm'])} [{_pct(r['iqm_ci_low'])}, {_pct(r['iqm_ci_high'])}] | "
            f"{_pct(r['min'])} - {_pct(r['max'])} | {r['wall_time_s_mean']:.0f} | {r['cpu_time_s_mean']:.0f} |"
        )
    scored = [r for r in rows if not math.isnan(r.get("swc_mean", math.nan))]
    if scored:
        lines += [
            "",
            "Held-out SWC and SWE (success weighted by the oracle's task cost and energy, "
            "agents.evaluation.scores; 1 is the oracle): mean over seeds [95 % CI]:",
            "",
            "| configuration | SWC [95 % CI] | SWE [95 % CI] |",
            "|---|---|---|",
        ]
        lines += [
            f"| {r['configuration']} | {r['swc_mean']:.2f} [{r['swc_ci_low']:.2f}, {r['swc_ci_high']:.2f}] | "
            f"{r['swe_mean']:.2f} [{r['swe_ci_low']:.2f}, {r['swe_ci_high']:.2f}] |"
            for r in scored
        ]
    if base:
        lines += ["", "Classical baselines on the same scenarios (deterministic, no seed):", ""]
        lines += ["| env kwargs | baseline | success [%] |", "|---|---|---|"]
        lines += [f"| {env} | {name} | {_pct(v)} |" for env, values in base.items() for name, v in values.items()]
    if poi:
        lines += [
            "",
            f"Probability of improvement P(X > Y) over seeds (Mann-Whitney; 95 % bootstrap CI, {curve_reps} "
            "resamples); pairs at the same env setting:",
            "",
            "| X | Y | P(X > Y) [95 % CI] |",
            "|---|---|---|",
        ]
        lines += [
            f"| {p['x']} | {p['y']} | {p['probability']:.2f} [{p['ci_low']:.2f}, {p['ci_high']:.2f}] |" for p in poi
        ]
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    p = command_parser("sweep-report", __doc__.split("\n\n")[0])
    p.add_argument("study", help="study folder of rover-soil sweep")
    p.add_argument("--reps", type=int, default=DEFAULT_REPS, help="bootstrap resamples of mean and IQM (>= 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap (>= 0)")
    p.add_argument("--no-baselines", action="store_true", help="do not evaluate the classical baselines")
    args = p.parse_args(argv)
    for name, value, low in (("--reps", args.reps, 100), ("--seed", args.seed, 0)):
        if value < low:
            p.error(f"{name} must be >= {low}, got {value}")
    try:
        out = write_report(args.study, args.reps, args.seed, baselines=not args.no_baselines)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return BAD_INPUT
    print(f"{(out / 'report.md').read_text()}\nwritten to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_command('sweep-report', main))
