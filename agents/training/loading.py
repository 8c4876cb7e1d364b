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
  what it observes (an ``env_wrapper`` or ``vec_env_wrapper`` other than
  :data:`agents.training.wrappers.OBSERVATION_NEUTRAL_WRAPPERS`) is refused by :func:`agents.training.policies.load_policy`, naming
  them: the evaluation runs policies on the native batch of rovers, which has none of them. A
  ``frame_stack`` is rebuilt there (:class:`agents.training.policies.FrameStack`);
  ``rover-soil train --resume`` rebuilds every wrapper (:func:`load_model` with ``observation_space``).
* ``checksums.json``: SHA-256 of the files above, verified on load when present (the shipped
  policies always have it; a mismatch is an error).
"""

from __future__ import annotations

import io
import pickle
import re
import warnings
import zipfile
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from agents.algorithms import ALGORITHMS
from agents.files import UnsafeFileError
from agents.training.actors import ACTOR_FILE, NumpyActor, load_actor
from agents.training.config import algo_class, parse_literal, parse_schedule
from rover_soil_env.envs.config import EnvConfig
from rover_soil_env.envs.rover_soil_drop import env_spaces
from rover_soil_env.envs.spec import ENV_ID, check_observation_signature
from rover_soil_env.files import FileFormatError, check_zip, parse_json, parse_yaml, read_text, short

#: Size limits of the files of a run folder [bytes]: a model archive (the shipped ones are about
#: 0.1-1 MB), each of its entries once inflated, its JSON ``data`` entry (tens of kB), the
#: statistics file, and ``config.yml``. A zip bomb is refused on its declared sizes.
MODEL_MAX_BYTES = 512 * 2**20
MODEL_ENTRY_MAX_BYTES = 512 * 2**20
MODEL_DATA_MAX_BYTES = 16 * 2**20
RUN_CONFIG_MAX_BYTES = 4 * 2**20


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
    # TQC and CrossQ keep an automatic target entropy as a numpy scalar, which SB3 pickles
    target_entropy = hyper.get("target_entropy", "auto")
    if target_entropy == "auto" or not isinstance(target_entropy, int | float):
        target_entropy = -np.prod(act_space.shape).astype(np.float32)
    replacements: dict[str, Any] = {
        "policy_class": cls.policy_aliases[ALGORITHMS[algo].policy],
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
        "target_entropy": target_entropy,
    }
    serialized = sorted(k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v)
    unknown = [k for k in serialized if k not in replacements]
    if unknown:
        why = (
            f" ({ALGORITHMS[algo].label} keeps its networks and optimiser states only there; evaluating the run "
            f"needs none of them: it reads {ACTOR_FILE})"
            if ALGORITHMS[algo].framework == "jax"
            else ""
        )
        raise UnsafeFileError(
            f"model.zip holds pickled entries {unknown} that this loader cannot rebuild without unpickling{why}; "
            "pass --trust-pickle (trust_pickle=True) only if you trust the file"
        )
    return {k: replacements[k] for k in serialized}


def _read_archive(
    algo: str, run: Path, cfg: EnvConfig, trust_pickle: bool, observation_space: Any
) -> tuple[Path, dict[str, Any], dict[str, Any]]:
    """Check ``run``'s model archive against ``algo`` and ``cfg``; its path, ``data`` entry and custom objects."""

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
    expected_module = algo_class(algo).policy_aliases[ALGORITHMS[algo].policy].__module__
    stored_module = (
        (data.get("policy_class") or {}).get("__module__") if isinstance(data.get("policy_class"), dict) else None
    )
    if stored_module != expected_module:
        raise ValueError(
            f"{path}: a policy of {stored_module!r}, not a {ALGORITHMS[algo].label} policy ({expected_module!r})"
        )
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
        algo: One of :data:`agents.algorithms.ALGOS`; the archive's policy class must match it.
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


