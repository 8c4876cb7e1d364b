"""Where the application's package data lives (configs, tuned parameters, labels, policies)."""

from __future__ import annotations

from pathlib import Path

#: The ``agents`` package folder.
PACKAGE = Path(__file__).resolve().parent
#: Package data: tuned controller parameters and the oracle's shipped labels.
DATA = PACKAGE / "data"
#: The zoo-format configs shipped in the package (``configs/`` of a clone is a copy).
CONFIGS = PACKAGE / "configs"
#: The shipped policies, one run folder each.
POLICIES = PACKAGE / "policies"
#: The oracle's shipped feasibility labels.
ORACLE_LABELS = DATA / "oracle"
