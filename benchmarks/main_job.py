"""Wall time of the main job, ``rover-soil evaluate`` on its defaults, as a user runs it.

    python -m benchmarks.main_job [--repeats 3] [--cold-repeats 1]

Runs the command in a fresh process in a fresh directory (imports, the numba cache, the
policies and the evaluation of the default controllers, the oracle replayed, on 200 scenarios and both
suspensions), twice over:

- **cold**: an empty numba cache (``NUMBA_CACHE_DIR`` a new folder), so the kernel is compiled
  first, as on a user's first run after ``pip install``;
- **warm**: the cache that the cold run filled, as on every later run.

The oracle-label cache (``ROVER_SOIL_CACHE_DIR``) is a new, empty folder too, so the oracle row
must come from the shipped plans: the benchmark reads each run's ``results.md`` and says whether
both suspensions replayed them. Beside it, the same process doing only its imports, measured in
the same run (these machines are noisy: read the ratio). The CPU column is the command's own
process; its two worker processes (policies, scores, figures) are not in it.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

TARGET_WARM_S = 20.0


def _run(args: list[str], cwd: Path, env: dict[str, str]) -> tuple[float, float]:
    """Wall time and CPU time (user + system) [s] of one command's process.

    The CPU time is what the OS reports for the waited-for child: the evaluation's worker
    processes are children of multiprocessing's forkserver, not of the command, and are not in it.
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return elapsed, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _origins(out: Path) -> list[str]:
    """Where each suspension's oracle came from, read from the run's results.md."""
    lines = [line for line in (out / "results.md").read_text().splitlines() if line.startswith("- Oracle:")]
    return [next((o for o in ("shipped plans", "cached plans") if f"({o}" in line), "planned now") for line in lines]


def main_job_table(repeats: int = 3, cold_repeats: int = 1) -> str:
    """Markdown table: wall time of ``rover-soil evaluate`` (defaults) with a cold and a warm numba cache."""
    tmp = Path(tempfile.mkdtemp(prefix="rover-soil-bench-"))
    try:
        env = dict(os.environ, ROVER_SOIL_CACHE_DIR=str(tmp / "labels-cache"))
        cli = [sys.executable, "-m", "agents.cli", "evaluate", "--no-progress"]
        imports = [
            sys.executable,
            "-c",
            "import agents.evaluation.evaluate, agents.training.loading, torch, stable_baselines3",
        ]
        _run(imports, tmp, env)  # warm the file cache
        cold: list[tuple[float, float]] = []
        origins: list[str] = []
        for k in range(cold_repeats):
            cold_env = dict(env, NUMBA_CACHE_DIR=str(tmp / f"numba-cold-{k}"))
            cold.append(_run([*cli, "--out", str(tmp / f"cold{k}")], tmp, cold_env))
            origins += _origins(tmp / f"cold{k}")
        warm_env = dict(env, NUMBA_CACHE_DIR=str(tmp / "numba-cold-0"))
        warm = []
        for k in range(repeats):
            warm.append(_run([*cli, "--out", str(tmp / f"warm{k}")], tmp, warm_env))
            origins += _origins(tmp / f"warm{k}")
        bare = [_run(imports, tmp, warm_env) for _ in range(repeats)]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    def median(runs: list[tuple[float, float]]) -> tuple[float, float]:
        return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)

    (c, c_cpu), (w, w_cpu), (imp, imp_cpu) = median(cold), median(warm), median(bare)
    shipped = sum(o == "shipped plans" for o in origins)
    verdict = "met" if w <= TARGET_WARM_S else "missed"
    return "\n".join(
        [
            "`rover-soil evaluate` on defaults (both suspensions, the default controllers with the oracle x 200 scenarios), "
            f"fresh process in a fresh directory; cold: empty numba cache (median of {cold_repeats}), "
            f"warm: the cache the cold run filled (median of {repeats}).",
            "",
            "| case | wall time [s] | CPU time, main process [s] | wall / imports only | target |",
            "|---|---|---|---|---|",
            f"| rover-soil evaluate, cold numba cache | {c:.1f} | {c_cpu:.1f} | {c / imp:.1f} | |",
            f"| rover-soil evaluate, warm numba cache | {w:.1f} | {w_cpu:.1f} | {w / imp:.1f} "
            f"| <= {TARGET_WARM_S:g} s (wall): {verdict} |",
            f"| the same imports only | {imp:.1f} | {imp_cpu:.1f} | 1.0 | |",
            "",
            "Each run's wall time [s]: cold "
            + ", ".join(f"{r[0]:.1f}" for r in cold)
            + "; warm "
            + ", ".join(f"{r[0]:.1f}" for r in warm)
            + ".",
            "",
            f"Load average at the end: {os.getloadavg()[0]:.2f}.",
            "",
            f"Oracle rows replayed from the shipped plans: {shipped} of {len(origins)} (both suspensions, every run).",
        ]
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Wall time of `rover-soil evaluate` on defaults, cold and warm.")
    parser.add_argument("--repeats", type=int, default=3, help="warm-cache runs (the median is reported)")
    parser.add_argument("--cold-repeats", type=int, default=1, help="cold-cache runs, each with a new empty cache")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.cold_repeats < 1:
        parser.error("--repeats and --cold-repeats must be >= 1")
    print(main_job_table(args.repeats, args.cold_repeats))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
