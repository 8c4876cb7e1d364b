"""``python -m rover_soil_env.identify PLATE_CSV ...``: the command ``rover-soil identify``
(:mod:`rover_soil_env.identify.cli`), ending quietly when its output is piped into ``head``."""

from __future__ import annotations

from ..extras import quiet_broken_pipe
from .cli import main

if __name__ == "__main__":
    raise SystemExit(quiet_broken_pipe(main))
