"""A run's observation and return normalisation statistics as plain arrays (``vecnormalize.npz``, no pickle)."""

from __future__ import annotations

import math
import pickle
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.files import UnsafeFileError, atomic_save
from rover_soil_env.files import FileFormatError, check_zip

NORM_FILE = "vecnormalize.npz"
NORM_MAX_BYTES = 16 * 2**20
PICKLE_NORM_FILE = "vecnormalize.pkl"


@dataclass
class Normalization:
    """VecNormalize statistics as plain numbers (what inference and resuming need)."""

    norm_obs: bool
    norm_reward: bool
    clip_obs: float
    clip_reward: float
    gamma: float
    epsilon: float
    obs_mean: np.ndarray
    obs_var: np.ndarray
    obs_count: float
    ret_mean: float
    ret_var: float
    ret_count: float

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """``clip((obs - mean) / sqrt(var + eps), -clip_obs, clip_obs)`` as float32 (identity without norm_obs)."""
        x = np.asarray(obs, dtype=np.float32)
        if not self.norm_obs:
            return x
        scaled = (x - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)

    @classmethod
    def from_vecnormalize(cls, vn: Any) -> Normalization:
        """Statistics of an SB3 ``VecNormalize``."""
        return cls(
            norm_obs=bool(vn.norm_obs),
            norm_reward=bool(vn.norm_reward),
            clip_obs=float(vn.clip_obs),
            clip_reward=float(vn.clip_reward),
            gamma=float(vn.gamma),
            epsilon=float(vn.epsilon),
            obs_mean=np.asarray(vn.obs_rms.mean, dtype=np.float64),
            obs_var=np.asarray(vn.obs_rms.var, dtype=np.float64),
            obs_count=float(vn.obs_rms.count),
            ret_mean=float(np.asarray(vn.ret_rms.mean)),
            ret_var=float(np.asarray(vn.ret_rms.var)),
            ret_count=float(vn.ret_rms.count),
        )

    def apply_to(self, vn: Any) -> Any:
        """Copy these statistics into an SB3 ``VecNormalize`` (for resuming); returns it."""
        vn.obs_rms.mean = self.obs_mean.copy()
        vn.obs_rms.var = self.obs_var.copy()
        vn.obs_rms.count = self.obs_count
        vn.ret_rms.mean = np.float64(self.ret_mean)
        vn.ret_rms.var = np.float64(self.ret_var)
        vn.ret_rms.count = self.ret_count
        return vn


_NORM_SCALARS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon", "obs_count")
_NORM_RET = ("ret_mean", "ret_var", "ret_count")


def save_normalization(path: str | Path, vn: Any) -> Path:
    """Write the statistics of an SB3 ``VecNormalize`` as ``.npz`` (no pickle), atomically."""
    stats = Normalization.from_vecnormalize(vn)
    arrays = {k: np.asarray(getattr(stats, k)) for k in (*_NORM_SCALARS, *_NORM_RET, "obs_mean", "obs_var")}
    return atomic_save(path, lambda tmp: np.savez(tmp, **arrays))  # type: ignore[arg-type]


