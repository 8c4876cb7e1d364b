"""Loading trained policies without running code from the files, and saving them the same way.

A run folder (``rover-soil train``, the shipped ``agents/policies/<algo>/``, or an RL-Zoo run)
holds:

* ``model.zip``: the Stable-Baselines3 archive. Its JSON ``data`` entry is read as JSON; every
  entry that SB3 would unpickle with cloudpickle (``:serialized:``: the policy class, the spaces,
  the schedules, buffers) is replaced through ``custom_objects`` by an object rebuilt here from
  the environment spec and the run's ``config.yml``, so ``cloudpickle.loads`` never runs. The
  weights are read by SB3 with ``torch.load(weights_only=True)``; a ``.pth`` entry holding
  anything else is refused naming it (:class:`UnsafeFileError`, even with ``trust_pickle``;
  never ``weights_only=False``). The stored spaces (kept as
  readable text next to the pickle) must equal the env's, bounds included.
* ``vecnormalize.npz``: the observation/return normalisation statistics as plain arrays, read
  with ``numpy.load(allow_pickle=False)``. A ``vecnormalize.pkl`` (a pickle, as SB3 writes it)
  is only read with ``trust_pickle=True`` (``--trust-pickle``), which warns.
* ``config.yml``: read with ``yaml.safe_load``; holds the observation spec the policy was trained
  with (checked against the env's) and its wrappers. A policy trained with wrappers that change
  what it observes (``frame_stack``, an ``env_wrapper`` or ``vec_env_wrapper`` other than
  :data:`agents.config.OBSERVATION_NEUTRAL_WRAPPERS`) is refused by :func:`load_policy`, naming
  them: the evaluation runs policies on the native batch of rovers, which has none of them.
  ``rover-soil train --resume`` rebuilds them (:func:`load_model` with ``observation_space``).
* ``checksums.json``: SHA-256 of the files above, verified on load when present (the shipped
  policies always have it; a mismatch is an error).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
import re
import tempfile
import warnings
import zipfile
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rover_soil_env.envs.config import EnvConfig
from rover_soil_env.envs.rover_soil_drop import env_spaces
from rover_soil_env.envs.spec import ENV_ID, check_observation_signature, observation_signature
from rover_soil_env.files import FileFormatError, check_zip, parse_json, parse_yaml, read_text, short

__all__ = [
    "CHECKSUMS",
    "NORM_FILE",
    "PICKLE_NORM_FILE",
    "RUN_FILES",
    "STATUS",
    "Normalization",
    "UnsafeFileError",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_evaluable",
    "load_inference_policy",
    "load_model",
    "load_normalization",
    "looks_like_run",
    "read_run_config",
    "read_status",
    "save_normalization",
    "shipped_policies",
    "verify_checksums",
    "write_checksums",
]

NORM_FILE = "vecnormalize.npz"
#: Size limits of the files of a run folder [bytes]: a model archive (the shipped ones are about
#: 0.1-1 MB), each of its entries once inflated, its JSON ``data`` entry (tens of kB), the
#: statistics file, and ``config.yml``. A zip bomb is refused on its declared sizes.
MODEL_MAX_BYTES = 512 * 2**20
MODEL_ENTRY_MAX_BYTES = 512 * 2**20
MODEL_DATA_MAX_BYTES = 16 * 2**20
NORM_MAX_BYTES = 16 * 2**20
RUN_CONFIG_MAX_BYTES = 4 * 2**20
PICKLE_NORM_FILE = "vecnormalize.pkl"
CHECKSUMS = "checksums.json"
CHECKSUMMED = ("model.zip", NORM_FILE, "config.yml")
ALGOS = ("ppo", "sac")


class UnsafeFileError(ValueError):
    """A file would need unpickling (running code from it) or failed its checksum."""


# --------------------------------------------------------------------------------------
# atomic writes and checksums
# --------------------------------------------------------------------------------------


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_save(path: str | Path, save: Callable[[Path], object]) -> Path:
    """Run ``save(tmp_path)`` (a library's own writer) on a temporary file, then rename it to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        save(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def write_checksums(run: str | Path, names: Iterable[str] = CHECKSUMMED) -> Path:
    """Write ``checksums.json``: SHA-256 of each of ``names`` present in ``run``."""
    run = Path(run)
    sums = {name: _sha256(run / name) for name in names if (run / name).is_file()}
    return atomic_write_text(run / CHECKSUMS, json.dumps(sums, indent=2, sort_keys=True) + "\n")


def verify_checksums(run: str | Path, required: bool = False) -> bool:
    """Check ``checksums.json`` of ``run``; returns False when there is none (an error if ``required``).

    Raises:
        UnsafeFileError: a listed file is missing or its SHA-256 differs.
    """
    run = Path(run)
    path = run / CHECKSUMS
    if not path.is_file():
        if required:
            raise UnsafeFileError(f"{path}: missing; the shipped policies carry SHA-256 checksums")
        return False
    try:
        sums = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise UnsafeFileError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(sums, dict):
        raise UnsafeFileError(f"{path}: expected a mapping of file name to SHA-256")
    for name, expected in sums.items():
        file = run / str(name)
        if not file.is_file():
            raise UnsafeFileError(f"{file}: listed in {CHECKSUMS} but missing")
        got = _sha256(file)
        if got != expected:
            raise UnsafeFileError(f"{file}: SHA-256 {got} differs from {expected} in {CHECKSUMS}; the file was changed")
    return True


# --------------------------------------------------------------------------------------
# run config
# --------------------------------------------------------------------------------------


def _zoo_loader() -> Any:
    """``yaml.SafeLoader`` that also builds the ``OrderedDict`` tag RL-Zoo writes (and nothing else)."""
    import yaml

    class ZooLoader(yaml.SafeLoader):
        pass

    def ordered_dict(loader: Any, node: Any) -> dict[str, Any]:
        pairs = loader.construct_sequence(node.value[0], deep=True) if node.value else []
        return {str(k): v for k, v in pairs}

    ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", ordered_dict)
    return ZooLoader


def zoo_stats_dir(run: str | Path) -> Path | None:
    """``run/<env id>/`` of an RL-Zoo run folder (its config.yml, args.yml, vecnormalize.pkl), or None."""
    from rover_soil_env.envs.spec import ENV_ID

    folder = Path(run) / ENV_ID
    return folder if (folder / "config.yml").is_file() else None


def read_zoo_config(run: str | Path) -> dict[str, Any]:
    """An RL-Zoo run's hyperparameters and ``env_kwargs`` as a run config (spaces are then the only spec check)."""
    import yaml

    folder = zoo_stats_dir(run)
    if folder is None:
        return {}
    docs = {}
    for name in ("config.yml", "args.yml"):
        path = folder / name
        if path.is_file():
            try:
                docs[name] = yaml.load(path.read_text(), Loader=_zoo_loader()) or {}  # noqa: S506 - safe loader
            except yaml.YAMLError as exc:
                raise ValueError(f"{path}: not a readable RL-Zoo file ({exc})") from None
    hyper = docs.get("config.yml", {})
    args = docs.get("args.yml", {})
    normalize = hyper.get("normalize", False)
    if isinstance(normalize, str):
        from .config import parse_literal

        normalize = parse_literal(normalize, folder / "config.yml", "normalize")
    return {
        "algo": args.get("algo"),
        "hyperparameters": hyper,
        "env_kwargs": args.get("env_kwargs") or hyper.get("env_kwargs") or {},
        "normalize": normalize,
        "zoo": True,
    }


def read_run_config(run: str | Path) -> dict[str, Any]:
    """The run's ``config.yml`` (``yaml.safe_load``), an RL-Zoo run's config, or ``{}``.

    ``best/`` of a run that has no ``config.yml`` of its own (runs trained before ``best/`` got
    one) has its run's: the same training. Read bounded and without aliases or duplicate keys
    (:func:`rover_soil_env.files.parse_yaml`).
    """
    path = Path(run) / "config.yml"
    if not path.is_file() and Path(run).name == "best" and (Path(run).parent / "config.yml").is_file():
        path = Path(run).parent / "config.yml"
    if not path.is_file():
        return read_zoo_config(run)
    data = parse_yaml(read_text(path, "run config", max_bytes=RUN_CONFIG_MAX_BYTES), str(path))
    if data is None:
        raise ValueError(f"{path}: empty; a run folder's config.yml holds the resolved configuration")
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


# --------------------------------------------------------------------------------------
# normalisation statistics
# --------------------------------------------------------------------------------------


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
        import pickle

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


# --------------------------------------------------------------------------------------
# the SB3 model
# --------------------------------------------------------------------------------------


def _parse_array(text: Any) -> np.ndarray | None:
    if not isinstance(text, str):
        return None
    try:
        return np.array(text.replace("[", " ").replace("]", " ").split(), dtype=float)
    except ValueError:
        return None


def _check_space(stored: Any, space: Any, what: str, path: Path) -> None:
    """Compare the readable copy of a stored Box with the env's (shape, dtype and bounds)."""
    if not isinstance(stored, dict):
        raise ValueError(f"{path}: no {what} stored")
    shape = tuple(stored.get("_shape") or ())
    if shape != tuple(space.shape) or stored.get("dtype") != str(space.dtype):
        raise ValueError(
            f"{path}: the model's {what} is Box{shape} {stored.get('dtype')}, the env's is Box{space.shape} {space.dtype}"
        )
    for bound in ("low", "high"):
        got = _parse_array(stored.get(bound))
        want = np.asarray(getattr(space, bound), dtype=float).ravel()
        if got is None or got.shape != want.shape or not np.allclose(got, want, rtol=1e-6, atol=1e-9):
            raise ValueError(f"{path}: the model's {what} {bound} {stored.get(bound)} differs from the env's {want}")


def _custom_objects(
    algo: str, data: dict[str, Any], cfg: EnvConfig, run_config: dict[str, Any], observation_space: Any = None
) -> dict[str, Any]:
    """Objects that replace every cloudpickled entry of an SB3 archive's ``data``."""
    from stable_baselines3.common.buffers import ReplayBuffer, RolloutBuffer
    from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit
    from stable_baselines3.common.utils import FloatSchedule

    from .config import algo_class, parse_literal, parse_schedule

    cls = algo_class(algo)
    obs_space, act_space = env_spaces(cfg)
    obs_space = obs_space if observation_space is None else observation_space
    hyper = run_config.get("hyperparameters", {}) if isinstance(run_config.get("hyperparameters"), dict) else {}
    where = Path(str(run_config.get("config_file", "config.yml")))
    stored_lr = data.get("learning_rate")
    lr = (
        stored_lr
        if isinstance(stored_lr, int | float)
        else parse_schedule(hyper.get("learning_rate", 3e-4), where, "learning_rate")
    )
    policy_kwargs = hyper.get("policy_kwargs", {})
    if isinstance(policy_kwargs, str):
        policy_kwargs = parse_literal(policy_kwargs, where, "policy_kwargs")
    window = int(data.get("_stats_window_size", 100))
    train_freq = hyper.get("train_freq", 1)
    if isinstance(train_freq, list | tuple):
        freq = TrainFreq(int(train_freq[0]), TrainFrequencyUnit(str(train_freq[1])))
    else:
        freq = TrainFreq(int(train_freq), TrainFrequencyUnit.STEP)
    clip = hyper.get("clip_range", 0.2)
    replacements: dict[str, Any] = {
        "policy_class": cls.policy_aliases["MlpPolicy"],
        "observation_space": obs_space,
        "action_space": act_space,
        # schedules are rebuilt as constants; rover-soil train restores the config's own on resume
        "learning_rate": lr,
        "policy_kwargs": policy_kwargs,
        "lr_schedule": FloatSchedule(lr),
        "clip_range": FloatSchedule(parse_schedule(clip, where, "clip_range")),
        "train_freq": freq,
        "rollout_buffer_class": RolloutBuffer,
        "replay_buffer_class": ReplayBuffer,
        "_last_obs": None,
        "_last_episode_starts": None,
        "_last_original_obs": None,
        "ep_info_buffer": deque(maxlen=window),
        "ep_success_buffer": deque(maxlen=window),
        "action_noise": None,
    }
    serialized = sorted(k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v)
    unknown = [k for k in serialized if k not in replacements]
    if unknown:
        raise UnsafeFileError(
            f"model.zip holds pickled entries {unknown} that this loader cannot rebuild without unpickling; "
            "pass --trust-pickle (trust_pickle=True) only if you trust the file"
        )
    return {k: replacements[k] for k in serialized}


def _read_archive(
    algo: str, run: Path, cfg: EnvConfig, trust_pickle: bool, observation_space: Any
) -> tuple[Path, dict[str, Any], dict[str, Any]]:
    """Check ``run``'s model archive against ``algo`` and ``cfg``; its path, ``data`` entry and custom objects."""
    from .config import algo_class

    path = model_path(run)
    entries = check_zip(path, "model archive", max_bytes=MODEL_MAX_BYTES, max_entry_bytes=MODEL_ENTRY_MAX_BYTES)
    if "data" not in entries:
        raise ValueError(f"{path}: not a Stable-Baselines3 model archive (no 'data' entry)")
    try:
        with zipfile.ZipFile(path) as archive:
            if archive.getinfo("data").file_size > MODEL_DATA_MAX_BYTES:
                raise FileFormatError(
                    f"{path}: its 'data' entry inflates to {archive.getinfo('data').file_size:,} bytes; "
                    f"at most {MODEL_DATA_MAX_BYTES:,} are read"
                )
            text = archive.read("data").decode()
    except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, OSError) as exc:
        raise ValueError(
            f"{path}: not a Stable-Baselines3 model archive ({type(exc).__name__}: {short(exc)})"
        ) from None
    data = parse_json(text, f"{path}: entry 'data'")
    if not isinstance(data, dict):
        raise ValueError(f"{path}: its data entry is not a mapping")
    expected_module = algo_class(algo).policy_aliases["MlpPolicy"].__module__
    stored_module = (
        (data.get("policy_class") or {}).get("__module__") if isinstance(data.get("policy_class"), dict) else None
    )
    if stored_module != expected_module:
        raise ValueError(f"{path}: a policy of {stored_module!r}, not a {algo.upper()} policy ({expected_module!r})")
    obs_space, act_space = env_spaces(cfg)
    obs_space = obs_space if observation_space is None else observation_space
    _check_space(data.get("observation_space"), obs_space, "observation space", path)
    _check_space(data.get("action_space"), act_space, "action space", path)
    run_config = read_run_config(run)
    if run_config and not run_config.get("zoo"):  # an RL-Zoo run stores no observation spec: spaces only
        check_observation_signature(run_config.get("observation_spec"), cfg.privileged, source=str(run))
    if trust_pickle:
        warnings.warn(f"loading {path} with trust_pickle=True: pickled entries run code from the file", stacklevel=3)
        try:
            return path, data, _custom_objects(algo, data, cfg, run_config, obs_space)
        except UnsafeFileError:
            return path, data, {}
    return path, data, _custom_objects(algo, data, cfg, run_config, obs_space)


