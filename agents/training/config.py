"""Training configs: RL Baselines3 Zoo hyperparameter YAMLs (the project config is :mod:`agents.training.project`).

Zoo format (``configs/ppo.yml``, ``configs/sac.yml``): one top-level key, the env id
(the tier: ``RoverSoilDrop-v0``, or ``RoverSoilDropHard-v0`` as in ``configs/ppo_hard.yml``),
holding zoo keys (``n_envs``, ``n_timesteps``, ``policy``,
``normalize``, ``policy_kwargs``, ``env_kwargs``, ``env_wrapper``, ``vec_env_wrapper``,
``frame_stack``) and constructor arguments of the Stable-Baselines3 algorithm. The same file
works with ``python -m rl_zoo3.train``.

Wrappers (:mod:`agents.training.wrappers`: :func:`~agents.training.wrappers.wrapper_entries`,
:func:`~agents.training.wrappers.resolve_wrappers`) are read as the zoo reads them
(``rl_zoo3.utils.get_wrapper_class``): ``"module.Class"``, ``{"module.Class": {kwargs}}`` or a
list of those, applied in list order. Naming a class imports its module, as the zoo does (an
import runs that installed module's top-level code; the YAML itself only holds names and
plain values), and the class must then be a subclass of ``gymnasium.Wrapper``
(``env_wrapper``) or of SB3's ``VecEnvWrapper`` (``vec_env_wrapper``) that accepts the given
keyword arguments; nothing else is called or instantiated while loading.

"""

from __future__ import annotations

import ast
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents import paths
from agents.algorithms import ALGORITHMS, ALGOS, is_algo
from agents.training.schema import (
    HYPERPARAMETERS,
    NORMALIZE,
    POLICY_KWARGS,
    ConfigError,
    Rule,
    check_mapping,
    check_net_arch,
    check_value,
)
from agents.training.wrappers import WrapperSpec, apply_wrappers, resolve_wrappers
from rover_soil_env.envs.config import EnvConfig
from rover_soil_env.envs.rover_soil_drop import env_spaces
from rover_soil_env.envs.spec import ENV_ID
from rover_soil_env.envs.tiers import TIERS, tier_config
from rover_soil_env.files import MAX_DEPTH, FileFormatError, parse_yaml, read_text, short

ZOO_KEYS = {
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "policy_kwargs",
    "env_kwargs",
    "env_wrapper",
    "frame_stack",
    "callback",
    "vec_env_wrapper",
    "normalize_kwargs",
}
#: Zoo keys `rover-soil train` refuses (valid for the zoo), and why.
UNSUPPORTED_ZOO_KEYS = {
    "normalize_kwargs": (
        "the zoo derives it from 'normalize' and passes a 'normalize_kwargs' key of a hyperparameter file to "
        "the algorithm, which rejects it; give the VecNormalize options as normalize: "
        "\"{'norm_obs': True, 'norm_reward': False}\""
    ),
    "callback": "training callbacks are not configurable in `rover-soil train`",
}
# zoo keys this project supports
SUPPORTED_ZOO_KEYS = ZOO_KEYS - set(UNSUPPORTED_ZOO_KEYS)
#: ``frame_stack``: the number of stacked observations (SB3 ``VecFrameStack``).
FRAME_STACK = Rule("int", 1, 1000)
FORBIDDEN_KEYS = {"seed", "device", "verbose", "tensorboard_log", "env"}
PACKAGE_DATA = paths.DATA
#: The configs shipped with the package (``configs/`` in the source tree links here).
PACKAGED_CONFIGS = paths.CONFIGS


def resolve_config_path(value: str | Path) -> Path:
    """A config path, or the name of a packaged config (``ppo``, ``sac.yml``, ``project``).

    An existing file wins; otherwise ``agents/configs/<name>[.yml]`` of the installed package.
    """
    path = Path(value)
    if path.is_file():
        return path
    name = path.name if path.suffix in (".yml", ".yaml") else f"{path.name}.yml"
    packaged = PACKAGED_CONFIGS / name
    if path.parent == Path(".") or str(path.parent) == "configs":
        if packaged.is_file():
            return packaged
    known = sorted(p.stem for p in PACKAGED_CONFIGS.glob("*.yml"))
    raise ConfigError(f"config file {value} does not exist (packaged configs: {known})")


