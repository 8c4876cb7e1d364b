"""Preloaded by the forkserver of the evaluation's workers (:func:`agents.evaluate.figure_pool`).

Importing this module imports what the workers need: torch (on one thread: small MLPs on 200
observations) and Stable-Baselines3's policies for the trained controllers, ``scipy.stats``
for the bootstrap intervals of the scores, and matplotlib's pyplot, with one small figure drawn
so that the fonts and the mathtext parser are loaded. The forkserver imports it once
(``multiprocessing.set_forkserver_preload``) and every worker it forks starts with all of it in
memory: each worker would otherwise pay about 5 s of CPU for it, on a 2-core machine a third of
the main job. The numba kernels are not loaded here: on a cold cache that would compile them a
second time beside the main process.
"""

from __future__ import annotations

import scipy.stats  # noqa: F401
import torch

from . import controllers, loading  # noqa: F401
from .plots import warm_up

torch.set_num_threads(1)
import stable_baselines3.ppo.policies  # noqa: E402, F401
import stable_baselines3.sac.policies  # noqa: E402, F401

warm_up()
