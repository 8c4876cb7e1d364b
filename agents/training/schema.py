"""Type and range rules of every configuration value, checked before any work starts.

Each rule names the allowed type and range; :func:`check_value` raises :class:`ValueError` with
the key, the value and the range, which the config loaders prefix with the file name. Keys
not listed are refused (at any depth).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from agents.algorithms import ALGORITHMS
from rover_soil_env.files import short

__all__ = [
    "HYPERPARAMETERS",
    "NORMALIZE",
    "POLICY_KWARGS",
    "Rule",
    "check_mapping",
    "check_net_arch",
    "check_value",
]


class ConfigError(ValueError):
    """A malformed configuration file; the message names the file and the key."""


@dataclass(frozen=True)
class Rule:
    """An allowed value: ``kind`` is ``int``, ``float``, ``bool``, ``schedule`` (a float or
    ``lin_<float>``), ``ent_coef`` (a float or ``auto``/``auto_<float>``), ``target_entropy``
    (a float or ``auto``), ``train_freq`` (an int or ``[int, "step" | "episode"]``) or
    ``optional_float`` (a float or null); numbers lie in ``[low, high]`` (``(low`` if ``low_open``)."""

    kind: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False

    def describe(self) -> str:
        lo = "(" if self.low_open else "["
        rng = f" in {lo}{self.low:g}, {self.high:g}]" if self.kind not in ("bool",) else ""
        extra = {
            "schedule": " or 'lin_<number>'",
            "ent_coef": " or 'auto' / 'auto_<number>'",
            "target_entropy": " or 'auto'",
            "train_freq": " or [int, 'step' | 'episode']",
            "optional_float": " or null",
        }.get(self.kind, "")
        base = {"int": "an integer", "bool": "true or false"}.get(self.kind, "a number")
        return f"{base}{rng}{extra}"


def _number(value: Any, rule: Rule, integer: bool) -> bool:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    if not math.isfinite(value) or (integer and value != int(value)):
        return False
    below = value <= rule.low if rule.low_open else value < rule.low
    return not below and value <= rule.high


def check_value(key: str, value: Any, rule: Rule) -> None:
    """Raise ``ValueError`` naming ``key``, the value and the allowed range if ``value`` breaks ``rule``."""
    ok: bool
    if rule.kind == "int":
        ok = _number(value, rule, True)
    elif rule.kind == "float":
        ok = _number(value, rule, False)
    elif rule.kind == "bool":
        ok = isinstance(value, bool)
    elif rule.kind == "optional_float":
        ok = value is None or _number(value, rule, False)
    elif rule.kind == "schedule":
        if isinstance(value, str) and value.startswith("lin_"):
            try:
                ok = _number(float(value[4:]), rule, False)
            except ValueError:
                ok = False
        else:
            ok = _number(value, rule, False)
    elif rule.kind == "ent_coef":
        if isinstance(value, str) and (value == "auto" or value.startswith("auto_")):
            try:
                ok = value == "auto" or _number(float(value[5:]), rule, False)
            except ValueError:
                ok = False
        else:
            ok = _number(value, rule, False)
    elif rule.kind == "target_entropy":
        ok = value == "auto" or (not isinstance(value, str) and _number(value, Rule("float"), False))
    elif rule.kind == "train_freq":
        if isinstance(value, list | tuple):
            ok = len(value) == 2 and _number(value[0], Rule("int", 1, 1e9), True) and value[1] in ("step", "episode")
        else:
            ok = _number(value, rule, True)
    else:  # pragma: no cover - a rule table error
        raise AssertionError(f"unknown rule kind {rule.kind!r}")
    if not ok:
        raise ValueError(f"key {key!r} must be {rule.describe()}, got {short(value)}")


def check_mapping(where: str, values: Mapping[str, Any], rules: Mapping[str, Rule]) -> None:
    """Every key of ``values`` known to ``rules`` and valid (``where`` prefixes the key in errors)."""
    unknown = sorted(set(values) - set(rules))
    if unknown:
        raise ValueError(f"unknown key(s) {[f'{where}{k}' for k in unknown]}; allowed: {sorted(rules)}")
    for key, value in values.items():
        check_value(f"{where}{key}", value, rules[key])


_COMMON = {
    "learning_rate": Rule("schedule", 0.0, 1.0, low_open=True),
    "gamma": Rule("float", 0.0, 1.0, low_open=True),
    "use_sde": Rule("bool"),
    "sde_sample_freq": Rule("int", -1, 1e9),
    "stats_window_size": Rule("int", 1, 1e6),
    "batch_size": Rule("int", 1, 1e7),
}

_OFF_POLICY = {
    **_COMMON,
    "buffer_size": Rule("int", 1, 1e9),
    "learning_starts": Rule("int", 0, 1e9),
    "train_freq": Rule("train_freq", 1, 1e9),
    "gradient_steps": Rule("int", -1, 1e6),
    "ent_coef": Rule("ent_coef", 0.0, 100.0, low_open=True),
    "target_entropy": Rule("target_entropy"),
    "use_sde_at_warmup": Rule("bool"),
    "optimize_memory_usage": Rule("bool"),
}
_OFF_POLICY_TARGET = {
    **_OFF_POLICY,
    "tau": Rule("float", 0.0, 1.0, low_open=True),
    "target_update_interval": Rule("int", 1, 1e9),
}

#: Hyperparameters of the algorithms' constructors that a config may set, with their rules.
HYPERPARAMETERS: dict[str, dict[str, Rule]] = {
    "ppo": {
        **_COMMON,
        "n_steps": Rule("int", 1, 1e7),
        "n_epochs": Rule("int", 1, 1e4),
        "gae_lambda": Rule("float", 0.0, 1.0),
        "clip_range": Rule("schedule", 0.0, 10.0, low_open=True),
        "clip_range_vf": Rule("optional_float", 0.0, 10.0, low_open=True),
        "normalize_advantage": Rule("bool"),
        "ent_coef": Rule("float", 0.0, 10.0),
        "vf_coef": Rule("float", 0.0, 100.0),
        "max_grad_norm": Rule("float", 0.0, 1e6, low_open=True),
        "target_kl": Rule("optional_float", 0.0, 100.0, low_open=True),
    },
    "sac": _OFF_POLICY_TARGET,
    "tqc": {**_OFF_POLICY_TARGET, "top_quantiles_to_drop_per_net": Rule("int", 0, 1e4)},
    # CrossQ has no target network (no tau, no target_update_interval); the actor learns every
    # policy_delay critic updates
    "crossq": {**_OFF_POLICY, "policy_delay": Rule("int", 1, 1e6)},
    # SBX's SAC: no target_update_interval or optimize_memory_usage; a separate critic learning rate
    "sbx-sac": {
        **{k: v for k, v in _OFF_POLICY_TARGET.items() if k not in ("target_update_interval", "optimize_memory_usage")},
        "qf_learning_rate": Rule("float", 0.0, 1.0, low_open=True),
        "policy_delay": Rule("int", 1, 1e6),
    },
}

# RecurrentPPO takes PPO's constructor arguments (its batch_size counts transitions of whole
# sequences, as PPO's does)
HYPERPARAMETERS["recurrent-ppo"] = dict(HYPERPARAMETERS["ppo"])

#: VecNormalize options a config's ``normalize`` may set.
NORMALIZE: dict[str, Rule] = {
    "norm_obs": Rule("bool"),
    "norm_reward": Rule("bool"),
    "gamma": Rule("float", 0.0, 1.0, low_open=True),
    "clip_obs": Rule("float", 0.0, 1e6, low_open=True),
    "clip_reward": Rule("float", 0.0, 1e6, low_open=True),
}

_OFF_POLICY_POLICY = {
    "log_std_init": Rule("float", -20.0, 5.0),
    "n_critics": Rule("int", 1, 100),
    "share_features_extractor": Rule("bool"),
    "use_expln": Rule("bool"),
}

#: ``policy_kwargs`` keys per algorithm (``net_arch`` and ``activation_fn`` are checked apart).
POLICY_KWARGS: dict[str, dict[str, Rule]] = {
    "ppo": {"log_std_init": Rule("float", -20.0, 5.0), "ortho_init": Rule("bool"), "full_std": Rule("bool")},
    "sac": _OFF_POLICY_POLICY,
    "tqc": {**_OFF_POLICY_POLICY, "n_quantiles": Rule("int", 1, 1000)},
    "crossq": {
        **_OFF_POLICY_POLICY,
        "batch_norm": Rule("bool"),
        "batch_norm_momentum": Rule("float", 0.0, 1.0, low_open=True),
        "batch_norm_eps": Rule("float", 0.0, 1.0, low_open=True),
        "renorm_warmup_steps": Rule("int", 0, 1e9),
    },
    # the LSTM of sb3-contrib's RecurrentActorCriticPolicy (one per network unless shared_lstm)
    "recurrent-ppo": {
        "log_std_init": Rule("float", -20.0, 5.0),
        "ortho_init": Rule("bool"),
        "full_std": Rule("bool"),
        "lstm_hidden_size": Rule("int", 1, 4096),
        "n_lstm_layers": Rule("int", 1, 16),
        "shared_lstm": Rule("bool"),
        "enable_critic_lstm": Rule("bool"),
    },
    # JAX networks: ReLU only (actor.npz), no torch activation_fn (_check_policy_kwargs)
    "sbx-sac": {
        "n_critics": Rule("int", 1, 100),
        "layer_norm": Rule("bool"),
        "dropout_rate": Rule("float", 0.0, 1.0),
    },
}


def check_net_arch(algo: str, value: Any) -> None:
    """``net_arch``: a list of layer widths, or (PPO) ``dict(pi=[...], vf=[...])`` / (SAC, TQC, CrossQ) ``dict(pi=[...], qf=[...])``."""
    heads = ("pi", ALGORITHMS[algo].critic_head)

    def widths(v: Any) -> bool:
        return isinstance(v, list) and all(_number(w, Rule("int", 1, 1e5), True) for w in v)

    if isinstance(value, dict):
        unknown = sorted(set(value) - set(heads))
        if unknown or not all(widths(v) for v in value.values()):
            raise ValueError(
                f"key 'policy_kwargs.net_arch' must be a list of layer widths or dict({heads[0]}=[...], {heads[1]}=[...]), got {short(value)}"
            )
    elif not widths(value):
        raise ValueError(f"key 'policy_kwargs.net_arch' must be a list of positive layer widths, got {short(value)}")
