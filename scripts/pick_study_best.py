"""The trial of each configuration of a study to ship: the best on the training distribution.

    python scripts/pick_study_best.py studies/hard

For each configuration (algorithm and swept values) of the finished trials, the trial whose
last three intermediate evaluations (``evaluations.npz``: deterministic episodes of the training
distribution, what Tune saw) have the highest mean success, ties to the lower seed. The held-out
results are printed next to it but never used to choose: the held-out set stays a test set.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from agents.studies.report import configurations, load_trials

#: Intermediate evaluations averaged per trial (each of 50 episodes: one alone is noisy).
LAST = 3


def training_score(run: Path) -> float:
    """Mean success of the last :data:`LAST` evaluations of ``run`` (its ``evaluations.npz``)."""
    with np.load(run / "evaluations.npz", allow_pickle=False) as ev:
        return float(np.mean(ev["successes"][-LAST:]))


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        raise SystemExit("usage: python scripts/pick_study_best.py STUDY_DIR")
    study = Path(argv[0])
    for cfg in configurations(study, load_trials(study)):
        scores = [training_score(study / "trials" / t) for t in cfg.trials]
        best = int(np.argmax(scores))  # the first maximum: the lowest seed among ties
        print(f"{cfg.label}: ship {study / 'trials' / cfg.trials[best]} (seed {cfg.seeds[best]})")
        for t, s, score, held in zip(cfg.trials, cfg.seeds, scores, cfg.heldout):
            mark = "*" if t == cfg.trials[best] else " "
            print(f"  {mark} seed {s}: training-distribution success {score:.3f}, held-out {held:.3f} ({t})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
