"""Multi-seed training and hyperparameter sweeps on Ray Tune.

Usage::

    rover-soil sweep --config configs/sweep.yml [--out STUDY_DIR] [--address auto|ray://HOST:10001]
                     [--cpus N] [--no-report]
    rover-soil sweep --resume STUDY_DIR [--address ...]

A **trial** is one ``rover-soil train`` run (:func:`agents.training.train.train`, in the Ray worker) of
one algorithm, seed, hyperparameter set and env setting of the sweep file
(:mod:`agents.studies.config`), in ``STUDY_DIR/trials/<trial>/`` with the layout of a training
run folder (``rover-soil evaluate --controllers ppo:STUDY_DIR/trials/<trial>`` works on it),
followed by the held-out evaluation (``rover-soil evaluate`` on ``evaluation.scenarios``
scenarios of ``evaluation.seed`` with the trial's env kwargs) in ``<trial>/heldout/``.

Every intermediate evaluation (``eval_freq`` timesteps, ``evaluation.episodes`` episodes of
the training distribution) is reported to Tune as ``eval_success_rate`` (the metric of the
searcher and the ASHA scheduler: the held-out scenarios are never used for selection) with a
Tune checkpoint: a copy of the run's ``checkpoints/<steps>/`` folder (a complete, resumable run
folder). The final report adds ``heldout_success_rate`` and holds the finished run.

Study folder: ``sweep.yml`` (the file as given), ``study.json`` (the validated study, base
configs included: ``--resume`` needs nothing else), ``<name>/`` (Tune's experiment state,
unless ``storage_path`` puts it elsewhere), ``configs/<trial>.yml`` (each trial's zoo config),
``trials/<trial>/``, ``records/<trial>.json`` (settings, attempts with wall and CPU time
[s], outcome), ``results.md`` / ``results.csv`` (one row per trial) and ``report/``
(:mod:`agents.studies.report`).

Fault tolerance: a crashing trial is retried up to ``failure.max_failures`` times from its
last checkpoint (Tune's ``FailureConfig``); one that still fails is reported as ``ERROR``
and the study goes on. After SIGINT (Ctrl-C; Tune saves its state and stops) or SIGKILL of the
driver, ``--resume STUDY_DIR`` restores the study (``Tuner.restore``): finished trials are not
rerun, unfinished and errored ones continue from their last checkpoint. The embedded Ray
instance shares the driver's fate (:mod:`agents.studies.ray_reaper`: Ray's agents outlive a SIGKILLed
driver otherwise); ``ray stop --force`` ends leftovers. Test hook: with the environment
variable ``ROVER_SOIL_SWEEP_FAIL_ONCE=DIR`` every trial raises once, after its first report
(marker files in ``DIR``), to exercise the retry path.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rover_soil_env.extras import BAD_INPUT
from rover_soil_env.files import dump_yaml

from agents.training.schema import ConfigError
from agents.files import atomic_write_text
from agents.training.loading import read_run_config
from agents.studies.config import METRIC, SweepConfig, grid_points, load_sweep_config, merged_zoo_config
from agents.training.config import train_config_from_data
from agents.evaluation.evaluate import evaluate
from agents.control.suspensions import setting_for
from agents.commandline import command_parser
from agents.commandline import run_command
from agents.studies import ray_reaper
from agents.studies.report import write_report

__all__ = ["TrialSettings", "param_space", "run_trial", "sweep", "trial_settings", "write_results"]

STUDY_FILE = "study.json"
FAIL_ONCE_ENV = "ROVER_SOIL_SWEEP_FAIL_ONCE"
#: Files of a run folder that a Tune checkpoint of a finished trial holds.
FINAL_FILES = ("model.zip", "vecnormalize.npz", "config.yml", "status.json", "checksums.json", "evaluations.npz")


@dataclass(frozen=True)
class TrialSettings:
    """What one trial trains: algorithm, seed, every hyperparameter override, the full env kwargs,
    and the swept values alone (``swept``: the configuration's label in the report)."""

    algo: str
    seed: int
    hyperparameters: dict[str, Any]
    env_kwargs: dict[str, Any]
    swept: dict[str, Any]


def _domain(spec: dict[str, Any]) -> Any:
    from ray import tune

    kind, values = next(iter(spec.items()))
    if kind == "grid":
        return tune.grid_search(list(values))
    if kind == "choice":
        return tune.choice(list(values))
    if kind == "uniform":
        return tune.uniform(float(values[0]), float(values[1]))
    if kind == "loguniform":
        return tune.loguniform(float(values[0]), float(values[1]))
    return tune.randint(int(values[0]), int(values[1]))


def param_space(cfg: SweepConfig) -> dict[str, Any]:
    """Tune's ``param_space``: ``arm`` (an algorithm with one point of its hyperparameter grid:
    grids of different algorithms are not crossed), ``seed``, ``env_kwargs`` (swept env
    arguments) and ``sampled`` (the distributions of each algorithm's hyperparameters)."""
    from ray import tune

    arms = [{"algo": a, "grid": point} for a, spec in cfg.algorithms.items() for point in grid_points(spec.space)]
    optuna = cfg.search_algorithm == "optuna"
    return {
        "arm": arms[0] if optuna else tune.grid_search(arms),
        "seed": cfg.seeds[0] if optuna else tune.grid_search(list(cfg.seeds)),
        "env_kwargs": {k: _domain(s) for k, s in cfg.env_space.items()},
        "sampled": {
            a: {k: _domain(s) for k, s in spec.space.items() if "grid" not in s}
            for a, spec in cfg.algorithms.items()
            if any("grid" not in s for s in spec.space.values())
        },
    }


def _plain(value: Any) -> Any:
    """numpy scalars of sampled values as Python numbers (YAML and JSON need them)."""
    return value.item() if isinstance(value, np.generic) else value


def trial_settings(config: dict[str, Any], cfg: SweepConfig) -> TrialSettings:
    """The settings of the trial whose resolved Tune config is ``config``."""
    algo = config["arm"]["algo"]
    spec = cfg.algorithms[algo]
    grid = {k: _plain(v) for k, v in config["arm"]["grid"].items()}
    sampled = {k: _plain(v) for k, v in (config.get("sampled") or {}).get(algo, {}).items()}
    env = {k: _plain(v) for k, v in (config.get("env_kwargs") or {}).items()}
    return TrialSettings(
        algo=algo,
        seed=int(config["seed"]),
        hyperparameters={**spec.hyperparameters, **grid, **sampled},
        env_kwargs={**cfg.env_kwargs, **env},
        swept={**env, **grid, **sampled},
    )


def trial_name(trial: Any) -> str:
    """``<algo>_s<seed>_<trial id>``: the Tune trial's name and folder name, stable across restores."""
    config = trial.config
    return f"{config['arm']['algo']}_s{config['seed']}_{trial.trial_id}"


def _read_json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text()) if path.is_file() else {}


