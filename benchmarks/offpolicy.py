"""Off-policy learners side by side: held-out success against training wall time (issue 23).

    python -m benchmarks.offpolicy [--algos sac sbx-sac ...] [--seeds 0 1 2] [--steps 60000]
                                   [--every 5000] [--config sac_fast] [--out results/offpolicy.md]

Each learner trains on the native vector env with one config's hyperparameters (default
``configs/sac_fast.yml``; CrossQ, which has no target network, drops ``tau`` and uses its own
critic widths), one torch thread, and is evaluated every ``--every`` steps on the held-out set of
``rover-soil evaluate`` (200 scenarios, seed 2024, damping 0.3), with the clock stopped while it
evaluates. Prints one line per evaluation on stderr and writes a Markdown table: for each
learner and seed, the training time and steps to the first evaluation at or above 93 %, the
best and the final held-out success, and the time per environment step.

Learners: ``sac`` (SB3), ``tqc`` and ``crossq`` (sb3-contrib), ``sbx-sac``, ``sbx-tqc`` and
``sbx-crossq`` (SBX, JAX; the ``jax`` extra). This measures the learners; shipping one is
``rover-soil train --algo`` with its config (``configs/sbx_sac_fast.yml``), which
``python -m benchmarks.run --training-run`` times end to end.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

LEARNERS = {
    "sac": ("stable_baselines3", "SAC"),
    "tqc": ("sb3_contrib", "TQC"),
    "crossq": ("sb3_contrib", "CrossQ"),
    "sbx-sac": ("sbx", "SAC"),
    "sbx-tqc": ("sbx", "TQC"),
    "sbx-crossq": ("sbx", "CrossQ"),
}
TARGET = 0.93


def hyperparameters(algo: str, config: str) -> tuple[int, dict[str, Any]]:
    """``(n_envs, constructor arguments)`` of ``config`` for ``algo``."""
    from agents.training.config import load_train_config

    cfg = load_train_config(config, "sac")
    kwargs = {**cfg.algo_kwargs, "policy_kwargs": dict(cfg.policy_kwargs)}
    if algo.endswith("crossq"):  # no target network; wider critics, as CrossQ's paper uses
        kwargs.pop("tau", None)
        arch = kwargs["policy_kwargs"].get("net_arch", [256, 256])
        kwargs["policy_kwargs"]["net_arch"] = {"pi": list(arch), "qf": [2 * w for w in arch]}
    if algo.startswith("sbx"):
        kwargs["policy_kwargs"].pop("activation_fn", None)
    return cfg.n_envs, kwargs


def measure(algo: str, seed: int, steps: int, every: int, config: str) -> list[tuple[float, int, float]]:
    """``[(training seconds, steps, held-out success)]`` every ``every`` steps of one run."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from benchmarks.run import held_out_rate
    from rover_soil_env.sb3 import make_native_vec_env

    torch.set_num_threads(1)
    module, name = LEARNERS[algo]
    cls = getattr(importlib.import_module(module), name)
    n_envs, kwargs = hyperparameters(algo, config)
    venv = VecNormalize(make_native_vec_env(n_envs, seed=seed), norm_obs=True, norm_reward=False)
    model = cls("MlpPolicy", venv, seed=seed, verbose=0, device="cpu", **kwargs)
    rows: list[tuple[float, int, float]] = []

    class HeldOut(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.start, self.paused, self.next = time.perf_counter(), 0.0, every

        def _on_step(self) -> bool:
            if self.num_timesteps < self.next:
                return True
            self.next += every
            clock = time.perf_counter() - self.start - self.paused
            pause = time.perf_counter()

            def act(obs: np.ndarray) -> np.ndarray:
                return model.predict(venv.normalize_obs(obs), deterministic=True)[0].reshape(-1)

            success = held_out_rate(act)
            self.paused += time.perf_counter() - pause
            rows.append((clock, self.num_timesteps, success))
            print(
                f"{algo} seed {seed}: {clock:6.1f} s {self.num_timesteps:7,d} steps held-out {success:.3f}",
                file=sys.stderr,
            )
            return True

    model.learn(steps, callback=HeldOut())
    return rows


def table(results: dict[tuple[str, int], list[tuple[float, int, float]]]) -> str:
    lines = [
        f"| learner | seed | first >= {100 * TARGET:.0f} % held-out [s] (steps) | best | final | steps | training [s] | ms per env step |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (algo, seed), rows in results.items():
        hit = next(((t, n) for t, n, v in rows if v >= TARGET - 1e-9), None)
        t_end, n_end, v_end = rows[-1]
        lines.append(
            f"| {algo} | {seed} | {f'{hit[0]:.0f} ({hit[1]:,})' if hit else 'not reached'} | "
            f"{100 * max(v for *_, v in rows):.1f} % | {100 * v_end:.1f} % | {n_end:,} | {t_end:.0f} | "
            f"{1e3 * t_end / n_end:.2f} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.offpolicy", description=__doc__.split("\n\n")[0])
    p.add_argument("--algos", nargs="+", default=list(LEARNERS), choices=list(LEARNERS))
    p.add_argument("--seeds", nargs="+", type=int, default=[0])
    p.add_argument("--steps", type=int, default=60_000)
    p.add_argument("--every", type=int, default=5_000)
    p.add_argument("--config", default="sac_fast", help="the zoo config whose hyperparameters every learner uses")
    p.add_argument("--out", default="results/offpolicy.md")
    args = p.parse_args(argv)
    results = {(a, s): measure(a, s, args.steps, args.every, args.config) for a in args.algos for s in args.seeds}
    text = table(results)
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
