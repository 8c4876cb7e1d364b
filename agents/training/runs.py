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
import os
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

from agents.algorithms import is_jax_model
from agents.files import CHECKSUMMED, atomic_save, atomic_write_text, verify_checksums, write_checksums
from agents.training.actors import ACTOR_FILE, save_actor
from agents.training.normalization import NORM_FILE, save_normalization
from agents.training.schema import ConfigError
from agents.training.status import RUN_FILES, looks_like_run, read_status, write_status
from rover_soil_env.files import dump_yaml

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

#: The best model of a run, ``best/best_model.zip`` (as SB3's ``EvalCallback`` names it).
BEST_MODEL = "best_model.zip"


class RunLock:
    """An OS file lock on a run folder while a process writes it (``filelock``).

    The lock file sits beside the folder, ``<parent>/.<name>.lock``, so ``--force`` clearing the
    folder cannot remove it, and ``<parent>/.<name>.owner`` names the process that holds it. A
    second writer, ``--force`` or ``--resume`` on a live run is refused, naming that process.
    The OS releases the lock when the process dies, however it dies.
    """

    def __init__(self, run: Path) -> None:
        from filelock import FileLock

        self.run = Path(run)
        self.run.parent.mkdir(parents=True, exist_ok=True)
        self.owner = self.run.parent / f".{self.run.name}.owner"
        self._lock = FileLock(str(self.run.parent / f".{self.run.name}.lock"), timeout=0)

    def acquire(self) -> RunLock:
        """Take the lock, or raise ``ConfigError`` naming the process that has it."""
        from filelock import Timeout

        try:
            self._lock.acquire()
        except Timeout:
            try:
                holder = json.loads(self.owner.read_text())
                who = f"process {int(holder['pid'])} (since {holder.get('since', '?')})"
            except (OSError, ValueError, KeyError, TypeError):
                who = "another process"
            raise ConfigError(
                f"run folder {self.run} is in use by {who}: wait for it to end or stop it first "
                "(a second writer, --force or --resume on a live run would destroy its files)"
            ) from None
        atomic_write_text(self.owner, json.dumps({"pid": os.getpid(), "since": time.strftime("%Y-%m-%dT%H:%M:%S")}))
        return self

    def release(self) -> None:
        """Give the lock back (the owner file is removed first)."""
        if self._lock.is_locked:
            self.owner.unlink(missing_ok=True)
            self._lock.release()

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def clear_run(path: Path) -> None:
    """Remove the run files of ``path`` (``--force``); other files are left alone."""
    for name in RUN_FILES:
        target = path / name
        if target.is_dir():
            shutil.rmtree(target)
        elif target.exists():
            target.unlink()


#: Written last into a checkpoint folder, before it is renamed into place: the checkpoint is complete.
COMPLETE_MARKER = "COMPLETE"


def checkpoint_complete(folder: Path) -> bool:
    """True for a checkpoint that holds a whole resumable state.

    A checkpoint is written in ``checkpoints/.partial-<steps>-<pid>/``, gets
    :data:`COMPLETE_MARKER` last and is then renamed to ``checkpoints/<steps>/``, so a kill at
    any moment leaves either a complete folder or a ``.partial-*`` one, which is ignored. A
    folder of an older version (written in place, no marker) counts as complete when its
    ``checksums.json``, written after the model, the statistics and the config, verifies.
    """
    if (folder / COMPLETE_MARKER).is_file():
        return True
    if not (folder / "checksums.json").is_file() or not (folder / "config.yml").is_file():
        return False
    try:
        return verify_checksums(folder, required=True)
    except ValueError:
        return False


def latest_checkpoint(run: Path) -> Path | None:
    """The newest complete checkpoint ``run/checkpoints/<steps>/`` (by step count; see :func:`checkpoint_complete`)."""
    folder = run / "checkpoints"
    if not folder.is_dir():
        return None
    done = [p for p in folder.iterdir() if p.is_dir() and p.name.isdigit() and checkpoint_complete(p)]
    return max(done, key=lambda p: int(p.name)) if done else None


