"""Two worker processes that run the trained policies, score the settings and draw the figures."""

from __future__ import annotations

import multiprocessing
import sys
import threading
import warnings
from collections.abc import Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import rover_soil_env  # noqa: F401  (registers the env)
from agents.evaluation.report import draw_figures, figure_jobs
from agents.evaluation.results import Evaluation, scored
from agents.processes import process_pool, stop_pool


def main_reimportable() -> bool:
    """Whether a ``forkserver`` worker can import this process's main module: a module run with
    ``-m``, a script file, or none (``-c``, the interpreter, a notebook); not a script read from
    standard input (``python - < script.py``)."""
    main = sys.modules.get("__main__")
    if getattr(getattr(main, "__spec__", None), "name", None):
        return True
    path = getattr(main, "__file__", None)
    return path is None or Path(path).is_file()


class FigureWorkers:
    """Scores each evaluated setting and draws its figures in two worker processes
    (:func:`figure_pool`) while the next setting is evaluated.

    If the pool breaks (a worker killed, say by the out-of-memory killer), :meth:`collect` warns
    and does the work in this process: the same files, only later.
    """

    def __init__(self, out: Path) -> None:
        self.out = out
        self.pool: ProcessPoolExecutor | None = figure_pool()
        self.scoring: list[Future[Evaluation]] = []
        self.figures: list[Future[Path]] = []

    def submit(self, ev: Evaluation) -> None:
        """Queue the scoring and the figures of ``ev`` (evaluated with ``score=False``)."""
        if self.pool is None:
            return
        try:
            self.scoring.append(self.pool.submit(scored, ev))
            self.figures += [self.pool.submit(draw, **kwargs) for draw, kwargs in figure_jobs(self.out, ev)]
        except BrokenProcessPool:
            self.stop()

    def collect(self, results: Sequence[Evaluation]) -> list[Evaluation]:
        """The scored ``results``, once every figure is drawn."""
        try:
            if self.pool is None:
                raise BrokenProcessPool("stopped")
            done = [future.result() for future in self.scoring]
            for future in self.figures:
                future.result()
        except BrokenProcessPool as exc:
            warnings.warn(f"the figure workers stopped ({exc}); scoring and drawing in this process", stacklevel=2)
            self.stop()
            done = [scored(ev) for ev in results]
            draw_figures(self.out, done)
            return done
        self.pool.shutdown(wait=True)
        self.pool = None
        return done

    def stop(self) -> None:
        """Stop the workers now (Ctrl-C, a failure, a broken pool)."""
        if self.pool is not None:
            stop_pool(self.pool)
            self.pool = None


def figure_pool() -> ProcessPoolExecutor:
    """Two workers that score the settings and draw their figures, started now (the executor
    would start them only when the first job is submitted).

    The forkserver that forks them preloads :mod:`agents.evaluation.worker_preload` (torch, SB3, scipy.stats,
    pyplot, fonts) unless it is running already, so they start with it in memory.
    """

    multiprocessing.set_forkserver_preload(["agents.evaluation.worker_preload"])
    pool = process_pool(2)

    def start() -> None:
        for _ in range(2):
            pool.submit(warm_up_worker)

    # Starting a worker waits for the forkserver's preload (4 s); the evaluation goes on meanwhile.
    threading.Thread(target=start, name="figure-workers", daemon=True).start()
    return pool


def warm_up_worker() -> None:
    """Import what a worker of :func:`figure_pool` needs (nothing to do when it was preloaded)."""
    from agents.evaluation import worker_preload  # noqa: F401
