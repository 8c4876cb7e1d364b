"""Controllers for ``RoverSoilDrop-v0`` behind one interface: observation in, action out.

Every controller, trained or not, is a :class:`Controller`: ``reset(config)`` at the start of
an episode (the controller may read the rover's own parameters, which an engineer knows, but
never the soil), then ``act(obs) -> action`` each control period. ``env_overrides`` lists the
constructor arguments the evaluator must set for it (the paper's reference is the *undamped*
passive rover).

Controllers read the observation by name: the indices come from the env's observation spec
(:mod:`rover_soil_env.envs.spec`), never from literal positions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from agents import paths
from agents.algorithms import ALGOS
from rover_soil_env.checks import check_range
from rover_soil_env.envs.config import EnvConfig
from rover_soil_env.envs.spec import observation_index
from rover_soil_env.files import load_yaml

STROKE = observation_index("stroke")
STROKE_RATE = observation_index("stroke_rate")
BODY_VEL = observation_index("body_velocity")
WHEEL_DEPTH = observation_index("wheel_depth")
CONTACT = observation_index("contact")
LAST_ACTION = observation_index("last_action")


class Controller:
    """Base class: ``reset`` once per episode, ``act`` once per control period."""

    name: str = "controller"
    env_overrides: ClassVar[dict[str, Any]] = {}

    def reset(self, config: EnvConfig) -> None:
        """Start an episode with the env's configuration (rover parameters, limits)."""
        self.config = config

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Action in [-1, 1], shape (1,), float32."""
        raise NotImplementedError

    #: True when :meth:`act_batch` serves a whole batch of episodes (the evaluator then uses
    #: one instance for all of them instead of one copy per episode).
    batched: ClassVar[bool] = False

    def act_batch(self, obs: np.ndarray) -> np.ndarray:
        """Actions (N, 1) float32 for observations (N, n_obs), for a ``batched`` controller."""
        raise NotImplementedError

    def describe(self) -> str:
        return self.name


class Passive(Controller):
    """Zero actuator force: the passive suspension with the env's damping ratio."""

    name = "passive"
    batched: ClassVar[bool] = True

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(1, dtype=np.float32)

    def act_batch(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], 1), dtype=np.float32)


class PassiveUndamped(Passive):
    """The paper's reference: zero force on an undamped suspension (damping ratio 0)."""

    name = "passive-undamped"
    env_overrides: ClassVar[dict[str, Any]] = {"damping_ratio": 0.0}


@dataclass
class Pump(Controller):
    """Resonance (energy-pumping) controller with a ballistic launch.

    Logic, in contact with the rut bottom:

    * **pump**: push (``u = +push``, extending the suspension) while the body moves up and pull
      (``u = -pull``) while it moves down, i.e. force in phase with the body velocity: each
      stroke feeds energy into the body's oscillation on the spring, which the rut bottom
      carries; bang-bang on the sign of the measured body velocity keeps it at resonance
      whatever the soil.
    * **launch**: when the centre of mass moves up fast enough to coast to the standing height
      plus ``margin``, ``v_cm^2 >= 2 g (dz_cm + margin)`` with ``v_cm = (m_s/M) |v_s|`` (the
      wheel is at rest) and ``dz_cm = z_wheel + (m_s/M) stroke`` its height deficit, retract fully
      (``u = -1``): the reaction drops below zero, the wheel leaves the rut and is tucked up
      under the body while the rover coasts.
    * if the wheel lands again, pumping resumes.

    Before the first contact the actuator is off. Parameters are fractions of the force limit
    (``push``, ``pull``) and a height margin [m].
    """

    push: float = 1.0
    pull: float = 0.3
    margin: float = 0.01
    name: str = "pump"

    #: Allowed ranges of the parameters (fractions of the force limit; the margin in m).
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {"push": (0.0, 1.0), "pull": (0.0, 1.0), "margin": (0.0, 0.5)}

    def __post_init__(self) -> None:
        for key, (low, high) in self.RANGES.items():
            object.__setattr__(self, key, check_range(key, getattr(self, key), low, high))

    def reset(self, config: EnvConfig) -> None:
        super().reset(config)
        r = config.rover
        self._ms_over_m = r.m_s / r.total_mass
        self._g = r.gravity
        self._landed = False
        self._launched = False
        self._airborne = False

    def _launch_ready(self, obs: np.ndarray) -> bool:
        v_cm = -self._ms_over_m * float(obs[BODY_VEL])
        deficit = float(obs[WHEEL_DEPTH]) + self._ms_over_m * float(obs[STROKE])
        return v_cm > 0 and v_cm * v_cm >= 2.0 * self._g * max(deficit + self.margin, 0.0)

    def _push_limit(self, obs: np.ndarray) -> float:
        return self.push

    def act(self, obs: np.ndarray) -> np.ndarray:
        contact = obs[CONTACT] > 0.5
        self._landed |= contact
        if not self._landed:
            return np.zeros(1, dtype=np.float32)
        if self._launched and contact and self._airborne:
            self._launched = False  # fell back: pump again
        self._airborne = not contact
        if self._launched or (contact and self._launch_ready(obs)):
            self._launched = True
            return np.array([-1.0], dtype=np.float32)
        if obs[BODY_VEL] < 0.0:  # body moving up: push off the rut bottom
            return np.array([self._push_limit(obs)], dtype=np.float32)
        return np.array([-self.pull], dtype=np.float32)

    def describe(self) -> str:
        return f"{self.name}(push={self.push:g}, pull={self.pull:g}, margin={self.margin:g} m)"