def load_model(
    algo: str,
    run: str | Path,
    cfg: EnvConfig,
    *,
    trust_pickle: bool = False,
    env: Any = None,
    observation_space: Any = None,
    **load_kwargs: Any,
) -> Any:
    """Load ``run/model.zip`` (or an RL-Zoo ``<env>.zip``) as ``algo`` without unpickling anything.

    The whole algorithm, optimizers included, as training resumes it; :func:`load_inference_policy`
    builds only the policy network, to act.

    Args:
        algo: ``"ppo"`` or ``"sac"``; the archive's policy class must match it.
        run: The run folder.
        cfg: The env configuration the policy will act in (spaces and observation spec).
        trust_pickle: Let SB3 unpickle entries this loader cannot rebuild (warns).
        env: Passed to ``Algorithm.load`` (for resuming training).
        observation_space: The observation space the model must have, when wrappers of the
            training config (``frame_stack``, an observation wrapper) change the env's.
        **load_kwargs: More arguments of ``Algorithm.load`` (``device``, ``tensorboard_log``...).

    Raises:
        ValueError: a missing or corrupt archive, another algorithm, other spaces or observation
            spec (each naming the file and the difference); :class:`UnsafeFileError` for
            entries that would need unpickling.
    """
    from .config import algo_class

    path, _, custom = _read_archive(algo, Path(run), cfg, trust_pickle, observation_space)
    try:
        with _weights_only(path):
            return algo_class(algo).load(path, env=env, custom_objects=custom, **load_kwargs)
    except UnsafeFileError:  # a .pth that is not weights only (_weights_only)
        raise
    except (RuntimeError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: cannot load the weights ({type(exc).__name__}: {exc})") from None


@contextmanager
def _weights_only(path: Path) -> Iterator[None]:
    """Around SB3's reading of the ``.pth`` entries of ``path`` (``torch.load(weights_only=True)``):
    an entry torch refuses becomes :func:`_not_weights_only`'s error, and torch's warning about
    the pickle protocol of such an entry is not shown."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Detected pickle protocol", category=UserWarning)
        try:
            yield
        except pickle.UnpicklingError as exc:
            raise _not_weights_only(path, exc) from None


def _not_weights_only(path: Path, exc: BaseException) -> UnsafeFileError:
    """The error for a model archive whose ``.pth`` entry ``torch.load(weights_only=True)`` refused.

    The entry is found by reading each ``.pth`` entry again with ``weights_only=True`` (which
    runs no code). Torch's own message advises ``weights_only=False``, which would run the code
    in the file, so only the reason it gives is kept, in a form the file cannot fill with text
    of its own (an unsupported global's dotted name, or an opcode's number).
    """
    import io

    import torch

    entry = "a .pth entry"
    try:
        with zipfile.ZipFile(path) as archive, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for name in (n for n in archive.namelist() if n.endswith(".pth")):
                try:
                    torch.load(io.BytesIO(archive.read(name)), map_location="cpu", weights_only=True)
                except pickle.UnpicklingError:
                    entry = f"entry {short(name)}"
                    break
                except Exception:  # noqa: BLE001 - another failure: not the entry looked for
                    continue
    except (OSError, zipfile.BadZipFile):
        pass
    # the reason, in a form the file cannot fill with words of its own: a dotted name or a number
    found = re.search(r"Unsupported (global: GLOBAL [\w.]{1,80}|operand \d{1,4})", str(exc), re.ASCII)
    reason = f" (unsupported {found.group(1)})" if found else ""
    return UnsafeFileError(
        f"{path}: {entry} is not a torch file of weights only{reason}; refused: weights are read with "
        "torch.load(weights_only=True), and nothing else in it is unpickled, as that could run code from the file"
    )


class _NoOptimizer:
    """Stands in for the optimizers of a policy built only to act (it never trains).

    Any ``torch.optim`` optimizer loads torch's compiler, dynamo, when it is built (2-4 s on a 2-core
    machine, a fifth of the main job), and acting needs none.
    """

    def __init__(self, params: Any, **kwargs: Any) -> None:
        del params, kwargs

    def zero_grad(self, set_to_none: bool = True) -> None:
        raise RuntimeError("a policy loaded by load_inference_policy cannot train; use load_model")

    step = zero_grad


def load_inference_policy(algo: str, run: str | Path, cfg: EnvConfig, *, trust_pickle: bool = False) -> Any:
    """The SB3 policy of ``run/model.zip``, built to act: the same checks and weights as
    :func:`load_model`, without the algorithm around it or its optimizers.

    The policy class is SB3's own (``MlpPolicy`` of ``algo``), built with the run's
    ``policy_kwargs`` and ``use_sde`` exactly as SB3 builds it, then given the archive's
    ``policy`` weights (``torch.load(weights_only=True)``, by SB3's ``load_from_zip_file``) with a
    strict ``load_state_dict``; :func:`~agents.loading.Policy.predict` then gives the same
    actions as ``load_model(...).predict``. Where the policy's settings exist only as a pickle
    (``trust_pickle=True`` with entries this loader cannot rebuild), it falls back to
    ``load_model(...).policy``.

    Returns:
        A ``stable_baselines3`` ``BasePolicy`` in evaluation mode on the CPU.

    Raises:
        ValueError, UnsafeFileError: as :func:`load_model`, and ``ValueError`` naming the file
        when the weights do not fit the policy.
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    from .config import algo_class

    path, data, custom = _read_archive(algo, Path(run), cfg, trust_pickle, None)
    stored_kwargs = data.get("policy_kwargs", {})
    policy_kwargs = custom.get("policy_kwargs", stored_kwargs)
    if not isinstance(policy_kwargs, dict) or ":serialized:" in policy_kwargs:
        return load_model(algo, run, cfg, trust_pickle=trust_pickle, device="cpu").policy
    cls = algo_class(algo).policy_aliases["MlpPolicy"]
    obs_space, act_space = env_spaces(cfg)
    kwargs = {**policy_kwargs, "use_sde": bool(data.get("use_sde", False)), "optimizer_class": _NoOptimizer}
    try:
        with _weights_only(path):
            _, params, _ = load_from_zip_file(path, device="cpu", load_data=False)
        policy = cls(obs_space, act_space, lambda _: 0.0, **kwargs)
        if params is None or "policy" not in params:
            raise KeyError("policy")
        policy.load_state_dict(params["policy"])
    except UnsafeFileError:  # a .pth that is not weights only (_weights_only)
        raise
    except (RuntimeError, KeyError, TypeError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: cannot load the weights ({type(exc).__name__}: {short(exc)})") from None
    policy.set_training_mode(False)
    return policy


def model_path(run: Path) -> Path:
    """The model archive of a run folder, by this rule: ``model.zip`` (``rover-soil train``), else
    ``<env id>.zip`` (the final model of an RL-Zoo run folder, ``logs/<algo>/<env id>_<n>/``, which
    may also hold ``best_model.zip`` and checkpoints ``rl_model_<steps>_steps.zip``: never picked),
    else the folder's only ``*.zip`` (``best/`` of a run: ``best_model.zip``).

    Raises:
        ValueError: none of these, or several ``*.zip`` and neither of the first two (naming them
            and the rule).
    """
    for name in ("model.zip", f"{ENV_ID}.zip"):
        if (run / name).is_file():
            return run / name
    zips = sorted(p for p in run.glob("*.zip") if not p.name.startswith("."))
    if len(zips) == 1:
        return zips[0]
    found = f"it holds {len(zips)}: {', '.join(p.name for p in zips)}" if zips else "it holds none"
    raise ValueError(
        f"no trained model at {run}: a run folder's model is model.zip (rover-soil train), else {ENV_ID}.zip "
        f"(an RL-Zoo run's final model), else its only *.zip; {found}"
        + ("; pass the folder of one model or rename the one to use model.zip" if zips else "")
    )


# --------------------------------------------------------------------------------------
# a policy one call away
# --------------------------------------------------------------------------------------

#: The policies shipped in the package, ``agents/policies/<name>/``.
POLICY_DIR = Path(__file__).resolve().parent / "policies"


def shipped_policies() -> tuple[str, ...]:
    """Names of the policies shipped in :data:`POLICY_DIR` (``ppo``, ``ppo-undamped``, ``sac``,
    ``sac-undamped``): every folder of it with a ``model.zip`` (``zoo/`` is the RL-Zoo layout of
    ``ppo`` and ``sac``, loaded by path)."""
    if not POLICY_DIR.is_dir():
        return ()
    return tuple(sorted(p.name for p in POLICY_DIR.iterdir() if p.is_dir() and (p / "model.zip").is_file()))


@dataclass
class Policy:
    """A trained policy ready to act: the SB3 policy (``model``, built by :func:`load_inference_policy`)
    plus its frozen normalisation.

    ``predict(obs)`` takes raw observations of the env, shape ``(n_obs,)`` or ``(N, n_obs)``,
    normalises them as in training and returns deterministic actions of shape ``(1,)`` or
    ``(N, 1)`` (float32, in [-1, 1]).
    """

    algo: str
    run_dir: Path
    model: Any
    normalization: Normalization | None
    config: EnvConfig
    shipped: bool = False

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        if self.normalization is not None:
            x = self.normalization.normalize_obs(x)
        action, _ = self.model.predict(x, deterministic=deterministic)
        return np.asarray(action, dtype=np.float32).reshape(x.shape[:-1] + (1,))

    def check_env(self, config: EnvConfig) -> None:
        """Raise ``ValueError`` naming the difference if this policy cannot act in an env of ``config``."""
        check_observation_signature(self.observation_spec, config.privileged, source=f"policy {self.run_dir}")
        obs_space, act_space = env_spaces(config)
        if self.model.observation_space != obs_space:
            raise ValueError(
                f"policy {self.run_dir}: trained on observation space {self.model.observation_space}, "
                f"the env has {obs_space} (another rover or observation mode)"
            )
        if self.model.action_space != act_space:
            raise ValueError(f"policy {self.run_dir}: action space {self.model.action_space}, the env has {act_space}")

    @property
    def observation_spec(self) -> Any:
        """The spec stored with the policy; an RL-Zoo run stores none, so the env's own is assumed."""
        if (self.run_dir / "config.yml").is_file():
            return read_run_config(self.run_dir).get("observation_spec")
        return observation_signature(self.config.privileged)


STATUS = "status.json"
#: Files and folders a run consists of (``--force`` removes these, nothing else).
RUN_FILES = (
    "model.zip",
    "config.yml",
    STATUS,
    "checksums.json",
    "vecnormalize.npz",
    "vecnormalize.pkl",
    "evaluations.npz",
    "replay_buffer.npz",
    "training_curves.png",
    "best",
    "checkpoints",
    "tb",
)


def looks_like_run(path: Path) -> bool:
    """True when ``path`` holds files of a run or of evaluation results."""
    return path.is_dir() and any((path / name).exists() for name in (*RUN_FILES, "results.md", "results.csv"))


def read_status(run: str | Path) -> dict[str, Any]:
    """The run's ``status.json`` (written by :mod:`agents.runs`), ``{}`` without one (older or RL-Zoo runs)."""
    path = Path(run) / STATUS
    if not path.is_file():
        return {}
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError:
        return {"state": "unknown"}
    return doc if isinstance(doc, dict) else {"state": "unknown"}


def check_evaluable(run: str | Path, run_config: dict[str, Any]) -> None:
    """Refuse a run whose policy was trained with wrappers that change what it observes.

    The wrappers are read by name from the run config's ``hyperparameters`` (a run of
    ``rover-soil train`` or of the RL Zoo); nothing is imported.

    Raises:
        ValueError: naming the run, each such wrapper and the wrappers that are allowed.
    """
    from .config import OBSERVATION_NEUTRAL_WRAPPERS, ConfigError, unevaluable_wrappers

    hyper = run_config.get("hyperparameters")
    if not isinstance(hyper, dict):
        return
    where = Path(run) / "config.yml"
    try:
        found = unevaluable_wrappers(hyper, where)
    except ConfigError as exc:
        raise ValueError(str(exc)) from None
    if found:
        raise ValueError(
            f"{run}: the policy was trained with {'; '.join(found)} ({where}). Policies are evaluated on the native "
            "batch of rovers, which applies no per-env gym wrapper, VecEnv wrapper or frame stack, so this policy "
            "would see other observations than in training; evaluating it is refused. Wrappers that change no "
            f"observation are allowed: {sorted(OBSERVATION_NEUTRAL_WRAPPERS)}"
        )


def load_policy(name_or_dir: str | Path, algo: str | None = None, *, trust_pickle: bool = False) -> Policy:
    """Load a shipped policy (``"ppo"``, ``"sac"``, ``"ppo-undamped"``, ``"sac-undamped"``) or a run folder, safely.

    See the module docstring. A name of :func:`shipped_policies` that is not also a folder of the
    current directory is the shipped policy; its checksums are required, by name or by path.

    Args:
        name_or_dir: A shipped policy's name (:func:`shipped_policies`), or a run folder.
        algo: The algorithm of a run folder (default: its ``config.yml``).
        trust_pickle: Allow pickled statistics or archive entries (warns).

    Example::

        from agents import load_policy
        policy = load_policy("sac")
        action = policy.predict(obs)
    """
    names = shipped_policies()
    named = str(name_or_dir) in names and not Path(str(name_or_dir)).exists()
    run = POLICY_DIR / str(name_or_dir) if named else Path(name_or_dir)
    shipped = named or any(run.resolve() == (POLICY_DIR / n).resolve() for n in names)
    if not run.is_dir():
        raise ValueError(f"no trained model at {run}: not a run folder (nor a shipped policy name: {list(names)})")
    verify_checksums(run, required=shipped)
    status = read_status(run).get("state")
    if status in ("failed", "running"):
        raise ValueError(
            f"{run}: the run {'failed' if status == 'failed' else 'was stopped without saving (status running)'}; "
            f"see {run / 'status.json'}, resume it with `rover-soil train --resume {run}` or use a checkpoint"
        )
    run_config = read_run_config(run)
    algo = algo or run_config.get("algo")
    if algo not in ALGOS:
        raise ValueError(f"{run}: algorithm {algo!r} unknown; give one of {list(ALGOS)}")
    if run_config and run_config.get("algo") not in (None, algo):
        raise ValueError(f"{run}: trained with {run_config.get('algo')!r}, not {algo!r}")
    env_kwargs = run_config.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"{run / 'config.yml'}: env_kwargs must be a mapping")
    check_evaluable(run, run_config)
    config = EnvConfig(**env_kwargs)
    normalize = run_config.get("normalize")
    wants_norm = bool(normalize.get("norm_obs", True)) if isinstance(normalize, dict) else bool(normalize)
    stats_dir = zoo_stats_dir(run) or run
    if wants_norm and not any((stats_dir / name).is_file() for name in (NORM_FILE, PICKLE_NORM_FILE)):
        raise ValueError(
            f"{run}: the policy was trained with observation normalisation (normalize: {normalize!r} in its "
            f"config.yml) but the folder has no {NORM_FILE}; acting on unnormalised observations it would not be "
            "the trained policy, so loading it is refused. A best/ of a run trained before best/ kept its "
            f"statistics lacks it: use the run folder or one of its checkpoints/<steps>/ (each has its {NORM_FILE})"
        )
    model = load_inference_policy(algo, run, config, trust_pickle=trust_pickle)
    dim = int(model.observation_space.shape[0])
    stats = load_normalization(stats_dir, dim, trust_pickle=trust_pickle, required=wants_norm)
    if stats is not None and not stats.norm_obs:
        stats = None
    return Policy(algo, run, model, stats, config, shipped)
