"""Wall time of the main job, ``rover-soil evaluate`` on its defaults, as a user runs it.

    python -m benchmarks.main_job

Runs the installed command in a fresh process (imports, the numba cache, the policies and the
evaluation of 7 controllers, the oracle replayed, on 200 scenarios and both suspensions included) and reports its wall time next to the
same process doing only its imports, measured in the same run.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 20.0


def _wall(args: list[str], cwd: Path) -> float:
    start = time.perf_counter()
    subprocess.run(args, cwd=cwd, check=True, capture_output=True, text=True)
    return time.perf_counter() - start


def main_job_table(repeats: int = 3) -> str:
    """Markdown table: median wall time of ``rover-soil evaluate`` (defaults) and of the bare imports."""
    tmp = Path(tempfile.mkdtemp(prefix="rover-soil-bench-"))
    try:
        cli = [sys.executable, "-m", "agents.cli", "evaluate", "--no-progress"]
        imports = [sys.executable, "-c", "import agents.evaluate, agents.loading, torch, stable_baselines3"]
        _wall(imports, tmp)  # warm the file cache
        evaluate = [_wall([*cli, "--out", str(tmp / f"ev{k}")], tmp) for k in range(repeats)]
        bare = [_wall(imports, tmp) for _ in range(repeats)]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    ev, imp = statistics.median(evaluate), statistics.median(bare)
    return "\n".join(
        [
            f"`rover-soil evaluate` on defaults (both suspensions, 7 controllers with the oracle x 200 scenarios), fresh process, median of {repeats}.",
            "",
            "| case | wall time [s] | / imports only | target |",
            "|---|---|---|---|",
            f"| rover-soil evaluate | {ev:.1f} | {ev / imp:.1f} | <= {TARGET_S:g} s: {'met' if ev <= TARGET_S else 'missed'} |",
            f"| the same imports only | {imp:.1f} | 1.0 | |",
        ]
    )


if __name__ == "__main__":
    print(main_job_table())
