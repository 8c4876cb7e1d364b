"""A run folder's files and its ``status.json`` (``running``, ``completed``, ``interrupted``, ``failed``)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from agents.files import atomic_write_text

STATUS = "status.json"
#: Files and folders a run consists of (``--force`` removes these, nothing else).
RUN_FILES = (
    "model.zip",
    "config.yml",
    STATUS,
    "checksums.json",
    "vecnormalize.npz",
    "vecnormalize.pkl",
    "actor.npz",
    "evaluations.npz",
    "replay_buffer.npz",
    "training_curves.png",
    "best",
    "checkpoints",
    "tb",
)


def looks_like_run(path: Path) -> bool:
    """True when ``path`` holds files of a run or of evaluation results."""
    return path.is_dir() and any((path / name).exists() for name in (*RUN_FILES, "results.md", "results.csv"))


def read_status(run: str | Path) -> dict[str, Any]:
    """The run's ``status.json`` (written by :mod:`agents.training.runs`), ``{}`` without one (older or RL-Zoo runs)."""
    path = Path(run) / STATUS
    if not path.is_file():
        return {}
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError:
        return {"state": "unknown"}
    return doc if isinstance(doc, dict) else {"state": "unknown"}


def write_status(run: Path, state: str, **extra: Any) -> None:
    """Record the run's state (``running``, ``completed``, ``interrupted``, ``failed``)."""
    doc = {"state": state, "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **extra}
    atomic_write_text(run / STATUS, json.dumps(doc, indent=2) + "\n")