def _write_json(path: Path, doc: dict[str, Any]) -> None:
    atomic_write_text(path, json.dumps(doc, indent=2, sort_keys=False) + "\n")


def _steps_of(folder: Path) -> int:
    doc = read_run_config(folder)
    return int(doc.get("total_timesteps", 0))


def _last_evaluation(run: Path) -> dict[str, float]:
    """Timesteps, success rate and mean reward of the newest entry of ``evaluations.npz``."""
    path = run / "evaluations.npz"
    if not path.is_file():
        return {}
    with np.load(path, allow_pickle=False) as ev:
        if not len(ev["timesteps"]):
            return {}
        out = {"eval_timesteps": int(ev["timesteps"][-1]), "eval_mean_reward": float(np.nanmean(ev["results"][-1]))}
        if "successes" in ev.files and ev["successes"].size:
            out[METRIC] = float(np.nanmean(ev["successes"][-1]))
    return out


def _tune_callback(run: Path, every: int, name: str, report: Callable[[dict[str, Any], Path | None], None]) -> Any:
    """An SB3 callback that reports each evaluation of the run to Tune, with its checkpoint."""
    from stable_baselines3.common.callbacks import BaseCallback

    class TuneReport(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.reports = 0

        def _on_step(self) -> bool:
            if self.n_calls % every:
                return True
            metrics = {"trial": name, "timesteps": int(self.num_timesteps), **_last_evaluation(run)}
            folder = run / "checkpoints" / str(int(self.num_timesteps))
            report(metrics, folder if (folder / "model.zip").is_file() else None)
            self.reports += 1
            marker_dir = os.environ.get(FAIL_ONCE_ENV)
            if marker_dir and self.reports == 1:
                marker = Path(marker_dir) / f"{name}.failed"
                if not marker.exists():
                    marker.parent.mkdir(parents=True, exist_ok=True)
                    marker.write_text("injected\n")
                    raise RuntimeError(f"injected failure ({FAIL_ONCE_ENV})")
            return True

    return TuneReport()


def _restore_checkpoint(checkpoint: Any, run: Path) -> None:
    """Put the Tune checkpoint's run state into ``run/checkpoints/<steps>/`` unless the run holds
    that state or a newer one (it does on one machine; on another node of a cluster it may not)."""
    with checkpoint.as_directory() as folder:
        folder = Path(folder)
        if not (folder / "model.zip").is_file():
            return
        steps = _steps_of(folder)
        from agents.training import runs  # in the trial's worker: runs imports SB3 and torch

        latest = runs.latest_checkpoint(run)
        if latest is not None and int(latest.name) >= steps:
            return
        target = run / "checkpoints" / str(steps)
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(folder, target)


def _train_and_evaluate(settings: TrialSettings, cfg: SweepConfig, study: Path, name: str) -> dict[str, Any]:
    """Train (or continue) the trial's run and evaluate it on the held-out scenarios; the final metrics."""
    from ray import tune

    from agents.training import runs  # in the trial's worker: SB3 and torch, never in the driver
    from agents.training.train import train

    run = study / "trials" / name
    heldout = run / "heldout" / "summary.json"
    spec = cfg.algorithms[settings.algo]
    zoo_path = study / "configs" / f"{name}.yml"
    zoo = merged_zoo_config(spec, settings.hyperparameters, settings.env_kwargs)
    train_cfg = train_config_from_data(zoo, zoo_path, settings.algo)
    if not zoo_path.is_file():
        atomic_write_text(zoo_path, dump_yaml(zoo))

    def report(metrics: dict[str, Any], folder: Path | None) -> None:
        tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(str(folder)) if folder else None)

    state = runs.read_status(run).get("state") if run.is_dir() else None
    if state != "completed":
        checkpoint = tune.get_checkpoint()
        if checkpoint is not None and run.is_dir():
            _restore_checkpoint(checkpoint, run)
        source = runs.resume_source(run) if run.is_dir() else None
        done = _steps_of(source) if source is not None else 0
        remaining = spec.timesteps - done
        common = {
            "config": zoo_path,
            "eval_freq": spec.eval_freq,
            "eval_episodes": cfg.eval_episodes,
            "checkpoint_freq": spec.eval_freq,
            "progress_bar": False,
            "torch_threads": cfg.cpus_per_trial,
            "num_threads": cfg.cpus_per_trial,
            "extra_callbacks": [_tune_callback(run, max(spec.eval_freq // train_cfg.n_envs, 1), name, report)],
        }
        if source is not None and remaining > 0:
            train(settings.algo, timesteps=spec.timesteps, resume=run, **common)  # type: ignore[arg-type]
        elif source is None:
            train(settings.algo, timesteps=spec.timesteps, seed=settings.seed, out=run, force=True, **common)  # type: ignore[arg-type]
        state = runs.read_status(run).get("state")
        if state != "completed":  # a signal reached the worker: the state is saved, the trial is not done
            raise RuntimeError(f"{run}: training ended in state {state!r}, not 'completed'")
    if not heldout.is_file():
        setting = setting_for(cfg.env_id, settings.env_kwargs)
        summary = evaluate(
            [f"{settings.algo}:{run}"],
            cfg.scenarios,
            cfg.eval_seed,
            out=run / "heldout",
            progress=False,
            force=True,
            suspensions=[setting],
            env_kwargs=settings.env_kwargs,
        )
        metrics = next(iter(summary[setting].values()))
        _write_json(
            heldout,
            {
                "scenarios": cfg.scenarios,
                "seed": cfg.eval_seed,
                "env_kwargs": settings.env_kwargs,
                "summary": metrics,
            },
        )
    final = {
        "trial": name,
        "timesteps": _steps_of(run),
        **_last_evaluation(run),
        **_heldout_scores(_read_json(heldout)["summary"]),
        "done": True,
    }
    return final


#: Held-out metrics of a trial's final report (``heldout_<name>``): success and the oracle-cost scores.
HELDOUT_METRICS = ("success_rate", "swc", "swe", "swt")


def _heldout_scores(summary: dict[str, Any]) -> dict[str, float]:
    """``heldout_<metric>`` of the held-out summary, for each of :data:`HELDOUT_METRICS` it has."""
    return {f"heldout_{k}": float(summary[k]) for k in HELDOUT_METRICS if summary.get(k) is not None}


def _final_checkpoint(run: Path) -> Path:
    """A temporary folder with the finished run's files and its held-out summary."""
    folder = Path(tempfile.mkdtemp(prefix="rover-soil-final-"))
    for file in FINAL_FILES:
        if (run / file).is_file():
            shutil.copy2(run / file, folder / file)
    (folder / "heldout").mkdir()
    shutil.copy2(run / "heldout" / "summary.json", folder / "heldout" / "summary.json")
    return folder


def run_trial(config: dict[str, Any], study: str, spec: dict[str, Any]) -> None:
    """Ray Tune function trainable: one trial (see the module docstring).

    ``study`` is the study folder (absolute), ``spec`` the study's :meth:`SweepConfig.to_json`.
    Each attempt is recorded in ``records/<trial>.json`` with its wall and CPU time [s].
    """
    from ray import tune

    from agents.training.runs import failure_text  # in the trial's worker (SB3)

    cfg = SweepConfig.from_json(spec)
    root = Path(study)
    name = tune.get_context().get_trial_name()
    settings = trial_settings(config, cfg)
    record_path = root / "records" / f"{name}.json"
    record = _read_json(record_path) or {
        "trial": name,
        "algo": settings.algo,
        "seed": settings.seed,
        "hyperparameters": settings.hyperparameters,
        "env_kwargs": settings.env_kwargs,
        "swept": settings.swept,
        "timesteps": cfg.algorithms[settings.algo].timesteps,
        "attempts": [],
    }
    for earlier in record["attempts"]:
        if earlier.get("outcome") == "running":  # its process died without a word (SIGKILL, node loss)
            earlier["outcome"] = "killed"
    attempt: dict[str, Any] = {"started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "outcome": "running"}
    record["attempts"].append(attempt)
    _write_json(record_path, record)
    wall, cpu = time.perf_counter(), time.process_time()

    def close(outcome: str, **extra: Any) -> None:
        attempt.update(
            outcome=outcome,
            wall_time_s=round(time.perf_counter() - wall, 2),
            cpu_time_s=round(time.process_time() - cpu, 2),
            **extra,
        )
        _write_json(record_path, record)

    try:
        final = _train_and_evaluate(settings, cfg, root, name)
    except BaseException as exc:
        close("failed", error=failure_text(exc))
        raise
    record["final"] = final
    close("completed")
    folder = _final_checkpoint(root / "trials" / name)
    try:
        tune.report(final, checkpoint=tune.Checkpoint.from_directory(str(folder)))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# --------------------------------------------------------------------------------------
# driver
# --------------------------------------------------------------------------------------


def _init_ray(address: str | None, cpus: int | None) -> None:
    import ray

    if ray.is_initialized():
        return
    before = None
    if not address:
        # Ray starts its workers at nice 15: next to two busy processes on this 2-core machine
        # the trials got 5 % of a core each. An embedded instance runs them at the driver's
        # priority instead (set RAY_worker_niceness to keep Ray's default).
        os.environ.setdefault("RAY_worker_niceness", "0")

        before = ray_reaper.children_of_self()
    kwargs: dict[str, Any] = {"address": address} if address else {"num_cpus": cpus or os.cpu_count() or 1}
    context = ray.init(log_to_driver=False, **kwargs)
    if before is not None:
        # The embedded instance shares the driver's fate: Ray's agents outlive a SIGKILLed
        # driver (agents.studies.ray_reaper says why), so a reaper ends what ray.init started.
        session = getattr(context, "address_info", {}).get("session_dir")
        ray_reaper.start(before, Path(session) / "logs" / "ray_reaper.log" if session else None)
    url = getattr(context, "dashboard_url", None)
    if url:
        print(f"Ray dashboard: http://{url}" if "://" not in url else f"Ray dashboard: {url}", flush=True)
    else:
        print('Ray dashboard: not available (it needs pip install "ray[default]")', flush=True)


def experiment_path(cfg: SweepConfig, study: Path) -> str:
    """Tune's experiment folder (or URI) of the study: ``<storage_path or STUDY_DIR>/<name>``."""
    storage = cfg.storage_path or str(study.resolve())
    return f"{storage.rstrip('/')}/{cfg.name}"


def tune_statuses(path: str) -> dict[str, str]:
    """``{trial name: Tune status}`` from the newest ``experiment_state-*.json`` of a local
    experiment folder (``PENDING``, ``RUNNING``, ``PAUSED``, ``TERMINATED``, ``ERROR``); empty when
    there is none (an experiment on cloud storage)."""
    states = sorted(Path(path).glob("experiment_state-*.json")) if "://" not in path else []
    if not states:
        return {}
    doc = json.loads(states[-1].read_text())
    out = {}
    for entry in doc.get("trial_data", []):
        trial = json.loads(entry[0])
        out[str(trial.get("custom_trial_name") or trial.get("trial_id"))] = str(trial.get("status"))
    return out


def _tuner(cfg: SweepConfig, study: Path, restore: bool) -> Any:
    from ray import tune

    trainable = tune.with_resources(
        tune.with_parameters(run_trial, study=str(study.resolve()), spec=cfg.to_json()),
        {"cpu": cfg.cpus_per_trial},
    )
    storage = cfg.storage_path or str(study.resolve())
    if restore:
        path = experiment_path(cfg, study)
        if not tune.Tuner.can_restore(path):
            raise ConfigError(f"--resume {study}: no Tune experiment state in {path}")
        return tune.Tuner.restore(path, trainable, resume_unfinished=True, resume_errored=True)
    search_alg = None
    scheduler = None
    if cfg.search_algorithm == "optuna":
        from ray.tune.search.optuna import OptunaSearch

        search_alg = OptunaSearch(seed=cfg.seeds[0])
    if cfg.scheduler is not None:
        from ray.tune.schedulers import ASHAScheduler

        scheduler = ASHAScheduler(
            time_attr="timesteps",
            max_t=max(a.timesteps for a in cfg.algorithms.values()),
            grace_period=cfg.scheduler["grace_period"],
            reduction_factor=cfg.scheduler["reduction_factor"],
        )
    return tune.Tuner(
        trainable,
        param_space=param_space(cfg),
        tune_config=tune.TuneConfig(
            metric=METRIC,
            mode="max",
            search_alg=search_alg,
            scheduler=scheduler,
            num_samples=cfg.num_samples,
            max_concurrent_trials=cfg.max_concurrent_trials,
            trial_name_creator=trial_name,
            trial_dirname_creator=trial_name,
        ),
        run_config=tune.RunConfig(
            name=cfg.name,
            storage_path=storage,
            failure_config=tune.FailureConfig(max_failures=cfg.max_failures),
            checkpoint_config=tune.CheckpointConfig(num_to_keep=2),
            verbose=1,
        ),
    )


def sweep(
    config: str | Path | None = None,
    out: str | Path | None = None,
    resume: str | Path | None = None,
    address: str | None = None,
    cpus: int | None = None,
    report: bool = True,
) -> Path:
    """Run (or, with ``resume``, continue) a study; returns the study folder.

    ``address`` is a Ray cluster (``auto``, ``ray://HOST:10001``); without it an embedded Ray
    instance uses ``cpus`` CPUs (default: every core of this machine). ``report`` writes
    ``report/`` (:func:`agents.studies.report.write_report`) once every trial has ended.
    """
    if (config is None) == (resume is None):
        raise ConfigError("give either --config SWEEP_YML or --resume STUDY_DIR")
    if cpus is not None and (isinstance(cpus, bool) or not isinstance(cpus, int) or cpus < 1):
        raise ConfigError(f"--cpus must be an integer >= 1, got {cpus!r}")
    if resume is not None:
        study = Path(resume)
        if not (study / STUDY_FILE).is_file():
            raise ConfigError(f"--resume {study}: not a study folder (no {STUDY_FILE})")
        cfg = SweepConfig.from_json(json.loads((study / STUDY_FILE).read_text()))
    else:
        assert config is not None
        cfg = load_sweep_config(config)
        study = Path(out) if out is not None else Path("studies") / f"{cfg.name}-{time.strftime('%Y%m%d-%H%M%S')}"
        if (study / STUDY_FILE).exists():
            raise ConfigError(f"--out {study}: already holds a study; pass --resume {study} to continue it")
        study.mkdir(parents=True, exist_ok=True)
        shutil.copy2(cfg.path, study / "sweep.yml")
        _write_json(study / STUDY_FILE, cfg.to_json())
    # every checkpoint forces a snapshot of the experiment state (num_to_keep): wanted here
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    _init_ray(address, cpus)
    print(f"rover-soil sweep: study {study} ({'resuming' if resume else 'starting'})", file=sys.stderr, flush=True)
    grid = _tuner(cfg, study, restore=resume is not None).fit()
    statuses = tune_statuses(experiment_path(cfg, study))
    rows = write_results(study, statuses)
    finished = bool(rows) and len(rows) >= len(grid) and all(row["status"] in ENDED for row in rows)
    if report and finished:
        write_report(study)
    return study


RESULT_COLUMNS = (
    "trial",
    "status",
    "algo",
    "seed",
    "swept",
    "timesteps",
    "eval_success_rate",
    "heldout_success_rate",
    "attempts",
    "wall_time_s",
    "cpu_time_s",
    "error",
)


#: Row statuses of trials that have ended: trained and evaluated, failed after every retry,
#: stopped early by the scheduler.
ENDED = ("TERMINATED", "ERROR", "STOPPED")


def _row_status(record: dict[str, Any], tune_status: str | None) -> str:
    """``TERMINATED`` (trained and evaluated), ``ERROR`` (failed after its retries), ``STOPPED``
    (ended by the ASHA scheduler before its last timestep) or ``UNFINISHED``."""
    if record.get("final"):
        return "TERMINATED"
    if tune_status == "ERROR":
        return "ERROR"
    if tune_status == "TERMINATED":
        return "STOPPED"
    return "UNFINISHED"


def write_results(study: Path, statuses: dict[str, str] | None = None) -> list[dict[str, Any]]:
    """``results.csv`` and ``results.md``: one row per trial of ``records/``, ``statuses`` being
    Tune's (:func:`tune_statuses`); see :func:`_row_status`."""
    statuses = statuses or {}
    rows = []
    for path in sorted((study / "records").glob("*.json")):
        rec = json.loads(path.read_text())
        attempts = rec.get("attempts", [])
        final = rec.get("final") or {}
        rows.append(
            {
                "trial": rec["trial"],
                "status": _row_status(rec, statuses.get(rec["trial"])),
                "algo": rec["algo"],
                "seed": rec["seed"],
                "swept": json.dumps(rec.get("swept", {}), sort_keys=True),
                "timesteps": final.get("timesteps", ""),
                "eval_success_rate": final.get(METRIC, ""),
                "heldout_success_rate": final.get("heldout_success_rate", ""),
                "attempts": len(attempts),
                "wall_time_s": round(sum(a.get("wall_time_s") or 0.0 for a in attempts), 1),
                "cpu_time_s": round(sum(a.get("cpu_time_s") or 0.0 for a in attempts), 1),
                "error": next((a["error"].strip().splitlines()[-1] for a in reversed(attempts) if a.get("error")), ""),
            }
        )
    with (study / "results.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=RESULT_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)

    def cell(value: Any) -> str:
        if isinstance(value, float):
            return f"{value:.3f}"
        return str(value).replace("|", "\\|")

    lines = ["| " + " | ".join(RESULT_COLUMNS) + " |", "|" + "---|" * len(RESULT_COLUMNS)]
    lines += ["| " + " | ".join(cell(row[c]) for c in RESULT_COLUMNS) + " |" for row in rows]
    (study / "results.md").write_text(
        f"Trials of the study {study.name} (attempts: runs of the trial, retries included; times in s).\n\n"
        + "\n".join(lines)
        + "\n"
    )
    return rows


def build_parser() -> argparse.ArgumentParser:
    p = command_parser("sweep", "Multi-seed training and hyperparameter sweeps on Ray Tune.")
    p.add_argument("--config", help="sweep file: a path or a packaged name (sweep)")
    p.add_argument("--out", help="study folder (default studies/<name>-<time>)")
    p.add_argument("--resume", metavar="STUDY_DIR", help="continue the study in this folder")
    p.add_argument("--address", help="Ray cluster: auto, or ray://HOST:10001 (default: an embedded local Ray)")
    p.add_argument("--cpus", type=int, help="CPUs of the embedded Ray (default: every core)")
    p.add_argument("--no-report", action="store_true", help="do not write report/ at the end")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        study = sweep(args.config, args.out, args.resume, args.address, args.cpus, report=not args.no_report)
    except (ConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return BAD_INPUT
    print((study / "results.md").read_text())
    unfinished = [r for r in csv.DictReader((study / "results.csv").open()) if r["status"] == "UNFINISHED"]
    if unfinished:
        print(f"{len(unfinished)} trial(s) unfinished: continue with rover-soil sweep --resume {study}")
        return 130
    print(f"written to {study}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_command('sweep', main))