def save_checkpoint(run: Path, model: Any, config_doc: dict[str, Any], replay_buffer: bool = False) -> Path:
    """``run/checkpoints/<steps>/``: the state, the evaluation history and a status, as one unit.

    Everything goes into a ``.partial-*`` folder first; :data:`COMPLETE_MARKER` is written last
    and the folder renamed into place (an existing one of the same step is replaced).
    """
    steps = int(model.num_timesteps)
    root = run / "checkpoints"
    root.mkdir(parents=True, exist_ok=True)
    partial = root / f".partial-{steps}-{os.getpid()}"
    if partial.exists():
        shutil.rmtree(partial)
    save_state(partial, model, config_doc, replay_buffer)
    if (run / "evaluations.npz").is_file():
        shutil.copy2(run / "evaluations.npz", partial / "evaluations.npz")
    write_status(partial, "interrupted", timesteps=steps, note="checkpoint")
    atomic_write_text(partial / COMPLETE_MARKER, json.dumps({"timesteps": steps}) + "\n")
    final = root / str(steps)
    if final.exists():
        shutil.rmtree(final)
    os.replace(partial, final)
    return final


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
    _save_actor_if_jax(run, model)
    vn = model.get_vec_normalize_env()
    if vn is not None:
        save_normalization(run / "vecnormalize.npz", vn)
    if replay_buffer:
        save_replay_buffer(run / "replay_buffer.npz", model)
    atomic_write_text(run / "config.yml", dump_yaml(config_doc))
    write_checksums(run, (*CHECKSUMMED, ACTOR_FILE))


def _save_actor_if_jax(folder: Path, model: Any) -> None:
    """``actor.npz`` beside the model of a JAX learner (SBX), which pickles its networks in ``model.zip``."""
    if is_jax_model(model):
        save_actor(folder / ACTOR_FILE, model)


# --------------------------------------------------------------------------------------
# callbacks
# --------------------------------------------------------------------------------------


class _PaddedRows(list):  # type: ignore[type-arg]
    """Rows of an evaluation history, each padded with NaN to ``width`` episodes.

    A resumed run evaluated with another episode count than before still writes one
    rectangular ``evaluations.npz`` (readers take ``nanmean`` over episodes).
    """

    def __init__(self, width: int, rows: Any) -> None:
        super().__init__()
        self.width = width
        for row in rows:
            self.append(row)

    def append(self, row: Any) -> None:
        values = [float(v) for v in row]
        super().append(values + [float("nan")] * (self.width - len(values)))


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
                width = max(self.n_eval_episodes, ev["results"].shape[1] if ev["results"].ndim == 2 else 0)
                self.evaluations_timesteps = [int(t) for t in ev["timesteps"]]
                self.evaluations_results = _PaddedRows(width, ev["results"])
                self.evaluations_length = _PaddedRows(width, ev["ep_lengths"])
                if "successes" in ev.files:
                    self.evaluations_successes = _PaddedRows(width, ev["successes"])
                if len(ev["results"]):  # a resumed run keeps its best: only a better model replaces best/
                    self.best_mean_reward = float(np.nanmax(np.nanmean(np.asarray(ev["results"], dtype=float), axis=1)))

    def _on_step(self) -> bool:
        best = self.best_mean_reward
        keep_going = bool(super()._on_step())
        if self.best_model_save_path is not None and self.best_mean_reward > best:  # best_model.zip just saved
            self._save_with_best(Path(self.best_model_save_path))
        if self.staged.is_file():
            self.staged.replace(self.run / "evaluations.npz")
        return keep_going

    def _save_with_best(self, folder: Path) -> None:
        _save_actor_if_jax(folder, self.model)
        vn = self.model.get_vec_normalize_env()
        if vn is not None:
            save_normalization(folder / NORM_FILE, vn)
        else:
            (folder / NORM_FILE).unlink(missing_ok=True)
        if self.config_doc is not None:
            doc = self.config_doc(self.num_timesteps)
            atomic_write_text(folder / "config.yml", dump_yaml(doc))
        write_checksums(folder, (BEST_MODEL, NORM_FILE, "config.yml", ACTOR_FILE))


class RunCheckpoint(BaseCallback):
    """Every ``save_freq`` calls, a complete resumable run folder ``checkpoints/<steps>/``."""

    def __init__(self, run: Path, save_freq: int, config_doc: Any, replay_buffer: bool = False) -> None:
        super().__init__()
        self.run, self.save_freq, self.config_doc, self.replay_buffer = run, save_freq, config_doc, replay_buffer

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            save_checkpoint(self.run, self.model, self.config_doc(self.num_timesteps), self.replay_buffer)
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
