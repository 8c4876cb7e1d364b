"""Preloaded by the forkserver of the evaluation's workers (:func:`agents.evaluation.workers.figure_pool`).

Importing this module imports what the workers need: torch (on one thread: small MLPs on 200
observations) and Stable-Baselines3's policies for the trained controllers, ``scipy.stats``
and rliable's bootstrap (arch) for the intervals of the scores, and matplotlib's pyplot, with one small figure drawn
so that the fonts and the mathtext parser are loaded. The forkserver imports it once
(``multiprocessing.set_forkserver_preload``) and every worker it forks starts with all of it in
memory: each worker would otherwise pay about 5 s of CPU for it, on a 2-core machine a third of
the main job. The numba kernels are not loaded here: on a cold cache that would compile them a
second time beside the main process.

In the forkserver itself, the interpreter's exit is cut short (``os._exit`` at exit): its normal
teardown with torch loaded took about a second after the command had ended, and the forkserver
holds the command's standard output and error open until it is gone, so a caller reading them
(a pipe, ``subprocess.communicate``) waited that long after Ctrl-C. It serves forks only and has
nothing to flush.
"""

from __future__ import annotations

import atexit
import os
import sys

import rliable.library  # noqa: F401
import rliable.metrics  # noqa: F401
import scipy.stats  # noqa: F401
import torch

from agents.plots import warm_up
from agents.training import loading  # noqa: F401

torch.set_num_threads(1)
import stable_baselines3.ppo.policies  # noqa: E402, F401
import stable_baselines3.sac.policies  # noqa: E402, F401

warm_up()


def _in_forkserver() -> bool:
    """Whether this module is being imported by multiprocessing's forkserver (its preload)."""
    frame = sys._getframe()
    while frame is not None:
        code = frame.f_code
        if code.co_name == "main" and code.co_filename.endswith(os.path.join("multiprocessing", "forkserver.py")):
            return True
        frame = frame.f_back  # type: ignore[assignment]
    return False


if _in_forkserver():
    atexit.register(os._exit, 0)