def load_normalization(
    run: str | Path, obs_dim: int, *, trust_pickle: bool = False, required: bool = False
) -> Normalization | None:
    """The run's normalisation statistics: ``vecnormalize.npz``, or the pickle only with ``trust_pickle``.

    Returns None when the run has neither (it did not normalise). Raises :class:`UnsafeFileError`
    for a pickle without ``trust_pickle``, ``ValueError`` for a malformed file (named).
    """
    run = Path(run)
    npz, pkl = run / NORM_FILE, run / PICKLE_NORM_FILE
    if npz.is_file():
        try:
            check_zip(npz, "normalisation statistics", max_bytes=NORM_MAX_BYTES, max_entry_bytes=NORM_MAX_BYTES)
        except FileFormatError as exc:
            raise ValueError(f"{npz}: not a readable statistics file ({exc})") from None
        try:
            with np.load(npz, allow_pickle=False) as data:
                values = {k: data[k] for k in data.files}
        except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
            raise ValueError(f"{npz}: not a readable statistics file ({exc})") from None
        missing = sorted({*_NORM_SCALARS, *_NORM_RET, "obs_mean", "obs_var"} - set(values))
        if missing:
            raise ValueError(f"{npz}: missing entries {missing}")
        stats = Normalization(
            norm_obs=bool(values["norm_obs"]),
            norm_reward=bool(values["norm_reward"]),
            clip_obs=float(values["clip_obs"]),
            clip_reward=float(values["clip_reward"]),
            gamma=float(values["gamma"]),
            epsilon=float(values["epsilon"]),
            obs_mean=np.asarray(values["obs_mean"], dtype=np.float64),
            obs_var=np.asarray(values["obs_var"], dtype=np.float64),
            obs_count=float(values["obs_count"]),
            ret_mean=float(values["ret_mean"]),
            ret_var=float(values["ret_var"]),
            ret_count=float(values["ret_count"]),
        )
    elif pkl.is_file():
        if not trust_pickle:
            raise UnsafeFileError(
                f"{pkl}: a pickle, and unpickling runs code from the file; convert the run with a trusted "
                f"copy of this project or pass --trust-pickle (trust_pickle=True) if you trust its source"
            )
        warnings.warn(f"unpickling {pkl} (trust_pickle=True): this runs code from the file", stacklevel=2)

        with pkl.open("rb") as fh:
            try:
                vn = pickle.load(fh)
            except Exception as exc:  # noqa: BLE001 - any failure of a corrupt pickle
                raise ValueError(f"{pkl}: cannot be unpickled ({type(exc).__name__}: {exc})") from None
        stats = Normalization.from_vecnormalize(vn)
    else:
        if required:
            raise ValueError(f"{run}: the run normalised observations but has no {NORM_FILE}")
        return None
    if stats.obs_mean.shape != (obs_dim,) or stats.obs_var.shape != (obs_dim,):
        raise ValueError(
            f"{run}: normalisation statistics of shape {stats.obs_mean.shape}, the env's observation has ({obs_dim},)"
        )
    if not (np.all(np.isfinite(stats.obs_mean)) and np.all(np.isfinite(stats.obs_var)) and np.all(stats.obs_var >= 0)):
        raise ValueError(f"{run}: normalisation statistics are not finite and non-negative")
    check_normalization_scalars(stats, str(npz if npz.is_file() else pkl))
    return stats


#: The accepted values of the VecNormalize settings a statistics file carries: a ``clip_obs`` of 0
#: would show the policy only zeros, and a negative ``epsilon`` can make ``var + epsilon`` negative.
NORM_SCALAR_RANGES: dict[str, tuple[float, float]] = {
    "clip_obs": (1e-3, 1e6),
    "clip_reward": (1e-3, 1e9),
    "gamma": (0.0, 1.0),
    "epsilon": (1e-12, 1.0),
}


def check_normalization_scalars(stats: Normalization, where: str) -> None:
    """Refuse VecNormalize settings outside :data:`NORM_SCALAR_RANGES` (and counts < 0), naming the file.

    Raises:
        ValueError: the file, the entry, its value and the accepted range.
    """
    for name, (lo, hi) in NORM_SCALAR_RANGES.items():
        value = float(getattr(stats, name))
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ValueError(f"{where}: {name} is {value!r}; accepted: [{lo:g}, {hi:g}]")
    for name in ("obs_count", "ret_count"):
        value = float(getattr(stats, name))
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{where}: {name} is {value!r}; accepted: a finite count >= 0")
    for name in ("ret_mean", "ret_var"):
        value = float(getattr(stats, name))
        if not math.isfinite(value) or (name == "ret_var" and value < 0):
            raise ValueError(
                f"{where}: {name} is {value!r}; accepted: finite" + (", >= 0" if name == "ret_var" else "")
            )
