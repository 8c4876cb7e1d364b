"""High-accuracy reference solution with ``scipy.integrate.solve_ivp`` (DOP853 and events).

Written independently of :mod:`rover_soil_env.kernel`: every stage, including the linear ones,
is integrated numerically (no closed forms), stage changes and bump-stop contacts are terminal
events, and the integration restarts at each. Used by the accuracy tests and benchmarks.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from ..dynamics import RoverParameters, SoilLaw, contact_law
from ..soil import SoilParameters

__all__ = ["ReferenceResult", "simulate_reference"]


def _terminal(event: Callable[[float, np.ndarray], float], direction: int) -> Any:
    """A terminal solve_ivp event crossing in ``direction``."""
    event.terminal = True  # type: ignore[attr-defined]
    event.direction = direction  # type: ignore[attr-defined]
    return event


@dataclass
class ReferenceResult:
    """Events ``(time, from, to)``, the peak sinkage [m] and the final state ``[z_s, z_us, v_s, v_us]``."""

    events: list[tuple[float, str, str]]
    peak_sinkage: float
    final_state: np.ndarray
    final_stage: str


@dataclass
class _Model:
    """The rover's forces for the reference: constants of ``rover``, the soil law ``z^p P(z)``, force ``u`` [N]."""

    p: float
    coef: np.ndarray
    ms: float
    mus: float
    ks: float
    cs: float
    g: float
    kb: float
    dlo: float
    dhi: float
    u: float

    def soil_f(self, z: float) -> float:
        """Loading-curve force [N] at sinkage ``z`` [m] (0 above the surface)."""
        return 0.0 if z <= 0 else z**self.p * float(np.polynomial.polynomial.polyval(z, self.coef))

    def push(self, d: float, dd: float, zone: int) -> float:
        """Suspension push [N] at compression ``d`` [m], rate ``dd`` [m/s] in bump ``zone``, plus ``u``."""
        bump = self.kb * (d - self.dhi) if zone == 1 else (self.kb * (d - self.dlo) if zone == -1 else 0.0)
        return self.ks * d + self.cs * dd + bump + self.u

    def zone_events(self, zone: int, get_d: Callable[[np.ndarray], float]) -> list[tuple[Any, int]]:
        """Terminal events leaving bump ``zone``, each with its zone step (0: back to the free zone)."""
        evs = []
        dlo, dhi = self.dlo, self.dhi
        if zone == 0:
            if math.isfinite(dhi):
                evs.append((_terminal(lambda t, s: get_d(s) - dhi, 1), 1))
            if math.isfinite(dlo):
                evs.append((_terminal(lambda t, s: get_d(s) - dlo, -1), -1))
        elif zone == 1:
            evs.append((_terminal(lambda t, s: get_d(s) - dhi, -1), 0))
        else:
            evs.append((_terminal(lambda t, s: get_d(s) - dlo, 1), 0))
        return evs


@dataclass
class _Run:
    """The state of a reference run between two restarts: time [s], ``y``, stage, bump zone, rut bottom [m]."""

    t: float
    y: np.ndarray
    stage: str
    zone: int
    zmax: float
    events: list[tuple[float, str, str]]


def _start(rover: RoverParameters, drop_height: float | None, impact_velocity: float | None, start: str) -> _Run:
    """The initial state, by the start rules of :func:`~rover_soil_env.dynamics.simulate`."""
    if impact_velocity is None and drop_height is None:
        raise ValueError("give drop_height [m] or impact_velocity [m/s]")
    if impact_velocity is not None or start == "contact":
        v0 = (
            impact_velocity if impact_velocity is not None else math.sqrt(2 * rover.gravity * float(drop_height or 0.0))
        )
        y = np.array([0.0, 0.0, v0, v0])
        stage = "sinkage"
    else:
        h = float(drop_height or 0.0)
        d = rover.static_compression
        y = np.array([-h + d, -h, 0.0, 0.0])
        stage = "air" if h > 0 else "sinkage"
    d0 = y[0] - y[1]
    zone = 1 if d0 > rover.stroke_max else (-1 if d0 < rover.stroke_min else 0)
    return _Run(t=0.0, y=y, stage=stage, zone=zone, zmax=0.0, events=[])


