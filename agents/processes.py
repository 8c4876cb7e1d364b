"""Process pools of the commands: started the same way, stopped at once on Ctrl-C.

The oracle's planner and the evaluation's figure writer run work in ``forkserver`` worker
processes (a clean interpreter each: no state forked from a parent that has torch or threads
loaded). Workers ignore SIGINT and leave it to the parent, which stops them through
:func:`stop_pool` within :data:`STOP_TIMEOUT` per worker, with no traceback from each worker and
no defunct process left.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor

__all__ = ["STOP_TIMEOUT", "available_workers", "ignore_sigint", "process_pool", "stop_pool"]

#: How long the parent waits for a worker to end after telling it to stop [s].
STOP_TIMEOUT = 1.0


def available_workers() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the parent, which stops them (no traceback from each worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A ``forkserver`` pool of ``workers`` processes that ignore SIGINT."""
    ctx = multiprocessing.get_context("forkserver")
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=ignore_sigint)


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel what is queued, terminate the workers, reap them (no defunct processes left)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # the executor has no public handle
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        proc.terminate()
    for proc in processes:
        proc.join(STOP_TIMEOUT)
        if proc.is_alive():
            proc.kill()
            proc.join(STOP_TIMEOUT)
