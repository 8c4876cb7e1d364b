"""The one episode runner: a batch of scenarios, each played once by an actor, on ``RoverBatch``.

Used by every part of the application that needs episodes: the evaluation (one controller or
a plan replay on every scenario), the oracle (its candidate plans and the recorded seeds of
the closed-loop controllers) and the tuning of the classical controllers.

An episode is the env's: it starts from rest at the scenario's drop height, advances one
control period per step with the action clipped to [-1, 1] (as ``RoverSoilDrop-v0`` clips it),
and ends at its first termination (pull-out or burial) or after ``max_steps`` periods (the
env's 250, a truncation). What a rover does after its end is neither simulated nor recorded.
Controllers see the float32 observation the env returns; the metrics below use it too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, fields
from typing import Any, Protocol

import numpy as np

from rover_soil_env.envs import RoverBatch
from rover_soil_env.envs.config import EnvConfig, Scenarios
from rover_soil_env.envs.core import STAGE_NAME_ARRAY
from rover_soil_env.envs.hard import SensorNoise, variants_from_rows
from rover_soil_env.envs.spec import DEFAULT_MAX_EPISODE_STEPS, REWARD_NAMES, observation_index

BODY_ACCELERATION = observation_index("body_acceleration")
#: The second word of the noise stream's seed (the evaluation's noise on the hard tier).
NOISE_STREAM = 0x4015E
#: The info keys of a trace, one value per control period from the reset on (plus ``action``).
#: The stage code of the sinkage stage (``RoverBatch.stage_index``).
SINKAGE = list(STAGE_NAME_ARRAY).index("sinkage")
TRACE_KEYS = ("t", "z_s", "z_us", "soil_force", "stage", "rut_depth")


class Actor(Protocol):
    """What plays a batch: ``actor(step, obs, live)`` gives the actions of control period ``step``.

    ``obs`` is the (N, n_obs) float32 observation of every rover and ``live`` (N,) marks the
    episodes still running; the result has N actions (shape (N,) or (N, 1)), normalised (the
    runner clips them to [-1, 1]); actions of ended episodes are ignored.
    """

    def __call__(self, step: int, obs: np.ndarray, live: np.ndarray) -> np.ndarray: ...


class ResettableController(Protocol):
    """A controller as :class:`agents.control.controllers.Controller` defines it."""

    def reset(self, config: EnvConfig) -> None: ...

    def act(self, obs: np.ndarray) -> np.ndarray: ...


def open_loop(actions: np.ndarray) -> Actor:
    """Fixed plans, one row per scenario: ``actions`` (N, T); periods past ``T`` use 0."""
    plans = np.asarray(actions, dtype=np.float32)
    zeros = np.zeros(plans.shape[0], dtype=np.float32)

    def act(step: int, obs: np.ndarray, live: np.ndarray) -> np.ndarray:
        return plans[:, step] if step < plans.shape[1] else zeros

    return act


def per_rover(controllers: Sequence[ResettableController]) -> Actor:
    """One controller per scenario, each acting on its own observation (0 once its episode ended)."""
    zero = np.zeros(1, dtype=np.float32)

    def act(step: int, obs: np.ndarray, live: np.ndarray) -> np.ndarray:
        return np.stack([c.act(o) if alive else zero for c, o, alive in zip(controllers, obs, live)])

    return act


def batched(act_batch: Callable[[np.ndarray], np.ndarray]) -> Actor:
    """A controller that acts on the whole (N, n_obs) batch in one call (a trained policy)."""

    def act(step: int, obs: np.ndarray, live: np.ndarray) -> np.ndarray:
        return act_batch(obs)

    return act


@dataclass
class Outcome:
    """What the episodes of a batch gave, one entry per scenario (arrays of shape (N,)).

    The **impact** is over at the first period end after touchdown at which the wheel has left
    its first sinkage stage and the centre of mass is no longer falling (its velocity is up or
    zero): a wheel that bounces off the soil while the body still falls has not ended it.

    Attributes:
        ret: Episode return (undiscounted sum of rewards, the shaping term included) [-].
        task_return: The return without the shaping (progress) term: what the task pays [-].
        task_cost: The episode's task cost in the reward's exchange rates [-]: minus the sum of
            its time, energy, body-acceleration and rut terms (no success bonus, no burial
            penalty, no shaping); positive whenever the time term is.
        success: Pulled out.
        buried: Wheel buried.
        steps: Control periods until the episode ended (``max_steps`` if truncated).
        time: Time of the end [s].
        energy: Actuator energy ``int |u d'| dt`` [J].
        peak_accel: Largest control-period mean body acceleration (absolute) [m/s^2].
        impact_sinkage: Rut depth when the impact was over [m] (the rut at the end if it never was).
        final_rut: Rut depth at the end [m].
        clearance_shortfall: Wheel clearance missing at the closest approach [m] (0 on success):
            ``max(0, z_us + success_clearance)`` at the period end after the impact that comes
            closest to success, by the sum of both shortfalls; infinite if the impact never ended.
        cm_shortfall: Centre-of-mass height missing there [m] (0 on success):
            ``max(0, z_cm - z_cm_standing)``.
    """

    ret: np.ndarray
    task_return: np.ndarray
    task_cost: np.ndarray
    success: np.ndarray
    buried: np.ndarray
    steps: np.ndarray
    time: np.ndarray
    energy: np.ndarray
    peak_accel: np.ndarray
    impact_sinkage: np.ndarray
    final_rut: np.ndarray
    clearance_shortfall: np.ndarray
    cm_shortfall: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields by name (the arrays themselves, not copies)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def row(self, i: int) -> dict[str, float]:
        """Entry ``i`` as a dict of Python floats and bools."""
        return {k: (bool(v[i]) if v.dtype == bool else float(v[i])) for k, v in self.arrays().items()}

    def subset(self, rows: np.ndarray) -> Outcome:
        """The entries ``rows`` (an index or boolean array)."""
        return Outcome(**{k: v[rows] for k, v in self.arrays().items()})


#: Reward terms that make the task cost (their sum, negated) and those left out of the task return.
COST_TERMS = np.array([REWARD_NAMES.index(k) for k in ("time", "energy", "accel", "rut")])
SHAPING_TERMS = np.array([REWARD_NAMES.index("progress")])


class EpisodeMetrics:
    """Returns, task cost, peak body acceleration, impact sinkage and closest approach, step by step.

    Attributes:
        ret: Sum of rewards so far, shape (N,).
        task_return: Sum of rewards without the shaping term so far, shape (N,).
        task_cost: Minus the sum of the :data:`COST_TERMS` so far, shape (N,).
        peak_accel: Largest absolute control-period mean body acceleration so far [m/s^2].
        impact: Rut depth when the impact was over [m]; NaN before that (see :class:`Outcome`).
        clearance_shortfall, cm_shortfall: At the closest approach so far after the impact [m];
            NaN before the impact was over.
    """

    def __init__(self, count: int) -> None:
        self.ret = np.zeros(count)
        self.task_return = np.zeros(count)
        self.task_cost = np.zeros(count)
        self.peak_accel = np.zeros(count)
        self.impact = np.full(count, np.nan)
        self._was_sinking = np.zeros(count, dtype=bool)
        self._best = np.full(count, np.inf)
        self.clearance_shortfall = np.full(count, np.nan)
        self.cm_shortfall = np.full(count, np.nan)

    def update(
        self,
        live: np.ndarray,
        reward_terms: np.ndarray,
        body_accel: np.ndarray,
        sinking: np.ndarray,
        cm_velocity: np.ndarray,
        rut_depth: np.ndarray,
        shortfalls: tuple[np.ndarray, np.ndarray],
    ) -> None:
        """Add one control period of the ``live`` episodes: arrays of shape (N,), ``reward_terms``
        (N, N_REWARD_TERMS) in the spec's order, ``cm_velocity`` [m/s] down positive and
        ``shortfalls`` the batch's :meth:`~rover_soil_env.envs.batch.RoverBatch.success_shortfalls`."""
        terms = reward_terms[live]
        total = terms.sum(axis=1)
        self.ret[live] += total
        self.task_return[live] += total - terms[:, SHAPING_TERMS].sum(axis=1)
        self.task_cost[live] -= terms[:, COST_TERMS].sum(axis=1)
        self.peak_accel[live] = np.maximum(self.peak_accel[live], np.abs(body_accel[live]))
        over = live & self._was_sinking & ~sinking & (cm_velocity <= 0.0) & np.isnan(self.impact)
        self.impact[over] = rut_depth[over]
        self._was_sinking |= sinking & live
        # the approach is measured once the impact is over: at the touchdown, or at a bounce while
        # the body still falls, the wheel is near the surface, which says nothing of an escape
        clear, cm = shortfalls
        closer = live & ~np.isnan(self.impact) & (clear + cm < self._best)
        self._best[closer] = (clear + cm)[closer]
        self.clearance_shortfall[closer] = clear[closer]
        self.cm_shortfall[closer] = cm[closer]

    def impact_sinkage(self, rut_depth: np.ndarray) -> np.ndarray:
        """Impact sinkage [m], the current rut depth where the impact is not over."""
        return np.where(np.isnan(self.impact), rut_depth, self.impact)


