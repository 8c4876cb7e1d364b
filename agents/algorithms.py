"""The learners ``rover-soil train --algo`` accepts, defined once.

Each entry names the class that trains it and the package it comes from:

* ``ppo``, ``sac``: Stable-Baselines3 (torch), the ``rl`` extra;
* ``tqc``, ``crossq``: sb3-contrib (torch), also the ``rl`` extra;
* ``recurrent-ppo``: sb3-contrib's ``RecurrentPPO`` (PPO with an LSTM policy, ``MlpLstmPolicy``):
  a learner with memory, which can infer the hidden soil and rover from what it has seen
  (issue 22); its policy carries the LSTM state from one control period to the next;
* ``sbx-sac``: SAC of SBX (``sbx-rl``, JAX), the ``jax`` extra. Its updates cost about half of
  SB3's on a CPU (``python -m benchmarks.offpolicy``), which makes it the learner that trains to
  the 93 % held-out target in 3 minutes (issue 23, ``configs/sbx_sac_fast.yml``).

The torch learners' archives are read without unpickling (:mod:`agents.training.loading`:
weights from ``.pth`` entries with ``torch.load(weights_only=True)``). SBX pickles its networks
inside ``model.zip``, so its runs also keep the actor as plain arrays (:mod:`agents.training.actors`),
which is what evaluation loads.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, TypeGuard

__all__ = ["ALGORITHMS", "ALGOS", "Algorithm", "algo_class", "is_algo", "is_jax_model"]


@dataclass(frozen=True)
class Algorithm:
    """One learner: its ``--algo`` name, the module and class that train it, and its kind.

    ``critic_head`` is the key of the critic's layers in a ``net_arch`` dict (``vf`` for PPO's
    value function, ``qf`` for the Q-functions of the off-policy learners); ``framework`` is
    ``"torch"`` or ``"jax"``; ``extra`` the pip extra that installs it; ``policy`` the name of its
    policy class for a vector observation (a config's ``policy`` key); ``recurrent``: the policy
    has a state (an LSTM's) that acting carries over.
    """

    name: str
    module: str
    class_name: str
    off_policy: bool
    critic_head: str
    label: str
    framework: str = "torch"
    extra: str = "rl"
    policy: str = "MlpPolicy"
    recurrent: bool = False

    def load_class(self) -> Any:
        """The algorithm class (imports its package, and so torch or JAX).

        Raises:
            ValueError: the package is not installed, naming the extra that installs it.
        """
        try:
            module = importlib.import_module(self.module)
        except ImportError as exc:
            raise ValueError(
                f"--algo {self.name} needs the package {self.module!r} ({exc}); install it with "
                f"pip install 'rover-soil-env[{self.extra}]'"
            ) from None
        return getattr(module, self.class_name)


ALGORITHMS: dict[str, Algorithm] = {
    a.name: a
    for a in (
        Algorithm("ppo", "stable_baselines3", "PPO", False, "vf", "PPO"),
        Algorithm("sac", "stable_baselines3", "SAC", True, "qf", "SAC"),
        Algorithm("tqc", "sb3_contrib", "TQC", True, "qf", "TQC"),
        Algorithm("crossq", "sb3_contrib", "CrossQ", True, "qf", "CrossQ"),
        Algorithm(
            "recurrent-ppo",
            "sb3_contrib",
            "RecurrentPPO",
            False,
            "vf",
            "RecurrentPPO",
            policy="MlpLstmPolicy",
            recurrent=True,
        ),
        Algorithm("sbx-sac", "sbx", "SAC", True, "qf", "SBX-SAC", framework="jax", extra="jax"),
    )
}
#: The ``--algo`` names, in the order the help lists them.
ALGOS: tuple[str, ...] = tuple(ALGORITHMS)


def is_algo(name: object) -> TypeGuard[str]:
    """Whether ``name`` is one of :data:`ALGOS` (any other value, of any type, is not)."""
    return isinstance(name, str) and name in ALGORITHMS


def is_jax_model(model: object) -> bool:
    """Whether ``model`` is an instance of a JAX learner's class (its package is that of an
    :data:`ALGORITHMS` entry with ``framework == "jax"``)."""
    package = type(model).__module__.split(".")[0]
    return any(a.framework == "jax" and a.module == package for a in ALGORITHMS.values())


def algo_class(algo: str) -> Any:
    """The training class of ``algo`` (one of :data:`ALGOS`).

    Raises:
        ValueError: another name (``ConfigError`` from :func:`agents.training.config.algo_class`).
    """
    if not is_algo(algo):
        raise ValueError(f"--algo must be one of {list(ALGOS)}, got {algo!r}")
    return ALGORITHMS[algo].load_class()
