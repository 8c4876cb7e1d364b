"""Copy trained runs into the package (``agents/policies/<name>/``) and plot their training curves.

    python scripts/ship_policies.py ppo=runs/ppo-main sac=runs/sac-main \
        ppo-undamped=runs/ppo-undamped sac-undamped=runs/sac-undamped
    python scripts/ship_policies.py --plot-only     # redraw the figure from the shipped histories

``ppo`` and ``sac`` are the policies of the damped evaluation setting (damping 0.3),
``ppo-undamped`` and ``sac-undamped`` those of the undamped one (damping 0 with the actuator),
``ppo-levels500`` the PPO of the generalisation split (``configs/ppo_levels.yml``, 500 training
levels) and ``ppo-energy`` the energy-aware PPO (``configs/ppo_energy.yml``); ``ppo-hard``,
``ppo-hard-stack4``, ``recurrent-ppo-hard`` and ``sac-hard`` the learners of the hard-tier study
(``configs/sweep_hard.yml``; ``scripts/pick_study_best.py`` picks each one's trial);
``ppo-impulse`` the PPO trained on the impulse contact model (``configs/ppo_impulse.yml``, the
contact-model cross-evaluation of ``python -m agents.evaluation.contact``). Those are not in the
training-curves figure.
The final model of each run is shipped (not ``best/``; runs trained before ``best/`` kept its
normalisation statistics lack them there). Files are copied as the run wrote them (``model.zip``,
``vecnormalize.npz``, ``config.yml``, ``evaluations.npz``) and the checksums are rewritten.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from agents.files import write_checksums
from agents.plots import training_curves

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "agents" / "policies"
FIGURE = ROOT / "docs" / "figures" / "training_curves.png"
NAMES = (
    "ppo",
    "sac",
    "ppo-undamped",
    "sac-undamped",
    "ppo-levels500",
    "ppo-energy",
    "ppo-hard",
    "ppo-hard-stack4",
    "recurrent-ppo-hard",
    "sac-hard",
    "ppo-impulse",
)
#: The policies of the training-curves figure.
CURVE_NAMES = NAMES[:4]
FILES = ("model.zip", "vecnormalize.npz", "config.yml")


def plot_shipped() -> None:
    """Redraw ``docs/figures/training_curves.png`` from ``agents/policies/<name>/evaluations.npz``."""
    curves = {name.upper(): POLICIES / name / "evaluations.npz" for name in CURVE_NAMES}
    print(training_curves({k: v for k, v in curves.items() if v.is_file()}, FIGURE))


def ship(name: str, run: Path) -> Path:
    if name not in NAMES:
        raise SystemExit(f"error: policy name must be one of {list(NAMES)}, got {name!r}")
    dest = POLICIES / name
    dest.mkdir(parents=True, exist_ok=True)
    for f in FILES:
        if (run / f).is_file():
            shutil.copy2(run / f, dest / f)
    shutil.copy2(run / "evaluations.npz", dest / "evaluations.npz")
    write_checksums(dest)
    print(f"{name}: {dest} from {run} ({sum(f.stat().st_size for f in dest.iterdir()) / 1e3:.0f} kB)")
    return dest


def main(args: list[str]) -> None:
    if args == ["--plot-only"]:
        plot_shipped()
        return
    for pair in args:
        name, _, run = pair.partition("=")
        if not run:
            raise SystemExit(f"error: give NAME=RUN_DIR pairs, got {pair!r}")
        ship(name, Path(run))
    plot_shipped()


if __name__ == "__main__":
    main(sys.argv[1:])
