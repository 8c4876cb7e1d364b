"""The ``oracle``: an upper bound that knows the soil and plans the whole episode.

Not realisable on a rover: it knows the scenario (soil n, k1, k2 and drop height) and plans
with the env's own physics, then replays its plan open loop. It tells how far a controller is
from what the physics allows.

For each scenario it searches action sequences (one action per control period, 250 periods)
to maximise the env's return, the undiscounted sum of rewards of ``RoverSoilDrop-v0``:

1. **Seeds**: the closed-loop action sequences of the classical controllers (pump and
   capacity-pump at their tuned parameters, variants that retract or push before the first
   contact, and zero force), run on the scenario; their replay gives the same episode.
2. **Cross-entropy search** (Rubinstein's CEM) around the best candidate: each round samples
   ``population`` sequences from a Gaussian around the mean with smooth (knot-interpolated)
   and white perturbations, clipped to [-1, 1], rolls them out in one batch of
   :class:`rover_soil_env.envs.RoverBatch` (every candidate of every scenario in one compiled
   step) and refits mean and spread to the elites.
3. **Refinement** step by step: every action of the best plan up to its end is tried at
   -1, 0, +1 and +-0.25 around it, and improvements are kept (coordinate ascent).

Elites are ranked by the return among successful candidates; a successful candidate beats
every failed one, and failed candidates are ranked by their closest approach to success (the
sum of the wheel-clearance and centre-of-mass shortfalls, which the return of a stuck wheel
barely sees). The plan returned is the best by return of everything tried.

The search is deterministic for a given ``seed``: scenario ``i`` draws from
``numpy.random.default_rng([seed, i])`` and rovers in a batch do not interact, so the plan of a
scenario does not depend on which others share its batch or on the number of processes.
:func:`plan_scenarios` spreads the scenarios over a process pool.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.control.controllers import CapacityPump, Passive, Pump, tuned_controller_params
from agents.control.rollout import Outcome, per_rover, play, rollout
from agents.control.scenarios import repeat, take
from agents.processes import available_workers, process_pool, stop_pool
from rover_soil_env.dynamics import RoverSimulator
from rover_soil_env.envs.config import EnvConfig, Scenarios
from rover_soil_env.envs.spec import DEFAULT_MAX_EPISODE_STEPS, observation_index
from rover_soil_env.soil import SoilParameters

BODY_ACCELERATION = observation_index("body_acceleration")
CONTACT = observation_index("contact")
WHEEL_DEPTH = observation_index("wheel_depth")

#: Rank offset of a successful candidate over any failed one (returns lie within +-100).
SUCCESS_RANK = 1e3


@dataclass(frozen=True)
class OracleSettings:
    """Search budget of the oracle.

    Attributes:
        population: Candidates per CEM round and scenario.
        rounds: CEM rounds per scenario (``hard_rounds`` for a scenario no seed solves).
        hard_rounds: CEM rounds for scenarios that no seed solves.
        elite_fraction: Share of a round kept as elites.
        knot_spacing: Control periods between the knots of the smooth perturbations.
        initial_std: Initial spread of the actions (in action units).
        min_std: Floor of the spread.
        refine_passes: Passes of step-by-step refinement.
        horizon: Control periods planned (the env truncates after 250).
        seed: Base seed of the search.
    """

    population: int = 64
    rounds: int = 12
    hard_rounds: int = 60
    elite_fraction: float = 0.125
    knot_spacing: int = 3
    initial_std: float = 0.6
    min_std: float = 0.05
    refine_passes: int = 2
    horizon: int = DEFAULT_MAX_EPISODE_STEPS
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("population", "knot_spacing", "horizon"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("rounds", "hard_rounds", "refine_passes"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        if not 0.0 < self.elite_fraction <= 1.0:
            raise ValueError(f"elite_fraction must lie in (0, 1], got {self.elite_fraction!r}")
        if not 0.0 < self.min_std <= self.initial_std:
            raise ValueError(f"need 0 < min_std <= initial_std, got {self.min_std!r}, {self.initial_std!r}")
        if self.horizon > DEFAULT_MAX_EPISODE_STEPS:
            raise ValueError(f"horizon must be <= {DEFAULT_MAX_EPISODE_STEPS}, got {self.horizon}")


def search_rank(outcome: Outcome) -> np.ndarray:
    """Search rank: return among successes, above every failure; failures by closest approach."""
    approach = -(outcome.clearance_shortfall + outcome.cm_shortfall)
    return np.where(outcome.success, SUCCESS_RANK + outcome.ret, -SUCCESS_RANK + approach + 1e-3 * outcome.ret)


# --------------------------------------------------------------------------------------
# seeds: closed-loop classical controllers, recorded
# --------------------------------------------------------------------------------------


@dataclass
class _PreContact:
    """A controller that holds ``pre`` until the first contact, then acts as ``inner``."""

    inner: Any
    pre: float
    landed: bool = field(default=False)

    def reset(self, config: EnvConfig) -> None:
        self.inner.reset(config)
        self.landed = False

    def act(self, obs: np.ndarray) -> np.ndarray:
        self.landed |= bool(obs[CONTACT] > 0.5)
        inner = self.inner.act(obs)  # keeps the inner controller's state current
        return inner if self.landed else np.array([self.pre], dtype=np.float32)


@dataclass
class KnownCapacityPump(CapacityPump):
    """capacity-pump told the soil's true capacity ``F(z_max)`` at its rut (an oracle's knowledge).

    ``loading_force`` is the loading curve ``F(z)`` [N] of the scenario's soil
    (:meth:`rover_soil_env.dynamics.RoverSimulator.loading_force`); it replaces the estimate
    ``F_hat`` that a rover would have to make from its measurements.
    """

    loading_force: Callable[[float], float] | None = field(default=None, repr=False)

    def reset(self, config: EnvConfig) -> None:
        super().reset(config)
        self._z_max = 0.0

    def _update_capacity(self, obs: np.ndarray) -> None:
        assert self.loading_force is not None, "KnownCapacityPump needs the soil's loading_force"
        self._z_max = max(self._z_max, float(obs[WHEEL_DEPTH]))
        self._f_hat = self.loading_force(self._z_max) if self._z_max > 0.0 else 0.0


#: Parameters of the known-capacity seeds: (safety, hold, margin, pull) grid.
KNOWN_CAPACITY_GRID = [
    (safety, hold, margin, pull)
    for safety in (0.9, 0.97, 1.0)
    for hold in (0.5, 1.0)
    for margin in (0.0, 0.02)
    for pull in (0.6, 1.0)
]


def seed_controllers(params: dict[str, dict[str, Any]] | None = None) -> list[tuple[str, Any]]:
    """The closed-loop controllers whose recorded sequences seed the search.

    Returns ``(label, factory)`` pairs; ``factory(loading_force)`` builds a fresh controller for
    a scenario, given its soil's loading curve ``F(z)`` (only the known-capacity family reads it).
    """
    tuned = tuned_controller_params() if params is None else params
    pump = tuned.get("pump", {})
    cap = tuned.get("capacity-pump", {})
    out: list[tuple[str, Any]] = [
        ("passive", lambda force: Passive()),
        ("pump", lambda force: Pump(**pump)),
        ("capacity-pump", lambda force: CapacityPump(**cap)),
    ]
    for pull in (0.3, 1.0):
        for margin in (0.0, 0.02, 0.05):
            out.append((f"pump(pull={pull}, margin={margin})", lambda force, p=pull, m=margin: Pump(pull=p, margin=m)))
    for pre in (-1.0, 1.0):
        out.append((f"{pre:+g} before contact, then pump", lambda force, p=pre: _PreContact(Pump(**pump), p)))
        out.append(
            (
                f"{pre:+g} before contact, then capacity-pump",
                lambda force, p=pre: _PreContact(CapacityPump(**cap), p),
            )
        )
    for safety, hold, margin, pull in KNOWN_CAPACITY_GRID:
        kw = {"safety": safety, "hold": hold, "margin": margin, "pull": pull}
        label = "known-capacity pump(" + ", ".join(f"{k}={v:g}" for k, v in kw.items()) + ")"
        out.append((label, lambda force, kw=kw: KnownCapacityPump(loading_force=force, **kw)))
        out.append(
            (
                "-1 before contact, then " + label,
                lambda force, kw=kw: _PreContact(KnownCapacityPump(loading_force=force, **kw), -1.0),
            )
        )
    return out


def record_closed_loop(cfg: EnvConfig, scenarios: Scenarios, factories: Sequence[Any]) -> np.ndarray:
    """The action sequences (K, S, T) that ``K`` closed-loop controllers play on ``S`` scenarios.

    ``factories[k](loading_force)`` builds controller ``k`` for a scenario (see :func:`seed_controllers`).
    """
    n_scen = len(scenarios.n)
    k = len(factories)
    # one compiled loading curve per scenario, shared by its controllers
    forces = [
        RoverSimulator(cfg.rover, SoilParameters(n=float(a), k1=float(b), k2=float(c)), cfg.law).loading_force
        for a, b, c in zip(scenarios.n, scenarios.k1, scenarios.k2)
    ]
    ctls = [factories[j % k](forces[j // k]) for j in range(n_scen * k)]
    for c in ctls:
        c.reset(cfg)
    played = play(cfg, repeat(scenarios, np.full(n_scen, k)), per_rover(ctls), record=True)
    assert played.actions is not None
    return played.actions.reshape(n_scen, k, -1).transpose(1, 0, 2)


# --------------------------------------------------------------------------------------
# search
# --------------------------------------------------------------------------------------


@dataclass
class OraclePlan:
    """The oracle's result on one scenario.

    Attributes:
        actions: (250,) float32 plan, one normalised action per control period.
        outcome: Its episode (see :class:`Outcome`), as a dict of floats and bools.
        source: Where the final plan came from (a seed label, ``"cem"`` or ``"refine"``).
        rollouts: Episodes simulated for this scenario.
    """

    actions: np.ndarray
    outcome: dict[str, float]
    source: str
    rollouts: int


def _smooth_noise(rng: np.random.Generator, count: int, horizon: int, spacing: int) -> np.ndarray:
    knots = np.arange(0, horizon + spacing, spacing)
    values = rng.standard_normal((count, knots.size))
    t = np.arange(horizon)
    return np.stack([np.interp(t, knots, v) for v in values])


class _Incumbents:
    """Per scenario: the best plan by search rank and the best plan by return."""

    def __init__(self, plans: np.ndarray, outcome: Outcome, labels: list[str]) -> None:
        self.rank_plan = plans.copy()
        self.rank = search_rank(outcome)
        self.ret_plan = plans.copy()
        self.ret = outcome.ret.copy()
        self.source = list(labels)
        self.approach = outcome

    def offer(self, owners: np.ndarray, plans: np.ndarray, outcome: Outcome, label: str) -> None:
        """Candidates ``plans`` (one row each) of scenarios ``owners``."""
        rank = search_rank(outcome)
        for s in np.unique(owners):
            mine = np.nonzero(owners == s)[0]
            j = mine[rank[mine].argmax()]
            if rank[j] > self.rank[s]:
                self.rank[s] = rank[j]
                self.rank_plan[s] = plans[j]
                for k, v in outcome.arrays().items():
                    getattr(self.approach, k)[s] = v[j]
            j = mine[outcome.ret[mine].argmax()]
            if outcome.ret[j] > self.ret[s]:
                self.ret[s] = outcome.ret[j]
                self.ret_plan[s] = plans[j]
                self.source[s] = label


def plan_batch(
    cfg: EnvConfig,
    scenarios: Scenarios,
    indices: Sequence[int],
    settings: OracleSettings,
) -> list[OraclePlan]:
    """Plan scenarios ``indices`` (their positions in the full set seed their generators)."""
    inc, solved, counts = _seeded(cfg, scenarios, settings.horizon)
    _cross_entropy(cfg, scenarios, indices, settings, inc, solved, counts)
    _refine(cfg, scenarios, settings, inc, counts)
    return _final_plans(cfg, scenarios, settings, inc, counts)


def _seeded(cfg: EnvConfig, scenarios: Scenarios, horizon: int) -> tuple[_Incumbents, np.ndarray, np.ndarray]:
    """The incumbents after the seeds (the recorded classical controllers), which scenarios a seed
    solves, and the rollouts so far per scenario."""
    n_scen = len(scenarios.n)
    factories = seed_controllers()
    labels = [label for label, _ in factories]
    seeds = record_closed_loop(cfg, scenarios, [f for _, f in factories])[:, :, :horizon]  # (K, S, T)
    k = seeds.shape[0]
    flat = seeds.transpose(1, 0, 2).reshape(n_scen * k, horizon).astype(np.float64)
    out = rollout(cfg, repeat(scenarios, np.full(n_scen, k)), flat)
    owners = np.repeat(np.arange(n_scen), k)
    first = np.arange(n_scen) * k  # passive: the first seed of every scenario
    inc = _Incumbents(flat[first], out.subset(first), [labels[0]] * n_scen)
    for j in range(1, k):
        rows = first + j
        inc.offer(owners[rows], flat[rows], out.subset(rows), labels[j])
    return inc, np.asarray(out.success.reshape(n_scen, k).any(axis=1)), np.full(n_scen, k)


def _cross_entropy(
    cfg: EnvConfig,
    scenarios: Scenarios,
    indices: Sequence[int],
    settings: OracleSettings,
    inc: _Incumbents,
    solved: np.ndarray,
    counts: np.ndarray,
) -> None:
    """Cross-entropy rounds, all scenarios of this batch in one physics batch per round (in place)."""
    n_scen, horizon = len(scenarios.n), settings.horizon
    rngs = [np.random.default_rng([settings.seed, int(i)]) for i in indices]
    mean = inc.rank_plan.copy()
    std = np.full((n_scen, horizon), settings.initial_std)
    rounds = np.where(solved, settings.rounds, settings.hard_rounds)
    pop = settings.population
    n_elite = max(1, int(round(settings.elite_fraction * pop)))
    for rnd in range(int(rounds.max(initial=0))):
        act = np.nonzero(rounds > rnd)[0]
        cand = np.empty((act.size, pop, horizon))
        for a_i, sc in enumerate(act):
            rng = rngs[sc]
            half = pop // 2
            noise = np.concatenate(
                [
                    _smooth_noise(rng, half, horizon, settings.knot_spacing),
                    rng.standard_normal((pop - half, horizon)),
                ]
            )
            cand[a_i] = np.clip(mean[sc] + std[sc] * noise, -1.0, 1.0)
            cand[a_i, 0] = inc.rank_plan[sc]  # the incumbent stays in the population
        flat_c = cand.reshape(-1, horizon)
        o = rollout(cfg, repeat(take(scenarios, act), np.full(act.size, pop)), flat_c)
        counts[act] += pop
        inc.offer(np.repeat(act, pop), flat_c, o, "cem")
        r = search_rank(o).reshape(act.size, pop)
        for a_i, sc in enumerate(act):
            elites = cand[a_i, np.argsort(-r[a_i], kind="stable")[:n_elite]]
            mean[sc] = elites.mean(axis=0)
            std[sc] = np.maximum(elites.std(axis=0), settings.min_std)


def _refine(
    cfg: EnvConfig, scenarios: Scenarios, settings: OracleSettings, inc: _Incumbents, counts: np.ndarray
) -> None:
    """Refinement of the best plan by rank: every step up to its end, a few values each (in place)."""
    n_scen, horizon = len(scenarios.n), settings.horizon
    for _ in range(settings.refine_passes):
        final = rollout(cfg, scenarios, inc.rank_plan)
        counts += 1
        ends = np.minimum(final.steps, horizon)
        cands, owner_list = [], []
        for s in range(n_scen):
            base = inc.rank_plan[s]
            for t in range(int(ends[s])):
                for value in {-1.0, 0.0, 1.0, max(-1.0, base[t] - 0.25), min(1.0, base[t] + 0.25)}:
                    if value != base[t]:
                        c = base.copy()
                        c[t] = value
                        cands.append(c)
                        owner_list.append(s)
        if not cands:
            break
        own = np.array(owner_list)
        before = inc.rank.copy()
        o = rollout(cfg, repeat(scenarios, np.bincount(own, minlength=n_scen)), np.stack(cands))
        counts += np.bincount(own, minlength=n_scen)
        inc.offer(own, np.stack(cands), o, "refine")
        if not (inc.rank > before).any():
            break


def _final_plans(
    cfg: EnvConfig, scenarios: Scenarios, settings: OracleSettings, inc: _Incumbents, counts: np.ndarray
) -> list[OraclePlan]:
    """The best plan by return of each scenario, replayed, with its closest approach if it fails."""
    final = rollout(cfg, scenarios, inc.ret_plan)
    counts += 1
    pad = np.zeros(DEFAULT_MAX_EPISODE_STEPS - settings.horizon)
    plans = []
    for s in range(len(scenarios.n)):
        row = final.row(s)
        if not row["success"]:  # the closest approach of any candidate
            row["clearance_shortfall"] = float(inc.approach.clearance_shortfall[s])
            row["cm_shortfall"] = float(inc.approach.cm_shortfall[s])
        plans.append(
            OraclePlan(
                actions=np.concatenate([inc.ret_plan[s], pad]).astype(np.float32),
                outcome=row,
                source=inc.source[s],
                rollouts=int(counts[s]),
            )
        )
    return plans


def _plan_chunk(
    args: tuple[dict[str, Any], tuple[np.ndarray | None, ...], list[int], OracleSettings],
) -> list[OraclePlan]:
    env_kwargs, arrays, indices, settings = args
    return plan_batch(EnvConfig(**env_kwargs), Scenarios(*arrays), indices, settings)  # type: ignore[arg-type]


def plan_scenarios(
    scenarios: Scenarios,
    env_kwargs: dict[str, Any] | None = None,
    settings: OracleSettings | None = None,
    workers: int | None = None,
    chunk: int = 25,
    progress: bool = False,
) -> list[OraclePlan]:
    """Plan every scenario of ``scenarios`` on a process pool of ``workers`` (default: every core).

    The result does not depend on ``workers`` or ``chunk`` (see the module docstring).
    """
    settings = settings or OracleSettings()
    env_kwargs = dict(env_kwargs or {})
    EnvConfig(**env_kwargs)  # validate before forking
    count = len(scenarios.n)
    if workers is None:
        workers = available_workers()
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    chunk = max(1, min(chunk, math.ceil(count / workers)))
    jobs = []
    for start in range(0, count, chunk):
        idx = list(range(start, min(count, start + chunk)))
        arrays = tuple(None if x is None else np.asarray(x, dtype=float)[idx] for x in scenarios)
        jobs.append((env_kwargs, arrays, idx, settings))
    if workers == 1:
        results = [_plan_chunk(j) for j in jobs]
    else:
        pool = process_pool(workers)
        try:
            futures: Iterable[list[OraclePlan]] = pool.map(_plan_chunk, jobs)
            if progress:
                from tqdm.auto import tqdm

                futures = tqdm(futures, total=len(jobs), desc="oracle", unit="chunk")
            results = list(futures)
        except BaseException:  # Ctrl-C (or a failed chunk): stop the workers now, not after their chunks
            stop_pool(pool)
            raise
        pool.shutdown(wait=True)
    return [p for chunk_plans in results for p in chunk_plans]