def _stuck_segment(m: _Model, run: _Run, duration: float, rtol: float, atol: float) -> None:
    """Integrate the STUCK stage (the body alone over the wheel at the rut bottom) to its first event."""
    zmax, zone, g = run.zmax, run.zone, m.g

    def rhs(t, s):
        d = s[0] - zmax
        return [s[1], g - m.push(d, s[1], zone) / m.ms]

    def reaction(s):
        return m.mus * g + m.push(s[0] - zmax, s[1], zone)

    e_out = _terminal(lambda t, s: reaction(s), -1)
    fmax = m.soil_f(zmax)
    e_sink = _terminal(lambda t, s: reaction(s) - fmax, 1)
    zev = m.zone_events(zone, lambda s: s[0] - zmax)
    sol = solve_ivp(
        rhs,
        (run.t, duration),
        [run.y[0], run.y[2]],
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=[e_out, e_sink] + [e for e, _ in zev],
    )
    run.t = sol.t[-1]
    run.y = np.array([sol.y[0, -1], zmax, sol.y[1, -1], 0.0])
    if sol.status == 1:
        hits = [i for i, te in enumerate(sol.t_events) if te.size]
        i = hits[0]
        if i == 0:
            run.events.append((run.t, "stuck", "air"))
            run.stage = "air"
        elif i == 1:
            run.events.append((run.t, "stuck", "sinkage"))
            run.stage = "sinkage"
        else:
            run.zone = zone + zev[i - 2][1] if zev[i - 2][1] else 0


def _free_segment(m: _Model, run: _Run, duration: float, rtol: float, atol: float) -> None:
    """Integrate the AIR or SINKAGE stage (body and wheel both free) to its first event."""
    g = m.g

    def rhs_free(t: float, s: np.ndarray, _stage: str = run.stage, _zone: int = run.zone) -> list[float]:
        d = s[0] - s[1]
        pp = m.push(d, s[2] - s[3], _zone)
        f = m.soil_f(s[1]) if _stage == "sinkage" else 0.0
        return [s[2], s[3], g - pp / m.ms, g + (pp - f) / m.mus]

    evs = []
    if run.stage == "sinkage":
        evs.append(_terminal(lambda t, s: s[3], -1))
    else:
        zm = run.zmax
        evs.append(_terminal(lambda t, s: s[1] - zm, 1))
    zev = m.zone_events(run.zone, lambda s: s[0] - s[1])
    sol = solve_ivp(
        rhs_free, (run.t, duration), run.y, method="DOP853", rtol=rtol, atol=atol, events=evs + [e for e, _ in zev]
    )
    run.t = sol.t[-1]
    y = sol.y[:, -1].copy()
    if run.stage == "sinkage":
        run.zmax = max(run.zmax, float(np.max(sol.y[1])))
    if sol.status == 1:
        hits = [i for i, te in enumerate(sol.t_events) if te.size]
        i = hits[0]
        if i == 0 and run.stage == "sinkage":
            _end_of_sinkage(m, run, y)
        elif i == 0:
            run.events.append((run.t, "air", "sinkage"))
            run.stage = "sinkage"
        else:
            step = zev[i - 1][1]
            run.zone = run.zone + step if step else 0
    run.y = y


def _end_of_sinkage(m: _Model, run: _Run, y: np.ndarray) -> None:
    """The wheel has stopped (``v_us = 0``): it leaves the soil (AIR) or stays at the rut bottom (STUCK)."""
    y[3] = 0.0
    run.zmax = max(run.zmax, y[1])
    r = m.mus * m.g + m.push(y[0] - y[1], y[2], run.zone)
    if r < 0:
        run.events.append((run.t, "sinkage", "air"))
        run.stage = "air"
    else:
        run.events.append((run.t, "sinkage", "stuck"))
        run.stage = "stuck"
        y[1] = run.zmax


def simulate_reference(
    rover: RoverParameters,
    soil: SoilParameters,
    *,
    duration: float,
    drop_height: float | None = None,
    impact_velocity: float | None = None,
    force: float = 0.0,
    law: SoilLaw = "series",
    start: str = "rest",
    rtol: float = 1e-10,
    atol: float = 1e-13,
) -> ReferenceResult:
    """Reference run of the passive (or constant-force) rover; same start rules as :func:`simulate`.

    Args:
        rover, soil, law: The rover, the soil and its loading law.
        duration: Simulated time [s].
        drop_height: Drop height [m], or ``impact_velocity`` [m/s] (the paper's start).
        force: Constant actuator force [N].
        start: ``"rest"`` or ``"contact"`` for ``drop_height``.
        rtol, atol: Tolerances of ``solve_ivp`` (DOP853); ``atol`` in m and m/s.

    Each stage (and each bump-stop zone) is one ``solve_ivp`` call ending at its first event,
    from which the next starts.
    """
    p, coef = contact_law(soil, rover, law)
    model = _Model(
        p=p,
        coef=coef,
        ms=rover.m_s,
        mus=rover.m_us,
        ks=rover.k_s,
        cs=rover.c_s,
        g=rover.gravity,
        kb=rover.bump_stiffness,
        dlo=rover.stroke_min,
        dhi=rover.stroke_max,
        u=float(force),
    )
    run = _start(rover, drop_height, impact_velocity, start)
    guard = 0
    while run.t < duration:
        guard += 1
        if guard > 100_000:
            raise RuntimeError("reference: too many events")
        if run.stage == "stuck":
            _stuck_segment(model, run, duration, rtol, atol)
        else:
            _free_segment(model, run, duration, rtol, atol)
    return ReferenceResult(events=run.events, peak_sinkage=run.zmax, final_state=run.y, final_stage=run.stage)
