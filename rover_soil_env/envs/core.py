"""Batched episode core shared by the single and the vector environment.

One :class:`RoverBatch` holds ``N`` rovers as arrays and steps them in one compiled loop
(:func:`step_batch`), so :class:`~rover_soil_env.envs.RoverSoilDropEnv` (``N = 1``) and
:class:`~rover_soil_env.envs.RoverSoilDropVectorEnv` run the very same arithmetic. The physics
is the kernel (:mod:`rover_soil_env.kernel`); this module adds observation, reward and
termination bookkeeping, laid out by the spec (:mod:`.spec`).

Per-env records besides the kernel's (names below, one definition each): the env parameter
vector ``ep`` (:data:`EP_FIELDS`, shared by all rovers), the episode values ``episode``
(:data:`EPISODE_FIELDS`, one row per rover) and the step outputs ``outputs``
(:data:`OUTPUT_FIELDS`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import kernel as kn
from ..dynamics import SimulationError, failure_message
from ..kernel.layout import (
    F_ABSWORK,
    F_T,
    F_WORK,
    F_ZMAX,
    FLAG_LANDED,
    GRAV,
    J_BND,
    J_FLAGS,
    J_NEV,
    J_RKE,
    J_RKS,
    J_STAGE,
    J_ZONE,
    M_S,
    M_US,
    N_FIXED,
    N_FLOAT_STATE,
    N_INT_STATE,
    N_RK_STAGES,
    N_SCRATCH_ROWS,
    N_Y,
    P_EXP,
    RTOL,
    V_S,
    V_US,
    Z_S,
    Z_US,
)
from ..laws import law_coefficients, soil_law
from .config import EnvConfig
from .spec import (
    N_REWARD_TERMS,
    OBS_BODY_ACCELERATION,
    OBS_BODY_VELOCITY,
    OBS_CONTACT,
    OBS_LAST_ACTION,
    OBS_SOIL_LOG10_K1,
    OBS_SOIL_LOG10_K2,
    OBS_SOIL_N,
    OBS_STROKE,
    OBS_STROKE_RATE,
    OBS_WHEEL_DEPTH,
    REW_ACCEL,
    REW_BURIED,
    REW_ENERGY,
    REW_PROGRESS,
    REW_RUT,
    REW_SUCCESS,
    REW_TIME,
    REWARD_NAMES,
)

__all__ = [
    "ENV_ATOL_POSITION",
    "ENV_ATOL_VELOCITY",
    "ENV_RTOL",
    "PARALLEL_MIN_ENVS",
    "RoverBatch",
    "check_num_threads",
    "env_params",
]

kn.drop_stale_cache(__file__)

#: Relative tolerance of the sinkage-stage Runge-Kutta steps inside the env. Stage changes are
#: located exactly whatever the tolerance; at 1e-7 peak sinkage and event times agree with
#: solve_ivp (DOP853, rtol 1e-10) to about 1e-8 (``python -m benchmarks.run``), with a third
#: of the Runge-Kutta steps of 1e-10.
ENV_RTOL = 1e-7
#: Absolute tolerances of the env's Runge-Kutta steps [m], [m/s].
ENV_ATOL_POSITION = 1e-13
ENV_ATOL_VELOCITY = 1e-11
#: Smallest batch stepped on several threads; smaller batches (the single env, SB3 training
#: with tens of envs) run the serial loop, whose call costs no thread start-up or barrier.
#: Measured on 2 cores: 1.7-1.9x at 256 and 1024 envs, but at 64 envs the threads do not pay
#: (1.0-1.3x quiet, 0.2x when the other core is busy). Either loop gives bitwise the same result.
PARALLEL_MIN_ENVS = 256
#: Blocks of rovers per thread in the parallel loop, and blocks a thread takes at a time
#: (dynamic scheduling: a thread that was descheduled or drew costly rovers takes fewer blocks).
PARALLEL_BLOCKS_PER_THREAD = 8
PARALLEL_SCHEDULE = 1

# --- env parameter vector ep (shared by the batch) -------------------------------------------
EP_FIELDS: tuple[str, ...] = (
    "control_period",  # [s]
    "force_limit",  # [N]
    "success_clearance",  # [m]
    "reward_success",
    "reward_time",
    "reward_energy",
    "reward_accel",
    "reward_rut",
    "reward_progress",
    "reward_buried",
    "progress_scale",  # [m]
    "shaping_gamma",  # discount of the potential-based progress term [-]
    "privileged",  # 1.0 if the soil is observed
    "static_compression",  # [m]
    "cm_standing",  # [m], centre-of-mass height standing on the surface (down +)
)
EP_DT = EP_FIELDS.index("control_period")
EP_FMAX = EP_FIELDS.index("force_limit")
EP_CLEAR = EP_FIELDS.index("success_clearance")
EP_W_SUCCESS = EP_FIELDS.index("reward_success")
EP_W_TIME = EP_FIELDS.index("reward_time")
EP_W_ENERGY = EP_FIELDS.index("reward_energy")
EP_W_ACCEL = EP_FIELDS.index("reward_accel")
EP_W_RUT = EP_FIELDS.index("reward_rut")
EP_W_PROGRESS = EP_FIELDS.index("reward_progress")
EP_W_BURIED = EP_FIELDS.index("reward_buried")
EP_PROG_SCALE = EP_FIELDS.index("progress_scale")
EP_GAMMA = EP_FIELDS.index("shaping_gamma")
EP_PRIV = EP_FIELDS.index("privileged")
EP_DSTATIC = EP_FIELDS.index("static_compression")
EP_ZC_STAR = EP_FIELDS.index("cm_standing")

# --- per-rover episode values ------------------------------------------------------------------
EPISODE_FIELDS: tuple[str, ...] = (
    "potential",  # progress potential Phi after the last step [-]
    "last_action",  # [-]
    "body_acceleration",  # mean over the last control period [m/s^2]
    "soil_force",  # soil reaction at the end of the last step [N]
    "soil_n",  # [-]
    "soil_log10_k1",  # [log10 Pa]
    "soil_log10_k2",  # [log10 N/m^3]
    "drop_height",  # [m]
)
EPISODE_POTENTIAL = EPISODE_FIELDS.index("potential")
EPISODE_LAST_ACTION = EPISODE_FIELDS.index("last_action")
EPISODE_BODY_ACCELERATION = EPISODE_FIELDS.index("body_acceleration")
EPISODE_SOIL_FORCE = EPISODE_FIELDS.index("soil_force")
EPISODE_SOIL_N = EPISODE_FIELDS.index("soil_n")
EPISODE_SOIL_LOG10_K1 = EPISODE_FIELDS.index("soil_log10_k1")
EPISODE_SOIL_LOG10_K2 = EPISODE_FIELDS.index("soil_log10_k2")
EPISODE_DROP_HEIGHT = EPISODE_FIELDS.index("drop_height")

# --- per-rover step outputs (integers) ------------------------------------------------------------
OUTPUT_FIELDS: tuple[str, ...] = ("success", "buried", "obs_clipped", "status")
OUT_SUCCESS = OUTPUT_FIELDS.index("success")
OUT_BURIED = OUTPUT_FIELDS.index("buried")
OUT_CLIPPED = OUTPUT_FIELDS.index("obs_clipped")
OUT_STATUS = OUTPUT_FIELDS.index("status")


#: ``STAGE_NAMES`` as an object array, indexed by the stage codes of a batch.
STAGE_NAME_ARRAY = np.array(kn.STAGE_NAMES, dtype=object)
STAGE_NAME_ARRAY.flags.writeable = False


def env_params(cfg: EnvConfig) -> np.ndarray:
    """The env parameter vector ``ep`` of ``cfg``, shape (len(EP_FIELDS),)."""
    r = cfg.rover
    ep = np.zeros(len(EP_FIELDS))
    ep[EP_DT] = cfg.control_period
    ep[EP_FMAX] = cfg.force_limit
    ep[EP_CLEAR] = cfg.success_clearance
    ep[EP_W_SUCCESS] = cfg.reward_success
    ep[EP_W_TIME] = cfg.reward_time
    ep[EP_W_ENERGY] = cfg.reward_energy
    ep[EP_W_ACCEL] = cfg.reward_accel
    ep[EP_W_RUT] = cfg.reward_rut
    ep[EP_W_PROGRESS] = cfg.reward_progress
    ep[EP_W_BURIED] = cfg.reward_buried
    ep[EP_PROG_SCALE] = cfg.progress_scale
    ep[EP_GAMMA] = cfg.shaping_gamma
    ep[EP_PRIV] = 1.0 if cfg.privileged else 0.0
    ep[EP_DSTATIC] = r.static_compression
    ep[EP_ZC_STAR] = r.m_s * r.static_compression / r.total_mass
    return ep


# --------------------------------------------------------------------------------------
# compiled step
# --------------------------------------------------------------------------------------


@kn.jit
def success_shortfalls(y, ep, prm):
    """How far the rover is from success [m]: ``(max(0, z_us + clearance), max(0, z_cm - z_cm_standing))``,
    the wheel clearance and the centre-of-mass height still missing (both 0 at the goal; down is +)."""
    mt = prm[M_S] + prm[M_US]
    zc = (prm[M_S] * y[Z_S] + prm[M_US] * y[Z_US]) / mt
    return max(0.0, y[Z_US] + ep[EP_CLEAR]), max(0.0, zc - ep[EP_ZC_STAR])


@kn.jit
def potential(y, ep, prm):
    """Progress potential ``Phi = -(max(0, z_us + clearance) + max(0, z_cm - z_cm_standing)) / scale``:
    the two :func:`success_shortfalls`, summed and scaled."""
    clearance, cm = success_shortfalls(y, ep, prm)
    return -(clearance + cm) / ep[EP_PROG_SCALE]


@kn.jit
def shortfall_rows(Y, PRM, ep, OUT):
    """:func:`success_shortfalls` of every rover into ``OUT`` (N, 2) [m]."""
    for i in range(Y.shape[0]):
        OUT[i, 0], OUT[i, 1] = success_shortfalls(Y[i], ep, PRM[i])


@kn.jit
def observe(y, int_state, episode, ep, lo, hi, obs):
    """Fill ``obs`` (the spec's order) and clip it to [lo, hi]; returns True when a value was clipped."""
    obs[OBS_STROKE] = y[Z_S] - y[Z_US] - ep[EP_DSTATIC]
    obs[OBS_STROKE_RATE] = y[V_S] - y[V_US]
    obs[OBS_BODY_VELOCITY] = y[V_S]
    obs[OBS_BODY_ACCELERATION] = episode[EPISODE_BODY_ACCELERATION]
    obs[OBS_WHEEL_DEPTH] = y[Z_US]
    obs[OBS_CONTACT] = 0.0 if int_state[J_STAGE] == kn.AIR else 1.0
    obs[OBS_LAST_ACTION] = episode[EPISODE_LAST_ACTION]
    if ep[EP_PRIV] != 0.0:
        obs[OBS_SOIL_N] = episode[EPISODE_SOIL_N]
        obs[OBS_SOIL_LOG10_K1] = episode[EPISODE_SOIL_LOG10_K1]
        obs[OBS_SOIL_LOG10_K2] = episode[EPISODE_SOIL_LOG10_K2]
    clipped = False
    for j in range(obs.shape[0]):
        if obs[j] < lo[j]:
            obs[j] = lo[j]
            clipped = True
        elif obs[j] > hi[j]:
            obs[j] = hi[j]
            clipped = True
    return clipped


@kn.jit
def soil_force_now(y, int_state, u, prm):
    """Soil reaction on the wheel [N]: the loading curve in SINKAGE, the needed reaction in STUCK."""
    if int_state[J_STAGE] == kn.SINKAGE:
        return kn.soil_force(y[Z_US], prm)
    if int_state[J_STAGE] == kn.STUCK:
        return kn.reaction(y, u, int_state[J_ZONE], prm)
    return 0.0


@kn.jit
def step_rover(i, Y, FLOAT_STATE, INT_STATE, PRM, EPISODE, ep, actions, lo, hi, OBS, REWC, OUT, K, V):
    """One control period of rover ``i`` (see :func:`step_batch`); ``K``, ``V`` are its scratch arrays."""
    dt = ep[EP_DT]
    prm, y, float_state, int_state, episode, rew = PRM[i], Y[i], FLOAT_STATE[i], INT_STATE[i], EPISODE[i], REWC[i]
    a = actions[i]
    u = a * ep[EP_FMAX]
    v_s0 = y[V_S]
    w0 = float_state[F_ABSWORK]
    rut0 = max(0.0, float_state[F_ZMAX])
    status = kn.advance_state(y, float_state, int_state, float_state[F_T] + dt, u, prm, K, V, False)
    buried = status == kn.BURIED
    OUT[i, OUT_STATUS] = status
    acc = (y[V_S] - v_s0) / dt
    episode[EPISODE_BODY_ACCELERATION] = acc
    episode[EPISODE_LAST_ACTION] = a
    episode[EPISODE_SOIL_FORCE] = soil_force_now(y, int_state, u, prm)
    mt = prm[M_S] + prm[M_US]
    zc = (prm[M_S] * y[Z_S] + prm[M_US] * y[Z_US]) / mt
    success = (
        not buried
        and (int_state[J_FLAGS] & FLAG_LANDED) != 0
        and int_state[J_STAGE] == kn.AIR
        and y[Z_US] <= -ep[EP_CLEAR]
        and zc <= ep[EP_ZC_STAR]
    )
    # Phi = 0 at termination makes the shaping exactly potential-based (Ng et al. 1999):
    # the discounted return changes by -Phi(s_0) only, so the optimal policy does not change.
    phi = 0.0 if success or buried else potential(y, ep, prm)
    g = prm[GRAV]
    rew[REW_SUCCESS] = ep[EP_W_SUCCESS] if success else 0.0
    rew[REW_TIME] = -ep[EP_W_TIME] * dt
    rew[REW_ENERGY] = -ep[EP_W_ENERGY] * (float_state[F_ABSWORK] - w0)
    rew[REW_ACCEL] = -ep[EP_W_ACCEL] * (acc / g) ** 2 * dt
    rew[REW_RUT] = -ep[EP_W_RUT] * (max(0.0, float_state[F_ZMAX]) - rut0)
    rew[REW_PROGRESS] = ep[EP_W_PROGRESS] * (ep[EP_GAMMA] * phi - episode[EPISODE_POTENTIAL])
    rew[REW_BURIED] = -ep[EP_W_BURIED] if buried else 0.0
    episode[EPISODE_POTENTIAL] = phi
    OUT[i, OUT_SUCCESS] = 1 if success else 0
    OUT[i, OUT_BURIED] = 1 if buried else 0
    OUT[i, OUT_CLIPPED] = 1 if observe(y, int_state, episode, ep, lo, hi, OBS[i]) else 0


@kn.jit
def step_batch(Y, FLOAT_STATE, INT_STATE, PRM, EPISODE, ep, actions, active, lo, hi, OBS, REWC, OUT):
    """One control period for every active rover: physics, observation, reward, termination.

    Parameters
    ----------
    Y, FLOAT_STATE, INT_STATE, PRM : kernel state, records and parameters, one row per rover
    EPISODE : (N, len(EPISODE_FIELDS)) episode values
    ep : (len(EP_FIELDS),) env parameters
    actions : (N,) normalised actions in [-1, 1]
    active : (N,) bool, rovers to step
    lo, hi : observation bounds
    OBS : (N, n_obs) observations (written)
    REWC : (N, N_REWARD_TERMS) reward terms of this step (written)
    OUT : (N, len(OUTPUT_FIELDS)) step outputs (written)
    """
    K = np.empty((N_RK_STAGES, N_Y))
    V = np.empty((N_SCRATCH_ROWS, 5))
    for i in range(Y.shape[0]):
        if active[i]:
            step_rover(i, Y, FLOAT_STATE, INT_STATE, PRM, EPISODE, ep, actions, lo, hi, OBS, REWC, OUT, K, V)


@kn.parallel_jit
def step_batch_parallel(Y, FLOAT_STATE, INT_STATE, PRM, EPISODE, ep, actions, active, lo, hi, OBS, REWC, OUT, chunks):
    """:func:`step_batch` on numba's threads: ``chunks`` contiguous blocks of rovers in a ``prange``.

    The caller sets numba's schedule (``numba.set_parallel_chunksize``). Each block owns its
    scratch arrays and every rover only touches its own rows, so the result is bitwise the same
    as :func:`step_batch` for any number of threads, blocks and schedule.
    """
    n = Y.shape[0]
    for c in kn.prange(chunks):
        K = np.empty((N_RK_STAGES, N_Y))
        V = np.empty((N_SCRATCH_ROWS, 5))
        for i in range(c * n // chunks, (c + 1) * n // chunks):
            if active[i]:
                step_rover(i, Y, FLOAT_STATE, INT_STATE, PRM, EPISODE, ep, actions, lo, hi, OBS, REWC, OUT, K, V)


@kn.jit
def observe_rows(Y, INT_STATE, PRM, EPISODE, ep, idx, lo, hi, OBS, OUT):
    """Potential and observation of rovers ``idx`` after a reset."""
    for k in range(idx.shape[0]):
        i = idx[k]
        EPISODE[i, EPISODE_POTENTIAL] = potential(Y[i], ep, PRM[i])
        OUT[i, OUT_CLIPPED] = 1 if observe(Y[i], INT_STATE[i], EPISODE[i], ep, lo, hi, OBS[i]) else 0


def check_num_threads(num_threads: int | None) -> int:
    """Threads for the batch step: ``None`` gives every available core (:func:`kn.available_threads`).

    Raises:
        ValueError: if ``num_threads`` is not an integer in [1, available cores].
    """
    limit = kn.available_threads()
    if num_threads is None:
        return limit
    if isinstance(num_threads, bool) or not isinstance(num_threads, int | np.integer):
        raise ValueError(f"num_threads must be an integer in [1, {limit}] or None, got {num_threads!r}")
    if not 1 <= int(num_threads) <= limit:
        raise ValueError(
            f"num_threads must be in [1, {limit}] (numba's NUMBA_NUM_THREADS, the available cores), got {num_threads}"
        )
    return int(num_threads)


class RoverBatch:
    """``N`` rovers of one :class:`EnvConfig` as arrays, reset and stepped together.

    ``num_threads`` (default: every available core, :func:`check_num_threads`) is the number
    of threads of the batch step; batches of at least :data:`PARALLEL_MIN_ENVS` rovers run on
    them, in blocks. The result does not depend on it: every rover is stepped by the same code
    on its own rows.

    The attributes are arrays with one row per rover; the column layouts are named in
    :mod:`rover_soil_env.kernel.layout` and at the top of this module.

    Attributes:
        y: (N, 4) state ``[z_s, z_us, v_s, v_us]`` [m, m, m/s, m/s].
        float_state: (N, N_FLOAT_STATE) integrator record (time, rut depth, step, work).
        int_state: (N, N_INT_STATE) integrator record (stage, bump zone, counters, flags).
        params: (N, N_FIXED + terms) kernel parameters with the soil-law coefficients.
        episode: (N, len(EPISODE_FIELDS)) episode values.
        obs: (N, n_obs) float64 observations, in the spec's order.
        reward_terms: (N, N_REWARD_TERMS) reward terms of the last step, in the spec's order.
        outputs: (N, len(OUTPUT_FIELDS)) int64 step outputs.
        soil: (N, 3) ``n, k1 [Pa], k2 [N/m^3]`` of the current episodes.
        drop_height: (N,) [m].

    Read them through the accessors (``time()``, ``stage_index()``, ``info_one()``, ...) outside
    the env package.
    """

    def __init__(self, cfg: EnvConfig, num: int, num_threads: int | None = None) -> None:
        self.cfg = cfg
        self.num = int(num)
        self.num_threads = check_num_threads(num_threads)
        self.ep = env_params(cfg)
        self.lo, self.hi = cfg.obs_bounds()
        terms = soil_law(cfg.law).terms
        self.y = np.zeros((num, N_Y))
        self.float_state = np.zeros((num, N_FLOAT_STATE))
        self.int_state = np.zeros((num, N_INT_STATE), dtype=np.int64)
        self.params = np.zeros((num, N_FIXED + terms))
        self.episode = np.zeros((num, len(EPISODE_FIELDS)))
        self.obs = np.zeros((num, self.lo.size))
        self.reward_terms = np.zeros((num, N_REWARD_TERMS))
        self.outputs = np.zeros((num, len(OUTPUT_FIELDS)), dtype=np.int64)
        self.soil = np.zeros((num, 3))
        self.drop_height = np.zeros(num)
        fixed = cfg.rover.kernel_params(rtol=ENV_RTOL, atol_position=ENV_ATOL_POSITION, atol_velocity=ENV_ATOL_VELOCITY)
        self.params[:, :N_FIXED] = fixed

    def reset(self, idx: np.ndarray, n: np.ndarray, k1: np.ndarray, k2: np.ndarray, h: np.ndarray) -> None:
        """Start rovers ``idx`` from rest at drop heights ``h`` [m] over soils (n, k1 [Pa], k2 [N/m^3])."""
        cfg, r = self.cfg, self.cfg.rover
        p, coef = law_coefficients(cfg.law, n, k1 + k2 * r.width, r.radius, r.width)
        self.params[idx, P_EXP] = p
        self.params[idx, N_FIXED:] = coef
        d = r.static_compression
        self.y[idx] = np.stack([-h + d, -h, np.zeros_like(h), np.zeros_like(h)], axis=1)
        self.float_state[idx] = 0.0
        self.int_state[idx] = 0
        self.int_state[idx, J_STAGE] = np.where(h > 0.0, kn.AIR, kn.SINKAGE)
        self.int_state[idx, J_ZONE] = 1 if d > r.stroke_max else (-1 if d < r.stroke_min else 0)
        # on the surface at rest: v = 0 starts on its boundary
        self.int_state[idx, J_BND] = np.where(h > 0.0, 0, kn.BND_STAGE)
        self.episode[idx] = 0.0
        self.episode[idx, EPISODE_SOIL_N] = n
        self.episode[idx, EPISODE_SOIL_LOG10_K1] = np.log10(np.maximum(k1, 1.0))
        self.episode[idx, EPISODE_SOIL_LOG10_K2] = np.log10(np.maximum(k2, 1.0))
        self.episode[idx, EPISODE_DROP_HEIGHT] = h
        self.soil[idx] = np.stack([n, k1, k2], axis=1)
        self.drop_height[idx] = h
        self.reward_terms[idx] = 0.0
        self.outputs[idx] = 0
        observe_rows(
            self.y,
            self.int_state,
            self.params,
            self.episode,
            self.ep,
            np.asarray(idx, dtype=np.int64),
            self.lo,
            self.hi,
            self.obs,
            self.outputs,
        )
        rows = np.zeros(self.num, dtype=np.bool_)
        rows[idx] = True
        self._check_finite(rows)

    def step(self, actions: np.ndarray, active: np.ndarray) -> None:
        """Advance the active rovers by one control period with normalised actions in [-1, 1], shape (N,)."""
        args = (
            self.y,
            self.float_state,
            self.int_state,
            self.params,
            self.episode,
            self.ep,
            actions,
            active,
            self.lo,
            self.hi,
            self.obs,
            self.reward_terms,
            self.outputs,
        )
        threads = self.num_threads
        if threads > 1 and self.num >= PARALLEL_MIN_ENVS and kn.JIT_ENABLED:
            import numba

            previous = numba.get_num_threads()
            numba.set_num_threads(threads)
            chunk = numba.set_parallel_chunksize(PARALLEL_SCHEDULE)
            try:
                step_batch_parallel(*args, min(self.num, threads * PARALLEL_BLOCKS_PER_THREAD))
            finally:
                numba.set_parallel_chunksize(chunk)
                numba.set_num_threads(previous)
        else:
            step_batch(*args)
        self._check_finite(active)
        status = self.outputs[:, OUT_STATUS]
        bad = (status != kn.OK) & (status != kn.BURIED) & active
        if np.any(bad):
            i = int(np.argmax(bad))
            where = (
                f" in env {i} (soil n={self.soil[i, 0]:.4g}, k1={self.soil[i, 1]:.4g} Pa, k2={self.soil[i, 2]:.4g} N/m^3, "
                f"drop {self.drop_height[i]:.4g} m)"
            )
            raise SimulationError(
                failure_message(
                    int(status[i]),
                    int(self.int_state[i, J_STAGE]),
                    float(self.float_state[i, F_T]),
                    self.cfg.rover,
                    where,
                )
            )

    def _check_finite(self, rows: np.ndarray) -> None:
        """Raise :class:`SimulationError` if an observation or reward term of ``rows`` is not finite.

        The validation keeps every accepted configuration finite; this is the last guard, so
        that a NaN or an infinity never reaches an agent.
        """
        # fast path: both arrays are bounded (clipped observations, bounded weights), so their sums
        # overflow only if a value is already non-finite
        if math.isfinite(float(self.obs.sum())) and math.isfinite(float(self.reward_terms.sum())):
            return
        finite = np.isfinite(self.obs).all(axis=1) & np.isfinite(self.reward_terms).all(axis=1)
        bad = rows & ~finite
        if np.any(bad):
            i = int(np.argmax(bad))
            raise SimulationError(
                f"non-finite observation {self.obs[i].tolist()} or reward terms {self.reward_terms[i].tolist()} in env {i} "
                f"at t = {self.float_state[i, F_T]:.6g} s (soil n={self.soil[i, 0]:.4g}, k1={self.soil[i, 1]:.4g} Pa, "
                f"k2={self.soil[i, 2]:.4g} N/m^3, drop {self.drop_height[i]:.4g} m); please report it"
            )

    # --- accessors ---------------------------------------------------------------------------
    def time(self) -> np.ndarray:
        """Episode time of every rover [s], shape (N,)."""
        return self.float_state[:, F_T].copy()

    def rut_depth(self) -> np.ndarray:
        """Rut depth of every rover [m], shape (N,)."""
        return self.float_state[:, F_ZMAX].copy()

    def stage_index(self) -> np.ndarray:
        """Stage of every rover as an index into ``STAGE_NAMES``, shape (N,)."""
        return self.int_state[:, J_STAGE].copy()

    def event_count(self) -> np.ndarray:
        """Stage and bump-stop changes per rover since its reset, shape (N,)."""
        return self.int_state[:, J_NEV].copy()

    def rk_step_count(self) -> np.ndarray:
        """Accepted Runge-Kutta steps per rover since its reset, shape (N,)."""
        return self.int_state[:, J_RKS].copy()

    def rk_evaluation_count(self) -> np.ndarray:
        """Runge-Kutta steps computed per rover since its reset (accepted, rejected and those of
        event location; each costs seven soil-force evaluations), shape (N,)."""
        return self.int_state[:, J_RKE].copy()

    def last_action(self) -> np.ndarray:
        """Action of the last step per rover (clipped, in [-1, 1]; times ``force_limit`` the force [N]), shape (N,)."""
        return self.episode[:, EPISODE_LAST_ACTION].copy()

    def success(self) -> np.ndarray:
        """True for rovers whose last step achieved the pull-out, shape (N,)."""
        return self.outputs[:, OUT_SUCCESS] == 1

    def buried(self) -> np.ndarray:
        """True for rovers whose wheel sank deeper than its radius in the last step, shape (N,)."""
        return self.outputs[:, OUT_BURIED] == 1

    def terminated(self) -> np.ndarray:
        """Success or burial in the last step, shape (N,)."""
        return (self.outputs[:, OUT_SUCCESS] == 1) | (self.outputs[:, OUT_BURIED] == 1)

    def reward(self) -> np.ndarray:
        """Total reward of the last step per rover, shape (N,)."""
        return self.reward_terms.sum(axis=1)

    @property
    def rtol(self) -> float:
        """Relative tolerance of the kernel's Runge-Kutta steps in this batch."""
        return float(self.params[0, RTOL])

    def success_shortfalls(self) -> tuple[np.ndarray, np.ndarray]:
        """Wheel clearance and centre-of-mass height missing for success per rover [m], shapes (N,)
        (the two terms of the progress potential, :func:`success_shortfalls`; 0 and 0 at the goal)."""
        out = np.zeros((self.num, 2))
        shortfall_rows(self.y, self.params, self.ep, out)
        return out[:, 0], out[:, 1]

    def info_arrays(self) -> dict[str, np.ndarray]:
        """Per-rover info as arrays of shape (N,)."""
        y, float_state, int_state = self.y, self.float_state, self.int_state
        out = {
            "t": float_state[:, F_T].copy(),
            "z_s": y[:, Z_S].copy(),
            "z_us": y[:, Z_US].copy(),
            "v_s": y[:, V_S].copy(),
            "v_us": y[:, V_US].copy(),
            "soil_force": self.episode[:, EPISODE_SOIL_FORCE].copy(),
            "stage": STAGE_NAME_ARRAY[int_state[:, J_STAGE]],
            "rut_depth": float_state[:, F_ZMAX].copy(),
            "pulled_out": self.outputs[:, OUT_SUCCESS] == 1,
            "is_success": self.outputs[:, OUT_SUCCESS] == 1,
            "buried": self.outputs[:, OUT_BURIED] == 1,
            "actuator_work": float_state[:, F_ABSWORK].copy(),
            "actuator_net_work": float_state[:, F_WORK].copy(),
            "obs_clipped": self.outputs[:, OUT_CLIPPED] == 1,
            "soil_n": self.soil[:, 0].copy(),
            "soil_k1": self.soil[:, 1].copy(),
            "soil_k2": self.soil[:, 2].copy(),
            "drop_height": self.drop_height.copy(),
        }
        for j, key in enumerate(REWARD_NAMES):
            out[f"reward_{key}"] = self.reward_terms[:, j].copy()
        return out

    def info_one(self, i: int = 0) -> dict[str, Any]:
        """Info of rover ``i`` as Python scalars (the single env's ``info``)."""
        y, float_state, int_state = self.y[i], self.float_state[i], self.int_state[i]
        out: dict[str, Any] = {
            "t": float(float_state[F_T]),
            "z_s": float(y[Z_S]),
            "z_us": float(y[Z_US]),
            "v_s": float(y[V_S]),
            "v_us": float(y[V_US]),
            "soil_force": float(self.episode[i, EPISODE_SOIL_FORCE]),
            "stage": kn.STAGE_NAMES[int(int_state[J_STAGE])],
            "rut_depth": float(float_state[F_ZMAX]),
            "pulled_out": bool(self.outputs[i, OUT_SUCCESS]),
            "is_success": bool(self.outputs[i, OUT_SUCCESS]),
            "buried": bool(self.outputs[i, OUT_BURIED]),
            "actuator_work": float(float_state[F_ABSWORK]),
            "actuator_net_work": float(float_state[F_WORK]),
            "obs_clipped": bool(self.outputs[i, OUT_CLIPPED]),
            "soil_n": float(self.soil[i, 0]),
            "soil_k1": float(self.soil[i, 1]),
            "soil_k2": float(self.soil[i, 2]),
            "drop_height": float(self.drop_height[i]),
        }
        for j, key in enumerate(REWARD_NAMES):
            out[f"reward_{key}"] = float(self.reward_terms[i, j])
        return out
