"""Preloaded by the forkserver of the evaluation's figure workers (:func:`agents.evaluate.figure_pool`).

Importing this module imports ``scipy.stats`` (the bootstrap intervals of the scores) and
matplotlib's pyplot and draws one small figure with text and mathtext, so that the fonts and the
mathtext parser are loaded. The forkserver imports it once (``multiprocessing.set_forkserver_preload``)
and every worker it forks starts with all of that in memory: each worker would otherwise pay
about 2.5 s of CPU for it, on a 2-core machine a sixth of the main job.
"""

from __future__ import annotations

import scipy.stats  # noqa: F401

from .plots import warm_up

warm_up()