@dataclass
class Played:
    """What :func:`play` returns: the outcome, and what was asked to be kept.

    Attributes:
        outcome: Per-scenario results.
        trace: Time series of the traced scenario (``TRACE_KEYS`` and ``action``), or None.
        actions: (N, max_steps) float32 actions as the actor gave them (before clipping; 0
            after an episode ended), or None.
    """

    outcome: Outcome
    trace: dict[str, list] | None = None
    actions: np.ndarray | None = None


def traced(batch: RoverBatch, i: int) -> dict[str, Any]:
    """The :data:`TRACE_KEYS` of rover ``i`` now (its ``info_one`` values)."""
    info = batch.info_one(i)
    return {k: info[k] for k in TRACE_KEYS}


def checked_actions(actions: np.ndarray, count: int, live: np.ndarray) -> np.ndarray:
    """An actor's actions as float32 of shape (N,), else ``ValueError`` naming what is wrong."""
    a = np.asarray(actions, dtype=np.float32)
    if a.shape not in ((count,), (count, 1)):
        raise ValueError(f"actions must have shape ({count}, 1), got {a.shape}")
    a = a.reshape(count)
    bad = live & ~np.isfinite(a)
    if np.any(bad):
        raise ValueError(f"actions must be finite, got non-finite values at scenarios {np.nonzero(bad)[0].tolist()}")
    return a