@dataclass
class CapacityPump(Pump):
    """The pump controller with its force kept inside what the soil carries.

    The reaction the wheel needs to stay at rest is ``R = m_us g + k_s d + c_s d' + u``, all
    measured (stroke, stroke rate, last action) or known (rover parameters). While the wheel is
    stuck, ``0 <= R <= F(z_max)``; when the wheel sinks further in contact, the soil has just
    yielded at the current ``R``. The controller keeps the estimate ``F_hat`` = the largest
    ``R`` seen with the wheel at rest, lowered to the ``R`` at which a yield was seen, and
    bounds its force so that the predicted reaction stays in
    ``[hold * m_us g, safety * F_hat]``: pushing never digs the rut deeper than necessary, and
    pulling (which compresses the spring further on the down-stroke, storing energy for the
    push) never lifts the wheel before the launch.
    """

    pull: float = 1.0
    safety: float = 0.9
    hold: float = 1.0
    yield_depth: float = 2e-4
    name: str = "capacity-pump"

    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        **Pump.RANGES,
        "safety": (0.0, 1.0),
        "hold": (0.0, 10.0),
        "yield_depth": (0.0, 0.1),
    }

    def reset(self, config: EnvConfig) -> None:
        super().reset(config)
        r = config.rover
        self._r = r
        self._f_hat = 0.0
        self._last_depth: float | None = None
        self._stuck_seen = False

    def _passive_reaction(self, obs: np.ndarray) -> float:
        r = self._r
        d = float(obs[STROKE]) + r.static_compression
        return r.m_us * r.gravity + r.k_s * d + r.c_s * float(obs[STROKE_RATE])

    def _update_capacity(self, obs: np.ndarray) -> None:
        """Update ``_f_hat``, the estimate of the reaction the rut bottom carries [N]."""
        depth = float(obs[WHEEL_DEPTH])
        if obs[CONTACT] > 0.5:
            reaction = self._passive_reaction(obs) + float(obs[LAST_ACTION]) * self.config.force_limit
            sinking = self._last_depth is not None and depth > self._last_depth + self.yield_depth
            if sinking and self._stuck_seen:
                self._f_hat = reaction  # the soil yielded here
            elif not sinking:
                self._stuck_seen = True
                self._f_hat = max(self._f_hat, reaction)
        self._last_depth = depth

    def act(self, obs: np.ndarray) -> np.ndarray:
        self._update_capacity(obs)
        action = super().act(obs)
        if self._launched or obs[CONTACT] < 0.5:
            return action
        passive = self._passive_reaction(obs)
        f_lim = self.config.force_limit
        lo = (self.hold * self._r.m_us * self._r.gravity - passive) / f_lim
        hi = (self.safety * self._f_hat - passive) / f_lim
        return np.array([float(np.clip(action[0], min(lo, 0.0), max(hi, 0.0)))], dtype=np.float32)

    def describe(self) -> str:
        return (
            f"{self.name}(push={self.push:g}, pull={self.pull:g}, margin={self.margin:g} m, "
            f"safety={self.safety:g}, hold={self.hold:g})"
        )


CLASSICAL = {"passive": Passive, "passive-undamped": PassiveUndamped, "pump": Pump, "capacity-pump": CapacityPump}


def make_classical(spec: str, params: dict[str, dict[str, Any]] | None = None) -> Controller:
    """A classical controller by name (:data:`CLASSICAL`), with ``params[spec]`` as keyword arguments.

    ``params`` maps classical names to keyword arguments (the tuned values of the project config).
    """
    if spec not in CLASSICAL:
        raise ValueError(
            f"unknown controller {spec!r}; known: {sorted(CLASSICAL)}, 'ppo' and 'sac' (shipped), "
            f"ALGO:RUN_DIR with ALGO one of {list(ALGOS)}"
        )
    kwargs = dict((params or {}).get(spec, {}))
    cls = CLASSICAL[spec]
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ValueError(f"bad parameters for controller {spec!r}: {exc}") from None


#: Largest tuned-parameter file read [bytes] (package data of a few hundred bytes).
TUNED_MAX_BYTES = 1 * 2**20


def tuned_controller_params() -> dict[str, dict[str, Any]]:
    """Parameters of the classical controllers as tuned by ``rover-soil tune`` (package data)."""
    path = paths.DATA / "controllers.yml"
    if not path.is_file():
        return {}
    data = load_yaml(path, "tuned parameters", max_bytes=TUNED_MAX_BYTES) or {}
    return dict(data.get("controllers", {}))
