"""Run folders of ``rover-soil train``: status, resumable state, evaluation history, signals.

A run folder is usable as long as its ``status.json`` says ``completed`` or ``interrupted``:

* ``running`` while training (a folder left in this state was killed without a chance to save);
* ``completed`` after the last step;
* ``interrupted`` after SIGINT or SIGTERM: the model, normalisation, config, evaluation history
  (and, if requested, the SAC replay buffer) were saved and ``--resume`` continues;
* ``failed`` with the error, after an exception (the folder is kept for inspection).

Every file is written atomically (a temporary file, then a rename), so an interruption never
leaves half a file. Checkpoints (``checkpoints/<steps>/``) are complete run folders themselves:
``--resume`` falls back to the latest one when the run's own model is missing.
"""

from __future__ import annotations

import json
import shutil
import signal
import threading
import time
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from rover_soil_env.files import dump_yaml

from .loading import (
    NORM_FILE,
    atomic_save,
    atomic_write_text,
    read_status,
    save_normalization,
    write_checksums,
)

__all__ = [
    "RUN_FILES",
    "EvalHistory",
    "RunCheckpoint",
    "StopOnSignal",
    "clear_run",
    "latest_checkpoint",
    "looks_like_run",
    "read_status",
    "resume_source",
    "run_budget",
    "save_replay_buffer",
    "load_replay_buffer",
    "save_state",
    "stop_on_signals",
    "write_status",
]

STATUS = "status.json"
#: The best model of a run, ``best/best_model.zip`` (as SB3's ``EvalCallback`` names it).
BEST_MODEL = "best_model.zip"
#: Files and folders a run consists of (``--force`` removes these, nothing else).
RUN_FILES = (
    "model.zip",
    "config.yml",
    STATUS,
    "checksums.json",
    "vecnormalize.npz",
    "vecnormalize.pkl",
    "evaluations.npz",
    "replay_buffer.npz",
    "training_curves.png",
    "best",
    "checkpoints",
    "tb",
)


