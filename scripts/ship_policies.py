"""Copy trained runs into the package (agents/policies/<algo>/) and plot their training curves.

python scripts/ship_policies.py runs/ppo-main runs/sac-main
python scripts/ship_policies.py --plot-only     # redraw the figure from the shipped evaluations.npz
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import yaml

from agents.plots import training_curves

ROOT = Path(__file__).resolve().parents[1]


FIGURE = ROOT / "docs" / "figures" / "training_curves.png"


def plot_shipped() -> None:
    """Redraw ``docs/figures/training_curves.png`` from ``agents/policies/<algo>/evaluations.npz`` (nothing copied)."""
    curves = {algo.upper(): ROOT / "agents" / "policies" / algo / "evaluations.npz" for algo in ("ppo", "sac")}
    print(training_curves({k: v for k, v in curves.items() if v.is_file()}, FIGURE))


def main(runs: list[str]) -> None:
    if runs == ["--plot-only"]:
        plot_shipped()
        return
    curves = {}
    for run in map(Path, runs):
        cfg = yaml.safe_load((run / "config.yml").read_text())
        algo = cfg["algo"]
        dest = ROOT / "agents" / "policies" / algo
        dest.mkdir(parents=True, exist_ok=True)
        for name in ("model.zip", "vecnormalize.pkl", "config.yml"):
            if (run / name).is_file():
                shutil.copy2(run / name, dest / name)
        shutil.copy2(run / "evaluations.npz", dest / "evaluations.npz")
        curves[algo.upper()] = run / "evaluations.npz"
        print(f"{algo}: {dest} ({sum(f.stat().st_size for f in dest.iterdir()) / 1e3:.0f} kB)")
    training_curves(curves, FIGURE)


if __name__ == "__main__":
    main(sys.argv[1:])