@dataclass
class TrainConfig:
    """A validated zoo hyperparameter set for one algorithm.

    ``env_wrapper`` wraps each gym env (inside its ``Monitor``), ``vec_env_wrapper`` the VecEnv,
    then ``VecNormalize`` (``normalize``) and ``VecFrameStack(frame_stack)``: the zoo's order
    (``rl_zoo3.exp_manager.ExperimentManager.create_envs``).
    """

    path: Path
    algo: str
    n_envs: int
    n_timesteps: int
    policy: str
    normalize: dict[str, Any] | None
    policy_kwargs: dict[str, Any]
    env_kwargs: dict[str, Any]
    algo_kwargs: dict[str, Any]
    raw: dict[str, Any]
    env_wrapper: list[WrapperSpec] = field(default_factory=list)
    vec_env_wrapper: list[WrapperSpec] = field(default_factory=list)
    frame_stack: int | None = None
    #: The tier the config trains on: its top-level key (:data:`rover_soil_env.envs.tiers.TIERS`).
    env_id: str = ENV_ID

    def env_config(self) -> EnvConfig:
        """The :class:`~rover_soil_env.envs.config.EnvConfig` of the tier's env with ``env_kwargs``."""
        return tier_config(self.env_id, self.env_kwargs)

    def env_wrapper_fn(self) -> Callable[[Any], Any] | None:
        """The ``wrapper_class`` of ``make_vec_env`` that applies ``env_wrapper`` (None without one)."""
        if not self.env_wrapper:
            return None
        wrappers = list(self.env_wrapper)
        return lambda env: apply_wrappers(env, wrappers)

    def wrappers_document(self) -> dict[str, Any]:
        """The wrappers in zoo form, for the run's ``config.yml``."""
        return {
            "env_wrapper": [w.document() for w in self.env_wrapper],
            "vec_env_wrapper": [w.document() for w in self.vec_env_wrapper],
            "frame_stack": self.frame_stack,
        }


def algo_class(algo: str) -> Any:
    """The training class of ``algo`` (:data:`agents.algorithms.ALGOS`)."""
    if not is_algo(algo):
        raise ConfigError(f"--algo must be one of {list(ALGOS)}, got {algo!r}")
    return ALGORITHMS[algo].load_class()