def write_status(run: Path, state: str, **extra: Any) -> None:
    """Record the run's state (``running``, ``completed``, ``interrupted``, ``failed``)."""
    doc = {"state": state, "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **extra}
    atomic_write_text(run / STATUS, json.dumps(doc, indent=2) + "\n")


def looks_like_run(path: Path) -> bool:
    """True when ``path`` holds files of a run or of evaluation results."""
    return path.is_dir() and any((path / name).exists() for name in (*RUN_FILES, "results.md", "results.csv"))


def clear_run(path: Path) -> None:
    """Remove the run files of ``path`` (``--force``); other files are left alone."""
    for name in RUN_FILES:
        target = path / name
        if target.is_dir():
            shutil.rmtree(target)
        elif target.exists():
            target.unlink()


def latest_checkpoint(run: Path) -> Path | None:
    """The newest complete checkpoint folder ``run/checkpoints/<steps>/`` (by step count)."""
    folder = run / "checkpoints"
    if not folder.is_dir():
        return None
    done = [p for p in folder.iterdir() if p.is_dir() and p.name.isdigit() and (p / "model.zip").is_file()]
    return max(done, key=lambda p: int(p.name)) if done else None


def run_budget(config_doc: dict[str, Any]) -> int | None:
    """The total timesteps a run was started (or last resumed) with: the ``timesteps`` of the last
    session in its ``config.yml`` ``history``; None for a document without one."""
    history = config_doc.get("history")
    if isinstance(history, list) and history and isinstance(history[-1], dict):
        total = history[-1].get("timesteps")
        if isinstance(total, int) and not isinstance(total, bool) and total > 0:
            return total
    return None


def resume_source(run: Path) -> Path | None:
    """The folder ``--resume run`` continues from: ``run`` itself when it holds a saved model and
    config and was not left ``running`` or ``failed``, else its latest checkpoint (else ``run``
    with a model, else None)."""
    status = read_status(run)
    source = run if (run / "model.zip").is_file() and (run / "config.yml").is_file() else None
    if source is None or status.get("state") in ("running", "failed"):
        source = latest_checkpoint(run) or source
    return source


# --------------------------------------------------------------------------------------
# state
# --------------------------------------------------------------------------------------


_REPLAY_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def save_replay_buffer(path: Path, model: Any) -> Path | None:
    """The SAC replay buffer as ``.npz`` arrays (no pickle); None for a model without one."""
    buf = getattr(model, "replay_buffer", None)
    if buf is None:
        return None
    arrays = {k: getattr(buf, k) for k in _REPLAY_FIELDS if getattr(buf, k, None) is not None}
    arrays["pos"] = np.asarray(buf.pos)
    arrays["full"] = np.asarray(buf.full)
    return atomic_save(path, lambda tmp: np.savez(tmp, **arrays))  # type: ignore[arg-type]


def load_replay_buffer(path: Path, model: Any) -> bool:
    """Restore a replay buffer saved by :func:`save_replay_buffer` (shapes must match)."""
    buf = getattr(model, "replay_buffer", None)
    if buf is None or not path.is_file():
        return False
    with np.load(path, allow_pickle=False) as data:
        for key in _REPLAY_FIELDS:
            if key in data.files:
                target = getattr(buf, key)
                if target is None or target.shape != data[key].shape:
                    raise ValueError(
                        f"{path}: {key} of shape {data[key].shape}, the buffer has {getattr(target, 'shape', None)}"
                    )
                target[...] = data[key]
        buf.pos = int(data["pos"])
        buf.full = bool(data["full"])
    return True


def save_state(run: Path, model: Any, config_doc: dict[str, Any], replay_buffer: bool = False) -> None:
    """Everything ``--resume`` needs, atomically: model, normalisation, config, checksums."""

    run.mkdir(parents=True, exist_ok=True)
    atomic_save(run / "model.zip", lambda tmp: model.save(tmp))
    vn = model.get_vec_normalize_env()
    if vn is not None:
        save_normalization(run / "vecnormalize.npz", vn)
    if replay_buffer:
        save_replay_buffer(run / "replay_buffer.npz", model)
    atomic_write_text(run / "config.yml", dump_yaml(config_doc))
    write_checksums(run)


# --------------------------------------------------------------------------------------
# callbacks
# --------------------------------------------------------------------------------------


class EvalHistory(EvalCallback):
    """``EvalCallback`` that continues an existing ``evaluations.npz`` and writes it atomically.

    Whenever it saves a new best model (``best_model_save_path``, ``best/``), it saves next to
    ``best_model.zip`` what loading it needs: the training env's normalisation statistics of that
    moment (``vecnormalize.npz``, the statistics the evaluation used), ``config.yml``
    (``config_doc(steps)``) and ``checksums.json``, so ``best/`` is a model folder of its own.
    """

    def __init__(self, eval_env: Any, run: Path, config_doc: Any = None, **kwargs: Any) -> None:
        self.run = run
        self.config_doc = config_doc
        super().__init__(eval_env, log_path=str(run / ".evaluations"), **kwargs)
        self.staged = run / ".evaluations.npz"  # np.savez writes here; renamed when complete
        self.log_path = str(self.staged)
        previous = run / "evaluations.npz"
        if previous.is_file():
            with np.load(previous, allow_pickle=False) as ev:
                self.evaluations_timesteps = [int(t) for t in ev["timesteps"]]
                self.evaluations_results = [list(r) for r in ev["results"]]
                self.evaluations_length = [list(r) for r in ev["ep_lengths"]]
                if "successes" in ev.files:
                    self.evaluations_successes = [list(s) for s in ev["successes"]]

    def _on_step(self) -> bool:
        best = self.best_mean_reward
        keep_going = bool(super()._on_step())
        if self.best_model_save_path is not None and self.best_mean_reward > best:  # best_model.zip just saved
            self._save_with_best(Path(self.best_model_save_path))
        if self.staged.is_file():
            self.staged.replace(self.run / "evaluations.npz")
        return keep_going

    def _save_with_best(self, folder: Path) -> None:

        vn = self.model.get_vec_normalize_env()
        if vn is not None:
            save_normalization(folder / NORM_FILE, vn)
        else:
            (folder / NORM_FILE).unlink(missing_ok=True)
        if self.config_doc is not None:
            doc = self.config_doc(self.num_timesteps)
            atomic_write_text(folder / "config.yml", dump_yaml(doc))
        write_checksums(folder, (BEST_MODEL, NORM_FILE, "config.yml"))


class RunCheckpoint(BaseCallback):
    """Every ``save_freq`` calls, a complete resumable run folder ``checkpoints/<steps>/``."""

    def __init__(self, run: Path, save_freq: int, config_doc: Any, replay_buffer: bool = False) -> None:
        super().__init__()
        self.run, self.save_freq, self.config_doc, self.replay_buffer = run, save_freq, config_doc, replay_buffer

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            folder = self.run / "checkpoints" / str(int(self.num_timesteps))
            save_state(folder, self.model, self.config_doc(self.num_timesteps), self.replay_buffer)
            if (self.run / "evaluations.npz").is_file():
                shutil.copy2(self.run / "evaluations.npz", folder / "evaluations.npz")
            write_status(folder, "interrupted", timesteps=int(self.num_timesteps), note="checkpoint")
        return True


class StopOnSignal(BaseCallback):
    """Ends ``learn()`` at the next step once :func:`stop_on_signals` has caught a signal."""

    def __init__(self) -> None:
        super().__init__()
        self.signal: int | None = None

    def _on_step(self) -> bool:
        return self.signal is None


@contextmanager
def stop_on_signals(stopper: StopOnSignal) -> Iterator[None]:
    """SIGINT or SIGTERM asks ``stopper`` to end training cleanly; a second one interrupts at once.

    Python delivers signals to the main thread only: in any other thread (a Ray Tune function
    trainable runs in one) nothing is installed and the host process handles signals.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        if stopper.signal is not None:
            raise KeyboardInterrupt
        stopper.signal = signum
        print(f"\nsignal {signal.Signals(signum).name}: saving a resumable state (send it again to abort)", flush=True)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def failure_text(exc: BaseException) -> str:
    """One-line error plus the last frames, for ``status.json``."""
    tb = traceback.format_exception(type(exc), exc, exc.__traceback__)
    return "".join(tb[-3:]).strip()