def final_outcome(
    batch: RoverBatch, metrics: EpisodeMetrics, success: np.ndarray, buried: np.ndarray, ended_at: np.ndarray
) -> Outcome:
    """The :class:`Outcome` of every episode of ``batch`` once all have ended (or the horizon passed)."""
    info = batch.info_arrays()
    clear, cm = metrics.clearance_shortfall, metrics.cm_shortfall
    clear[success] = 0.0
    cm[success] = 0.0
    never = np.isnan(clear)  # the impact never ended within the horizon
    return Outcome(
        ret=metrics.ret,
        task_return=metrics.task_return,
        task_cost=metrics.task_cost,
        success=success,
        buried=buried,
        steps=ended_at,
        time=info["t"],
        energy=info["actuator_work"],
        peak_accel=metrics.peak_accel,
        impact_sinkage=metrics.impact_sinkage(info["rut_depth"]),
        final_rut=info["rut_depth"],
        clearance_shortfall=np.where(never, np.inf, clear),
        cm_shortfall=np.where(never, np.inf, cm),
    )


def sensed(cfg: EnvConfig, noise: SensorNoise | None, noise_seed: int) -> Callable[[np.ndarray], np.ndarray]:
    """What the actor of :func:`play` sees of the batch's observations: float32, with ``noise``
    (drawn from ``default_rng([noise_seed, NOISE_STREAM])``, :meth:`SensorNoise.apply`)."""
    rng = np.random.default_rng([int(noise_seed), NOISE_STREAM])
    lo, hi = cfg.obs_bounds()

    def seen(clean: np.ndarray) -> np.ndarray:
        if noise is None:
            return clean.astype(np.float32)
        return noise.apply(clean, rng, lo, hi).astype(np.float32)

    return seen


