"""The actor of a JAX (SBX) policy as plain arrays, ``actor.npz``: saved at every save, loaded without pickle.

SBX keeps its networks inside the pickled ``policy`` entry of ``model.zip``, which this project
never unpickles unasked. So every save of an SBX model (the final state, each checkpoint and
``best/``) also writes ``actor.npz``: the kernels and biases of the actor's dense layers, in order
(the hidden layers, then the head of the Gaussian's mean), as float32 arrays. Acting needs
nothing else: SBX's deterministic action is ``tanh`` of the mean, after ReLU hidden layers.

:func:`load_actor` reads the file with ``numpy.load(allow_pickle=False)``, bounded in size, and
checks every array's name, shape and finiteness against the run's ``net_arch`` and the env's
spaces; :class:`NumpyActor` then acts in numpy. Its actions agree with SBX's own
``predict(deterministic=True)`` to float32 rounding (``tests/test_policies.py``). Resuming an SBX
run needs the optimiser states too, which only the pickle holds: ``--resume`` then needs
``--trust-pickle``.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.files import atomic_save
from rover_soil_env.files import FileFormatError, check_zip

__all__ = ["ACTOR_FILE", "NumpyActor", "load_actor", "save_actor"]

ACTOR_FILE = "actor.npz"
#: Size limit of ``actor.npz`` [bytes] (a 256 x 256 actor is about 0.3 MB).
ACTOR_MAX_BYTES = 256 * 2**20


def _hidden_widths(model: Any) -> list[int]:
    widths = getattr(model.policy, "net_arch_pi", None)
    if not isinstance(widths, list | tuple):
        raise ValueError(f"{type(model.policy).__name__}: no actor layer widths (net_arch_pi) to export")
    return [int(w) for w in widths]


def save_actor(path: str | Path, model: Any) -> Path:
    """Write ``actor.npz`` of an SBX SAC model (ReLU hidden layers, the default; anything else is refused).

    Entries ``kernel_j`` (in, out) and ``bias_j`` (out,) for ``j`` = 0 .. len(net_arch): the hidden
    layers, then the mean head.
    """
    import flax.linen as nn

    # a resumed (unpickled) model holds a copy of the function, so it is compared by name too
    activation = model.policy.activation_fn
    if activation is not nn.relu and getattr(activation, "__name__", None) != "relu":
        raise ValueError("actor.npz holds ReLU actors only; the model's activation_fn is another")
    params = model.policy.actor_state.params["params"]
    arrays: dict[str, np.ndarray] = {}
    for j in range(len(_hidden_widths(model)) + 1):
        layer = params[f"Dense_{j}"]
        arrays[f"kernel_{j}"] = np.asarray(layer["kernel"], dtype=np.float32)
        arrays[f"bias_{j}"] = np.asarray(layer["bias"], dtype=np.float32)
    return atomic_save(path, lambda tmp: np.savez(tmp, **arrays))  # type: ignore[arg-type]


@dataclass
class NumpyActor:
    """A deterministic SBX actor in numpy: ``tanh`` of the mean head after ReLU hidden layers.

    ``predict`` has SB3's signature (``(actions, None)``); actions are float32 in [-1, 1], shape
    ``(N, action_dim)`` for observations of shape ``(N, obs_dim)``.
    """

    kernels: list[np.ndarray]
    biases: list[np.ndarray]
    observation_space: Any
    action_space: Any

    def predict(self, observation: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        if not deterministic:
            raise ValueError("an actor loaded from actor.npz acts deterministically only (deterministic=True)")
        x = np.asarray(observation, dtype=np.float32)
        single = x.ndim == 1
        x = x.reshape(1, -1) if single else x
        for w, b in zip(self.kernels[:-1], self.biases[:-1], strict=True):
            x = np.maximum(x @ w + b, 0.0)
        action = np.clip(np.tanh(x @ self.kernels[-1] + self.biases[-1]), -1.0, 1.0).astype(np.float32)
        return (action[0] if single else action), None


def load_actor(path: str | Path, net_arch: list[int], observation_space: Any, action_space: Any) -> NumpyActor:
    """Read ``actor.npz`` for an actor of hidden widths ``net_arch`` between the env's spaces.

    Raises:
        ValueError: naming the file: missing, too large, not an archive of plain arrays, or an
            entry missing, of another shape, not float32 or not finite.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: missing; an SBX run folder holds its actor as {ACTOR_FILE} (written at every save)")
    try:
        check_zip(path, "actor", max_bytes=ACTOR_MAX_BYTES, max_entry_bytes=ACTOR_MAX_BYTES)
        with np.load(path, allow_pickle=False) as data:
            values = {k: data[k] for k in data.files}
    except (FileFormatError, ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{path}: not a readable actor file ({exc})") from None
    widths = [int(np.prod(observation_space.shape)), *net_arch, int(np.prod(action_space.shape))]
    expected: dict[str, tuple[int, ...]] = {f"kernel_{j}": (widths[j], widths[j + 1]) for j in range(len(widths) - 1)}
    expected |= {f"bias_{j}": (widths[j + 1],) for j in range(len(widths) - 1)}
    if set(values) != set(expected):
        raise ValueError(f"{path}: entries {sorted(values)}, expected {sorted(expected)} (net_arch {net_arch})")
    for name, shape in expected.items():
        array = values[name]
        if array.dtype != np.float32 or array.shape != shape:
            raise ValueError(f"{path}: {name} is {array.dtype} {array.shape}, expected float32 {shape}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{path}: {name} holds non-finite values")
    count = len(widths) - 1
    return NumpyActor(
        [values[f"kernel_{j}"] for j in range(count)],
        [values[f"bias_{j}"] for j in range(count)],
        observation_space,
        action_space,
    )
