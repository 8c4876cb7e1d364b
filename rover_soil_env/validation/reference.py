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
    """Reference run of the passive (or constant-force) rover; same start rules as :func:`simulate`."""
    p, coef = contact_law(soil, rover, law)
    ms, mus, ks, cs, g = rover.m_s, rover.m_us, rover.k_s, rover.c_s, rover.gravity
    kb, dlo, dhi = rover.bump_stiffness, rover.stroke_min, rover.stroke_max
    u = float(force)

    def soil_f(z: float) -> float:
        return 0.0 if z <= 0 else z**p * float(np.polynomial.polynomial.polyval(z, coef))

    def push(d: float, dd: float, zone: int) -> float:
        bump = kb * (d - dhi) if zone == 1 else (kb * (d - dlo) if zone == -1 else 0.0)
        return ks * d + cs * dd + bump + u

    if impact_velocity is None and drop_height is None:
        raise ValueError("give drop_height [m] or impact_velocity [m/s]")
    if impact_velocity is not None or start == "contact":
        v0 = impact_velocity if impact_velocity is not None else math.sqrt(2 * g * float(drop_height or 0.0))
        y = np.array([0.0, 0.0, v0, v0])
        stage = "sinkage"
    else:
        h = float(drop_height or 0.0)
        d = rover.static_compression
        y = np.array([-h + d, -h, 0.0, 0.0])
        stage = "air" if h > 0 else "sinkage"
    d0 = y[0] - y[1]
    zone = 1 if d0 > dhi else (-1 if d0 < dlo else 0)
    zmax = 0.0
    t = 0.0
    events: list[tuple[float, str, str]] = []

    def zone_events(get_d):
        evs = []
        if zone == 0:
            if math.isfinite(dhi):
                e = _terminal(lambda t, s: get_d(s) - dhi, 1)
                evs.append((e, 1))
            if math.isfinite(dlo):
                e = _terminal(lambda t, s: get_d(s) - dlo, -1)
                evs.append((e, -1))
        elif zone == 1:
            e = _terminal(lambda t, s: get_d(s) - dhi, -1)
            evs.append((e, 0))
        else:
            e = _terminal(lambda t, s: get_d(s) - dlo, 1)
            evs.append((e, 0))
        return evs

    guard = 0
    while t < duration:
        guard += 1
        if guard > 100_000:
            raise RuntimeError("reference: too many events")
        if stage == "stuck":

            def rhs(t, s):
                d = s[0] - zmax
                return [s[1], g - push(d, s[1], zone) / ms]

            def reaction(s):
                return mus * g + push(s[0] - zmax, s[1], zone)

            e_out = _terminal(lambda t, s: reaction(s), -1)
            fmax = soil_f(zmax)
            e_sink = _terminal(lambda t, s: reaction(s) - fmax, 1)
            zev = zone_events(lambda s: s[0] - zmax)
            sol = solve_ivp(
                rhs,
                (t, duration),
                [y[0], y[2]],
                method="DOP853",
                rtol=rtol,
                atol=atol,
                events=[e_out, e_sink] + [e for e, _ in zev],
            )
            t = sol.t[-1]
            y = np.array([sol.y[0, -1], zmax, sol.y[1, -1], 0.0])
            if sol.status == 1:
                hits = [i for i, te in enumerate(sol.t_events) if te.size]
                i = hits[0]
                if i == 0:
                    events.append((t, "stuck", "air"))
                    stage = "air"
                elif i == 1:
                    events.append((t, "stuck", "sinkage"))
                    stage = "sinkage"
                else:
                    zone = zone + zev[i - 2][1] if zev[i - 2][1] else 0
            continue

        def rhs_free(t: float, s: np.ndarray, _stage: str = stage, _zone: int = zone) -> list[float]:
            d = s[0] - s[1]
            pp = push(d, s[2] - s[3], _zone)
            f = soil_f(s[1]) if _stage == "sinkage" else 0.0
            return [s[2], s[3], g - pp / ms, g + (pp - f) / mus]

        evs = []
        if stage == "sinkage":
            e_v = _terminal(lambda t, s: s[3], -1)
            evs.append(e_v)
        else:
            zm = zmax
            e_land = _terminal(lambda t, s: s[1] - zm, 1)
            evs.append(e_land)
        zev = zone_events(lambda s: s[0] - s[1])
        sol = solve_ivp(
            rhs_free, (t, duration), y, method="DOP853", rtol=rtol, atol=atol, events=evs + [e for e, _ in zev]
        )
        t = sol.t[-1]
        y = sol.y[:, -1].copy()
        if stage == "sinkage":
            zmax = max(zmax, float(np.max(sol.y[1])))
        if sol.status == 1:
            hits = [i for i, te in enumerate(sol.t_events) if te.size]
            i = hits[0]
            if i == 0 and stage == "sinkage":
                y[3] = 0.0
                zmax = max(zmax, y[1])
                r = mus * g + push(y[0] - y[1], y[2], zone)
                if r < 0:
                    events.append((t, "sinkage", "air"))
                    stage = "air"
                else:
                    events.append((t, "sinkage", "stuck"))
                    stage = "stuck"
                    y[1] = zmax
            elif i == 0:
                events.append((t, "air", "sinkage"))
                stage = "sinkage"
            else:
                step = zev[i - 1][1]
                zone = zone + step if step else 0
    return ReferenceResult(events=events, peak_sinkage=zmax, final_state=y, final_stage=stage)