def play(
    cfg: EnvConfig,
    scenarios: Scenarios,
    actor: Actor,
    max_steps: int = DEFAULT_MAX_EPISODE_STEPS,
    *,
    num_threads: int | None = 1,
    trace: int | None = None,
    record: bool = False,
    steps: Callable[[Iterable[int]], Iterable[int]] | None = None,
    noise: SensorNoise | None = None,
    noise_seed: int = 0,
    damping_ratio: float | None = None,
) -> Played:
    """One episode per scenario, all in one batch, played by ``actor``.

    Args:
        cfg: Env configuration (the controllers' env overrides already applied).
        scenarios: Soil and drop height per episode (arrays of shape (N,)).
        actor: Gives each period's actions (:func:`open_loop`, :func:`per_rover`, :func:`batched`).
        max_steps: Truncation [control periods] (the env's 250).
        num_threads: Threads of the compiled step (None: every core); results do not depend on it.
        trace: Index of a scenario whose time series to keep.
        record: Keep the actions the actor gave.
        steps: Wraps the step range (a progress bar).
        noise: Sensor noise on what the actor sees (the hard tier's; the metrics read the true
            values), drawn from ``default_rng([noise_seed, 0x4015E])``; None: none.
        damping_ratio: Overrides the damping ratio of every scenario's variant (the passive
            undamped reference on the hard tier: 0); ignored without variants.
    """

    count = len(scenarios.n)
    batch = RoverBatch(cfg, count, num_threads=num_threads)
    variants = None if scenarios.variant is None else variants_from_rows(scenarios.variant, cfg.rover, damping_ratio)
    batch.reset(np.arange(count), scenarios.n, scenarios.k1, scenarios.k2, scenarios.drop_height, variants)
    seen = sensed(cfg, noise, noise_seed)

    done = np.zeros(count, dtype=bool)
    success = np.zeros(count, dtype=bool)
    buried = np.zeros(count, dtype=bool)
    ended_at = np.full(count, max_steps)
    metrics = EpisodeMetrics(count)
    played = np.zeros((count, max_steps), dtype=np.float32) if record else None
    series = None if trace is None else {**{k: [v] for k, v in traced(batch, trace).items()}, "action": [0.0]}
    periods: Iterable[int] = range(max_steps) if steps is None else steps(range(max_steps))
    obs = batch.obs.astype(np.float32)
    for t in periods:
        live = ~done
        a = checked_actions(actor(t, seen(batch.obs) if noise is not None else obs, live), count, live)
        if played is not None:
            played[live, t] = a[live]
        batch.step(np.clip(a, -1.0, 1.0).astype(np.float64), live)
        obs = batch.obs.astype(np.float32)
        sinking = batch.stage_index() == SINKAGE
        metrics.update(
            live,
            batch.reward_term_values(),
            obs[:, BODY_ACCELERATION].astype(float),
            sinking,
            batch.centre_of_mass_velocity(),
            batch.rut_depth(),
            batch.success_shortfalls(),
        )
        if series is not None and trace is not None and live[trace]:
            for k, v in traced(batch, trace).items():
                series[k].append(v)
            series["action"].append(float(np.clip(a[trace], -1, 1)))
        ending = live & batch.terminated()
        success |= ending & batch.success()
        buried |= ending & batch.buried()
        ended_at[ending] = t + 1
        done |= ending
        if done.all():
            break
    return Played(final_outcome(batch, metrics, success, buried, ended_at), series, played)


def rollout(
    cfg: EnvConfig, scenarios: Scenarios, actions: np.ndarray, max_steps: int = DEFAULT_MAX_EPISODE_STEPS
) -> Outcome:
    """Open-loop action sequences, one per scenario: ``actions`` (N, T), periods past ``T`` use 0."""
    return play(cfg, scenarios, open_loop(actions), max_steps).outcome