def stacked_space(space: Any, frame_stack: int) -> Any:
    """The observation space of ``frame_stack`` stacked observations of ``space``, as SB3's
    ``VecFrameStack`` builds it (the bounds repeated along the last axis); ``space`` for 1."""
    if frame_stack <= 1:
        return space
    from gymnasium import spaces

    low = np.repeat(space.low, frame_stack, axis=-1)
    high = np.repeat(space.high, frame_stack, axis=-1)
    return spaces.Box(low=low, high=high, dtype=space.dtype)


def load_inference_policy(
    algo: str, run: str | Path, cfg: EnvConfig, *, trust_pickle: bool = False, frame_stack: int = 1
) -> Any:
    """The SB3 policy of ``run/model.zip``, built to act: the same checks and weights as
    :func:`load_model`, without the algorithm around it or its optimizers.

    The policy class is SB3's own (``MlpPolicy`` of ``algo``; sb3-contrib's ``MlpLstmPolicy`` for
    ``recurrent-ppo``), built with the run's
    ``policy_kwargs`` and ``use_sde`` exactly as SB3 builds it, then given the archive's
    ``policy`` weights (``torch.load(weights_only=True)``, by SB3's ``load_from_zip_file``) with a
    strict ``load_state_dict``; :func:`~agents.training.policies.Policy.predict` then gives the same
    actions as ``load_model(...).predict``. Where the policy's settings exist only as a pickle
    (``trust_pickle=True`` with entries this loader cannot rebuild), it falls back to
    ``load_model(...).policy``.

    ``frame_stack``: the run's ``frame_stack`` (the policy then observes that many stacked
    observations, :func:`stacked_space`).

    Returns:
        A ``stable_baselines3`` ``BasePolicy`` in evaluation mode on the CPU.

    Raises:
        ValueError, UnsafeFileError: as :func:`load_model`, and ``ValueError`` naming the file
        when the weights do not fit the policy.
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    if ALGORITHMS[algo].framework == "jax":
        return _load_jax_actor(algo, Path(run), cfg)
    obs_space, act_space = env_spaces(cfg)
    obs_space = stacked_space(obs_space, frame_stack)
    path, data, custom = _read_archive(algo, Path(run), cfg, trust_pickle, obs_space)
    stored_kwargs = data.get("policy_kwargs", {})
    policy_kwargs = custom.get("policy_kwargs", stored_kwargs)
    if not isinstance(policy_kwargs, dict) or ":serialized:" in policy_kwargs:
        return load_model(algo, run, cfg, trust_pickle=trust_pickle, device="cpu", observation_space=obs_space).policy
    cls = algo_class(algo).policy_aliases[ALGORITHMS[algo].policy]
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


#: Hidden layers of SBX's actor when a config gives no ``net_arch`` (``sbx.sac.policies.SACPolicy``).
SBX_DEFAULT_NET_ARCH = [256, 256]


def _load_jax_actor(algo: str, run: Path, cfg: EnvConfig) -> NumpyActor:
    """The actor of an SBX run from its ``actor.npz`` (:mod:`agents.training.actors`); ``model.zip``,
    which pickles the networks, is not read. The layer widths come from the run's ``config.yml``."""
    run_config = read_run_config(run)
    hyper = run_config.get("hyperparameters", {}) if isinstance(run_config.get("hyperparameters"), dict) else {}
    policy_kwargs = hyper.get("policy_kwargs", {}) or {}
    if isinstance(policy_kwargs, str):
        policy_kwargs = parse_literal(policy_kwargs, run / "config.yml", "policy_kwargs")
    net_arch = policy_kwargs.get("net_arch", SBX_DEFAULT_NET_ARCH) if isinstance(policy_kwargs, dict) else None
    if isinstance(net_arch, dict):
        net_arch = net_arch.get("pi")
    if not isinstance(net_arch, list) or not all(
        isinstance(w, int) and not isinstance(w, bool) and w > 0 for w in net_arch
    ):
        raise ValueError(
            f"{run / 'config.yml'}: policy_kwargs.net_arch of an {algo} run must list positive widths, got {short(net_arch)}"
        )
    obs_space, act_space = env_spaces(cfg)
    return load_actor(run / ACTOR_FILE, net_arch, obs_space, act_space)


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