def parse_literal(text: str, path: Path, key: str) -> Any:
    """Zoo-style string values like ``"dict(net_arch=[64, 64])"`` (no code execution).

    Accepted: ``dict(keyword=...)``, ``{...}``, lists, tuples, literals, a minus sign before a
    number and ``nn.<Activation>``, nested at most :data:`rover_soil_env.files.MAX_DEPTH` levels.

    Raises:
        ConfigError: naming the file and the key, with the value cut to a short echo; never a
            ``RecursionError`` (Python's parser gives one for a few thousand minus signs).
    """
    what = f"{path}: key {key!r}"
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ConfigError(f"{what}: cannot parse {short(text)} ({exc.msg})") from None
    except RecursionError:
        raise ConfigError(f"{what}: cannot parse {short(text)} (nested too deep)") from None
    except MemoryError:
        raise ConfigError(f"{what}: cannot parse {short(text)} (too large)") from None
    except ValueError as exc:  # null bytes, before Python 3.12
        raise ConfigError(f"{what}: cannot parse {short(text)} ({exc})") from None

    def convert(node: ast.AST, depth: int = 1) -> Any:
        if depth > MAX_DEPTH:
            raise ConfigError(f"{what}: {short(text)} is nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
            if any(kw.arg is None for kw in node.keywords):
                raise ConfigError(f"{what}: dict(**...) is not allowed in {short(text)}")
            return {kw.arg: convert(kw.value, depth + 1) for kw in node.keywords}
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "nn":
            import torch.nn as nn

            if not hasattr(nn, node.attr):
                raise ConfigError(f"{what}: unknown torch.nn.{short(node.attr)}")
            return getattr(nn, node.attr)
        if isinstance(node, ast.Dict):
            out = {}
            for k, v in zip(node.keys, node.values):
                if k is None:
                    raise ConfigError(f"{what}: {{**...}} is not allowed in {short(text)}")
                name = convert(k, depth + 1)
                if not isinstance(name, str | int | float | bool | None):
                    raise ConfigError(
                        f"{what}: a mapping key must be a plain value, got {short(name)} in {short(text)}"
                    )
                out[name] = convert(v, depth + 1)
            return out
        if isinstance(node, ast.List):
            return [convert(e, depth + 1) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(convert(e, depth + 1) for e in node.elts)
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            value = convert(node.operand, depth + 1)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"{what}: a minus sign goes before a number, not {short(value)}, in {short(text)}")
            return -value
        raise ConfigError(f"{what}: only dict(...), literals and nn.<Activation> are allowed in {short(text)}")

    return convert(tree.body)


def parse_schedule(value: Any, path: Path, key: str):
    """Zoo's ``lin_3e-4`` linear schedules, or a plain float."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            raise ConfigError(f"{path}: key {key!r}: bad linear schedule {value!r}") from None
        return lambda progress: progress * start
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    raise ConfigError(f"{path}: key {key!r}: expected a number or 'lin_<number>', got {short(value)}")


#: Largest training or project config read [bytes].
CONFIG_MAX_BYTES = 1 * 2**20


def load_yaml(path: str | Path) -> Any:
    """A config file, read safely and bounded (:func:`rover_soil_env.files.load_yaml`).

    Raises:
        ConfigError: missing or not a regular file, over 1 MiB, not UTF-8, not valid YAML, YAML
            aliases or anchors, duplicate keys, nesting deeper than 32 levels; naming the file.
    """
    path = Path(path)
    try:
        text = read_text(path, "config file", max_bytes=CONFIG_MAX_BYTES)
        return parse_yaml(text, str(path))
    except FileFormatError as exc:
        raise ConfigError(str(exc)) from None


def load_train_config(path: str | Path, algo: str) -> TrainConfig:
    """Load and validate a zoo hyperparameter file for ``algo``.

    Raises:
        ConfigError: naming the file and the offending key.
    """
    path = resolve_config_path(path)
    return train_config_from_data(load_yaml(path), path, algo)


def train_config_from_data(data: Any, path: Path, algo: str) -> TrainConfig:
    """Validate the parsed content ``data`` of a zoo hyperparameter file ``path`` for ``algo``.

    ``path`` names the file in errors (:mod:`agents.studies.config` validates merged configs of a
    sweep this way before writing them).

    Raises:
        ConfigError: naming the file and the offending key.
    """
    env_id, hp = _hyperparameters(data, path)
    _check_hyperparameter_keys(hp, path, algo)
    n_envs = _positive_int(hp, path, "n_envs", 1)
    check_n_envs(n_envs, f"{path}: key 'n_envs'")
    n_timesteps = _positive_int(hp, path, "n_timesteps")
    policy = hp["policy"]
    expected = ALGORITHMS[algo].policy
    if policy != expected:
        raise ConfigError(
            f"{path}: key 'policy' must be {expected!r} for {algo} on this vector observation, got {short(policy)}"
        )
    normalize = _normalize_option(hp, path)
    policy_kwargs = _policy_kwargs_option(hp, path, algo)
    env_kwargs = hp.get("env_kwargs", {}) or {}
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"{path}: key 'env_kwargs' must be a mapping, got {short(env_kwargs)}")
    check_env_kwargs(path, "env_kwargs", env_kwargs, env_id)
    env_wrapper = resolve_wrappers(hp.get("env_wrapper"), path, "env_wrapper")
    vec_env_wrapper = resolve_wrappers(hp.get("vec_env_wrapper"), path, "vec_env_wrapper")
    frame_stack = frame_stack_option(hp, path)
    if ALGORITHMS[algo].off_policy and (frame_stack or 1) > 1 and normalize is not None:
        raise ConfigError(
            f"{path}: key 'frame_stack' ({frame_stack}) with 'normalize' is not supported for {algo}: SB3's "
            "off-policy learners store VecNormalize's original observations in their replay buffer, which the "
            "VecFrameStack over it has not stacked; drop one of the two keys"
        )
    if not ALGORITHMS[algo].off_policy:
        rollout = int(hp.get("n_steps", 2048)) * n_envs
        if rollout < 2 or int(hp.get("batch_size", 64)) > rollout:
            raise ConfigError(
                f"{path}: key 'batch_size' must be at most n_steps * n_envs = {rollout} (and n_steps * n_envs >= 2), "
                f"got {hp.get('batch_size', 64)!r}"
            )
    cfg = TrainConfig(
        path=path,
        algo=algo,
        n_envs=n_envs,
        n_timesteps=n_timesteps,
        policy=policy,
        normalize=normalize,
        policy_kwargs=policy_kwargs,
        env_kwargs=env_kwargs,
        algo_kwargs=_as_integers(_algo_kwargs(hp, path), HYPERPARAMETERS[algo]),
        raw=hp,
        env_wrapper=env_wrapper,
        vec_env_wrapper=vec_env_wrapper,
        frame_stack=frame_stack,
        env_id=env_id,
    )
    check_buffer_size(cfg)
    return cfg


def config_env_id(data: Any, path: Path) -> str:
    """The one top-level key of a zoo file: the env id of its tier (:data:`~rover_soil_env.envs.tiers.TIERS`)."""
    keys = sorted(map(str, data)) if isinstance(data, dict) else []
    found = f"; found {keys}" if keys else ""
    tiers = [k for k in keys if k in TIERS]
    if len(keys) != 1 or not tiers:
        raise ConfigError(
            f"{path}: expected one top-level key, an env id of {list(TIERS)} (RL Zoo format); a file holds one env "
            f"id{found}"
        )
    return tiers[0]


def _hyperparameters(data: Any, path: Path) -> tuple[str, dict[str, Any]]:
    """The env id and the hyperparameter mapping under it, the one top-level key of a zoo file."""
    env_id = config_env_id(data, path)
    hp = data[env_id]
    if not isinstance(hp, dict):
        raise ConfigError(f"{path}: key {env_id!r} must hold a mapping of hyperparameters")
    return env_id, hp


def _check_hyperparameter_keys(hp: dict[str, Any], path: Path, algo: str) -> None:
    """Each key of ``hp`` is a supported zoo key or a supported argument of ``algo``, with a valid
    value; ``n_timesteps`` and ``policy`` are there."""
    cls = algo_class(algo)
    ctor = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env"}
    rules = HYPERPARAMETERS[algo]
    for key in hp:
        if key in FORBIDDEN_KEYS:
            raise ConfigError(f"{path}: key {key!r} does not belong in a hyperparameter file (use the command line)")
        if key in ZOO_KEYS and key not in SUPPORTED_ZOO_KEYS:
            raise ConfigError(
                f"{path}: zoo key {key!r} is not supported by `rover-soil train`: {UNSUPPORTED_ZOO_KEYS[key]}"
            )
        if key not in ZOO_KEYS and key not in ctor:
            raise ConfigError(f"{path}: key {key!r} is neither a zoo key nor a {cls.__name__} argument")
        if key not in ZOO_KEYS and key not in rules:
            raise ConfigError(
                f"{path}: key {key!r} is a {cls.__name__} argument this project does not support; "
                f"supported: {sorted(rules)}"
            )
        if key in rules:
            try:
                check_value(key, hp[key], rules[key])
            except ValueError as exc:
                raise ConfigError(f"{path}: {exc}") from None
    for key in ("n_timesteps", "policy"):
        if key not in hp:
            raise ConfigError(f"{path}: missing required key {key!r}")


def _positive_int(hp: dict[str, Any], path: Path, key: str, default: int | None = None) -> int:
    """``hp[key]`` (or ``default``) as an int: a positive whole number, such as 64 or 1e6."""
    value = hp.get(key, default)
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value != int(value)
        or value < 1
    ):
        raise ConfigError(f"{path}: key {key!r} must be a positive integer, got {short(value)}")
    return int(value)


def _normalize_option(hp: dict[str, Any], path: Path) -> dict[str, Any] | None:
    """The ``VecNormalize`` options of ``normalize`` (true: observations and rewards), or None."""
    normalize = hp.get("normalize", False)
    if isinstance(normalize, str):
        normalize = parse_literal(normalize, path, "normalize")
    if normalize is True:
        return {"norm_obs": True, "norm_reward": True}
    if normalize is False or normalize is None:
        return None
    if not isinstance(normalize, dict):
        raise ConfigError(
            f"{path}: key 'normalize' must be true/false or a dict of VecNormalize options, got {short(normalize)}"
        )
    try:
        check_mapping("normalize.", normalize, NORMALIZE)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return normalize


def _as_integers(values: dict[str, Any], rules: dict[str, Rule]) -> dict[str, Any]:
    """``values`` with every value of an integer rule as an ``int`` (the rules accept whole-number
    floats, 64.0 or 1e4, which torch and SB3 would refuse as sizes)."""
    return {
        k: int(v) if k in rules and rules[k].kind == "int" and isinstance(v, float) else v for k, v in values.items()
    }


def _policy_kwargs_option(hp: dict[str, Any], path: Path, algo: str) -> dict[str, Any]:
    """The checked ``policy_kwargs`` of ``hp`` (a dict, or a zoo-style string of one), integer
    values (layer widths, LSTM sizes) as ints."""
    policy_kwargs = hp.get("policy_kwargs", {})
    if isinstance(policy_kwargs, str):
        policy_kwargs = parse_literal(policy_kwargs, path, "policy_kwargs")
    if not isinstance(policy_kwargs, dict):
        raise ConfigError(f"{path}: key 'policy_kwargs' must be a dict, got {short(policy_kwargs)}")
    try:
        _check_policy_kwargs(algo, policy_kwargs)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    policy_kwargs = _as_integers(policy_kwargs, POLICY_KWARGS[algo])
    arch = policy_kwargs.get("net_arch")
    if isinstance(arch, list):
        policy_kwargs["net_arch"] = [int(w) for w in arch]
    elif isinstance(arch, dict):
        policy_kwargs["net_arch"] = {head: [int(w) for w in widths] for head, widths in arch.items()}
    return policy_kwargs


def frame_stack_option(hp: dict[str, Any], path: Path) -> int | None:
    """The checked ``frame_stack`` of ``hp`` (hyperparameters of a config or a run) as an int, or
    None without one; :class:`ConfigError` naming ``path`` otherwise."""
    frame_stack = hp.get("frame_stack")
    if frame_stack is None:
        return None
    try:
        check_value("frame_stack", frame_stack, FRAME_STACK)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return int(frame_stack)


def _algo_kwargs(hp: dict[str, Any], path: Path) -> dict[str, Any]:
    """The algorithm's constructor arguments of ``hp``: schedules parsed, ``train_freq`` a tuple as SB3 wants."""
    algo_kwargs = {k: v for k, v in hp.items() if k not in ZOO_KEYS}
    for key in ("learning_rate", "clip_range"):
        if key in algo_kwargs:
            algo_kwargs[key] = parse_schedule(algo_kwargs[key], path, key)
    if "train_freq" in algo_kwargs and isinstance(algo_kwargs["train_freq"], list):
        algo_kwargs["train_freq"] = tuple(algo_kwargs["train_freq"])
    return algo_kwargs


#: Largest buffer a training config may make Stable-Baselines3 allocate when the model is built
#: [bytes]: PPO's rollout buffer or SAC's replay buffer, sized by :func:`buffer_bytes`. 16 GiB is
#: a sanity bound, not a fit-in-memory check: the shipped configs need 0.2 MB (PPO: 64 envs x
#: n_steps 64) and 22 MB (SAC: buffer_size 300,000), and SB3's defaults 2048 x n_envs transitions
#: or 1e6, tens of MB; the audit's n_steps 1e7 x n_envs 1e5 asked for 51 TiB and died in a MemoryError.
MAX_BUFFER_BYTES = 16 * 2**30


def _default(cfg: TrainConfig, key: str) -> Any:
    """``key`` of the config, else the algorithm's default (its constructor's signature; None if it has no such argument)."""
    if key in cfg.raw:
        return cfg.raw[key]
    parameter = inspect.signature(algo_class(cfg.algo).__init__).parameters.get(key)
    return None if parameter is None else parameter.default


def buffer_bytes(cfg: TrainConfig) -> tuple[int, int, int]:
    """``(transitions, bytes per transition, bytes)`` of the buffer SB3 allocates up front for ``cfg``.

    As Stable-Baselines3 lays them out (``stable_baselines3.common.buffers``), for an observation
    of ``o`` and an action of ``a`` numbers (float32 here; ``o`` as the env gives it, times
    ``frame_stack``; an ``env_wrapper`` that enlarges observations is not counted):

    * PPO, ``RolloutBuffer``: ``n_steps * n_envs`` transitions of ``o + a + 6`` float32 (reward,
      return, episode start, value, log-probability, advantage);
    * SAC, ``ReplayBuffer``: ``max(buffer_size // n_envs, 1) * n_envs`` transitions of
      ``2 o + a + 3`` float32 (observation, next observation, reward, done, timeout;
      ``o + a + 3`` with ``optimize_memory_usage``).

    * RecurrentPPO, ``RecurrentRolloutBuffer``: PPO's, plus the LSTM states of the actor and the
      critic (hidden and cell: 4 x ``n_lstm_layers`` x ``lstm_hidden_size`` float32).

    With the default 7 observations and 1 action: 56 bytes per PPO transition, 72 per SAC one.
    """

    obs_space, act_space = env_spaces(cfg.env_config())
    obs = int(obs_space.shape[0]) * (cfg.frame_stack or 1) * obs_space.dtype.itemsize
    act = int(act_space.shape[0]) * act_space.dtype.itemsize
    if not ALGORITHMS[cfg.algo].off_policy:
        transitions = int(_default(cfg, "n_steps")) * cfg.n_envs
        per = obs + act + 6 * 4
        if ALGORITHMS[cfg.algo].recurrent:
            lstm = cfg.policy_kwargs
            per += 4 * int(lstm.get("n_lstm_layers", 1)) * int(lstm.get("lstm_hidden_size", 256)) * 4
    else:
        transitions = max(int(_default(cfg, "buffer_size")) // cfg.n_envs, 1) * cfg.n_envs
        per = (1 if _default(cfg, "optimize_memory_usage") else 2) * obs + act + 3 * 4
    return transitions, per, transitions * per


def _amount(n: int) -> str:
    """``n`` with thousands separators, or as ``d.dde+N`` when it has more than 16 digits (any size)."""
    digits = str(n)
    return f"{n:,}" if len(digits) <= 16 else f"{digits[0]}.{digits[1:3]}e+{len(digits) - 1}"


def _bytes(n: int) -> str:
    """``n`` bytes in binary units (MiB to PiB), or as :func:`_amount` beyond."""
    for name, size in (("PiB", 2**50), ("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if size <= n < 10**9 * size:
            return f"{n / size:,.1f} {name}"
    return f"{_amount(n)} bytes"


#: The most envs a training run steps at once. The native batch grew the process by 104 MB for
#: 65,536 rovers (1.6 kB each, after a reset and a step; measured 2026-12-18); the audit's 1e8
#: ran the machine out of memory while the envs were built, before any buffer existed.
MAX_N_ENVS = 65_536


def check_n_envs(n_envs: int, where: str) -> None:
    """Refuse ``n_envs`` outside ``[1, MAX_N_ENVS]``, naming ``where`` it came from."""
    if not 1 <= n_envs <= MAX_N_ENVS:
        raise ConfigError(f"{where} must be in [1, {MAX_N_ENVS:,}], got {n_envs:,}")


def check_buffer_size(cfg: TrainConfig, n_envs_from: str = "key 'n_envs'") -> None:
    """Refuse a config whose buffer (:func:`buffer_bytes`) exceeds :data:`MAX_BUFFER_BYTES`, before
    anything is built. ``n_envs_from`` names where ``cfg.n_envs`` came from (``--n-envs``).

    Raises:
        ConfigError: naming the file, the keys, the size and the bound.
    """
    transitions, per, total = buffer_bytes(cfg)
    if total <= MAX_BUFFER_BYTES:
        return
    bound = f"at most {MAX_BUFFER_BYTES:,} bytes ({_bytes(MAX_BUFFER_BYTES)}) are allowed"
    if not ALGORITHMS[cfg.algo].off_policy:
        n_steps = int(_default(cfg, "n_steps"))
        lstm = " (with the LSTM states of policy_kwargs lstm_hidden_size and n_lstm_layers)"
        raise ConfigError(
            f"{cfg.path}: key 'n_steps' and {n_envs_from}{lstm if ALGORITHMS[cfg.algo].recurrent else ''}: the "
            "rollout buffer of n_steps * n_envs = "
            f"{_amount(n_steps)} * {_amount(cfg.n_envs)} = {_amount(transitions)} transitions of {per} bytes is "
            f"{_amount(total)} bytes ({_bytes(total)}); {bound}"
        )
    raise ConfigError(
        f"{cfg.path}: key 'buffer_size' (with {n_envs_from} = {_amount(cfg.n_envs)}): the replay buffer of "
        f"{_amount(transitions)} transitions of {per} bytes is {_amount(total)} bytes ({_bytes(total)}); {bound}"
    )


def _check_policy_kwargs(algo: str, policy_kwargs: dict[str, Any]) -> None:
    rules = POLICY_KWARGS[algo]
    unknown = sorted(set(policy_kwargs) - set(rules) - {"net_arch", "activation_fn"})
    if unknown:
        raise ValueError(
            f"unknown key(s) {[f'policy_kwargs.{k}' for k in unknown]}; allowed: {sorted({*rules, 'net_arch', 'activation_fn'})}"
        )
    if policy_kwargs.get("shared_lstm") and policy_kwargs.get("enable_critic_lstm", True):
        raise ValueError(
            "key 'policy_kwargs.shared_lstm': True needs enable_critic_lstm=False (sb3-contrib's RecurrentPPO: the "
            "critic uses either the shared LSTM or its own, and enable_critic_lstm defaults to True)"
        )
    for key, value in policy_kwargs.items():
        if key == "net_arch":
            check_net_arch(algo, value)
        elif key == "activation_fn":
            if ALGORITHMS[algo].framework != "torch":
                raise ValueError(
                    f"key 'policy_kwargs.activation_fn' is not allowed for {algo} (a JAX learner: its actor is saved "
                    "as plain arrays with ReLU layers, the default)"
                )
            if not (isinstance(value, type) and value.__module__.startswith("torch.nn")):
                raise ValueError(f"key 'policy_kwargs.activation_fn' must be nn.<Activation>, got {short(value)}")
        else:
            check_value(f"policy_kwargs.{key}", value, rules[key])


def check_env_kwargs(path: str | Path, key: str, env_kwargs: dict[str, Any], env_id: str = ENV_ID) -> None:
    """Build the configuration of tier ``env_id`` once so that a bad env argument fails now, naming file and key."""

    try:
        tier_config(env_id, env_kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{path}: key {key!r}: {exc}") from None
