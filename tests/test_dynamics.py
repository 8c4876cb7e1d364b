"""Quarter-rover dynamics: modes, conservation laws, closed forms and a tight scipy reference; simulate's input bounds."""

import math

import numpy as np
import pytest
from conftest import damper_loss_running
from scipy import integrate, optimize

import rover_soil_env.kernel as kn
from rover_soil_env.dynamics import (
    GRAVITY,
    BuriedWheelError,
    RoverParameters,
    RoverSimulator,
    SimulationError,
    modal_analysis,
    simulate,
    static_sinkage,
)
from rover_soil_env.soil import SoilParameters, soil_preset
from rover_soil_env.validation.reference import simulate_reference
from rover_soil_env.validation.report import EVENT_TIME_BOUND, PEAK_SINKAGE_BOUND

ROVER = RoverParameters()
SAND = soil_preset("dry_sand", ROVER.width)


def test_default_rover_is_documented_mer_class():
    r = ROVER
    # independent: the documented MER-class values and the definitions of the damping ratios (docs/physics.md)
    assert 4 * r.total_mass == pytest.approx(180.0)
    assert (r.radius, r.width, r.gravity) == (0.13, 0.16, GRAVITY["mars"])
    assert r.damping_ratio == pytest.approx(0.3)
    assert r.with_damping_ratio(0.7).damping_ratio == pytest.approx(0.7)
    assert r.with_damping_ratio(0.7).damping_ratio_flexible == pytest.approx(0.7 * math.sqrt(r.m_s / r.reduced_mass))
    assert RoverParameters(gravity="moon").gravity == 1.62


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"m_s": -1.0}, r"m_s must be in \[0.001, 1e\+06\] kg"),
        ({"m_us": 0.0}, r"m_us must be in \[0.001, 1e\+06\] kg"),
        ({"k_s": float("nan")}, "k_s must be in"),
        ({"c_s": -1.0}, r"c_s must be in \[0"),
        ({"radius": 0.0}, "radius must be in"),
        ({"gravity": "jupiter"}, "gravity preset must be one of"),
        ({"stroke_min": 0.1, "stroke_max": 0.05}, "stroke_min must be < stroke_max"),
        ({"stroke_max": 0.001}, "static compression"),
        ({"force_limit": 0.0}, "force_limit must be in"),
    ],
)
def test_invalid_rover_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RoverParameters(**kwargs)


def test_modal_analysis_eqs_31_33():
    omega, phi = modal_analysis(ROVER)
    # independent: Eqs. (31)-(33); round-off (measured: omega_1 = 2.4e-7 rad/s, a sqrt of round-off; else <= 2e-15)
    assert omega[0] == pytest.approx(0.0, abs=1e-6)
    assert omega[1] == pytest.approx(math.sqrt(ROVER.k_s / ROVER.reduced_mass), rel=1e-12)
    np.testing.assert_allclose(phi[:, 0], [1.0, 1.0], rtol=1e-12)
    np.testing.assert_allclose(phi[:, 1], [1.0, -ROVER.eta], rtol=1e-12)


def test_airborne_motion_is_free_fall_plus_mode_2():
    """In the air the CoM falls at g and the compression rings at omega_2 about zero."""
    rover = ROVER.with_damping_ratio(0.0).with_(stroke_min=-math.inf, stroke_max=math.inf)
    h = 2.0
    traj = simulate(rover, SAND, drop_height=h, duration=0.5, output_dt=1e-3)
    assert np.all(traj.stage_names == "air")
    t = traj.t
    w2 = math.sqrt(rover.k_s / rover.reduced_mass)
    d = traj.z_s - traj.z_us
    # independent: closed-form free fall plus mode 2; round-off (measured: 1.1e-15 m, 1.1e-12 N s)
    np.testing.assert_allclose(d, rover.static_compression * np.cos(w2 * t), atol=1e-13)
    momentum = rover.m_s * traj.v_s + rover.m_us * traj.v_us
    np.testing.assert_allclose(momentum, rover.total_mass * rover.gravity * t, rtol=1e-12, atol=1e-12)


def test_airborne_momentum_between_bounces():
    traj = simulate(ROVER.with_damping_ratio(0.0), SAND, drop_height=0.3, duration=2.0, output_dt=1e-3)
    air = [iv for iv in traj.stage_intervals() if iv[2] == "air"]
    assert len(air) >= 2  # regression value (measured here: 4 airborne intervals)
    m = ROVER.total_mass
    checked = 0
    for a, b, _ in air:
        idx = np.where((traj.t > a) & (traj.t < b))[0]
        if idx.size < 3:
            continue
        p = ROVER.m_s * traj.v_s[idx] + ROVER.m_us * traj.v_us[idx]
        # independent: momentum gains M g t in free fall; round-off (measured: 4.1e-13 N s)
        np.testing.assert_allclose(p - p[0], m * ROVER.gravity * (traj.t[idx] - traj.t[idx[0]]), atol=1e-11)
        checked += 1
    assert checked >= 2  # regression value (measured here: 4 intervals checked)


ZETAS = [0.0, 0.3, 0.7, 1.5]
NS = [0.2, 0.8, 1.6]


def _compare(rover, soil, **kw):
    traj = simulate(rover, soil, **kw)
    ref = simulate_reference(rover, soil, **kw)
    assert [(a, b) for _, a, b in traj.events] == [(a, b) for _, a, b in ref.events]
    # independent: solve_ivp DOP853 reference (rtol 1e-10); measured here: <= 1.3e-8 relative and 4.6e-10 s
    assert traj.peak_sinkage == pytest.approx(ref.peak_sinkage, rel=PEAK_SINKAGE_BOUND)
    for (t1, _, _), (t2, _, _) in zip(traj.events, ref.events):
        assert abs(t1 - t2) < EVENT_TIME_BOUND
    return traj, ref


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("n", NS)
def test_matches_solve_ivp_dop853(zeta, n):
    """Peak sinkage within 1e-7 relative, every stage change within 1e-7 s of DOP853 (rtol 1e-10)."""
    rover = ROVER.with_damping_ratio(zeta)
    soil = SAND.with_(n=n)
    traj, ref = _compare(rover, soil, drop_height=0.3, duration=1.5)
    assert len(traj.events) >= 2  # regression value (measured here: 2 to 12 stage changes)


@pytest.mark.parametrize("law", ["paper", "exact"])
def test_matches_reference_contact_start_and_laws(law):
    _compare(ROVER.with_damping_ratio(0.0), SAND.with_(n=0.5), impact_velocity=1.2, duration=1.2, law=law)


def test_matches_reference_with_bump_stops_and_force():
    """Tight stroke limits: both bump stops engage; a constant actuator force is applied."""
    rover = ROVER.with_damping_ratio(0.1).with_(stroke_min=-0.002, stroke_max=0.02)
    traj = simulate(rover, SAND, drop_height=0.4, duration=1.0, output_dt=1e-4)
    d = traj.z_s - traj.z_us
    # regression value (measured here: stroke from -2.39 mm to 26.9 mm against limits of -2 mm and 20 mm)
    assert d.max() > rover.stroke_max and d.min() < rover.stroke_min
    _compare(rover, SAND, drop_height=0.4, duration=1.0, force=-40.0)


def _damper_loss(traj):
    """int c_s (d')^2 dt by Simpson's rule on each event-free segment."""
    cut = [0.0] + [t for t, _, _ in traj.events] + [traj.t[-1]]
    total = 0.0
    dv = traj.v_s - traj.v_us
    for a, b in zip(cut[:-1], cut[1:]):
        idx = np.where((traj.t >= a) & (traj.t <= b))[0]
        if idx.size >= 2:
            total += integrate.simpson(traj.rover.c_s * dv[idx] ** 2, x=traj.t[idx])
    return total


@pytest.mark.parametrize("zeta", [0.0, 0.3, 1.5])
def test_energy_balance(zeta):
    """Drop energy = soil plastic work + mechanical energy + damper loss - actuator work (1e-6)."""
    rover = ROVER.with_damping_ratio(zeta)

    def force(t, y):
        return 60.0 * math.sin(25.0 * t)

    traj = simulate(rover, SAND, drop_height=0.25, duration=0.9, output_dt=2e-5, force=force)
    e0 = traj.mechanical_energy()[0]
    balance = traj.mechanical_energy() + traj.soil_work() + damper_loss_running(traj) - traj.actuator_work
    scale = abs(e0) + traj.soil_work()[-1]
    assert np.max(np.abs(balance - e0)) / scale < 1e-6  # independent: energy balance (measured here: <= 1.6e-9)
    # the actuator work is the closed form -sum u (delta d) per hold; check against quadrature too
    power = -traj.force[:-1] * np.diff(traj.z_s - traj.z_us)
    # independent: exact identity for the zero-order-hold force; round-off (measured here: <= 3.8e-14)
    assert traj.actuator_work[-1] == pytest.approx(np.sum(power), rel=1e-9, abs=1e-9)
    # |u d'| integrated exactly (split at the stroke's turning points) against dense samples
    abs_power = np.abs(traj.force[:-1] * np.diff(traj.z_s - traj.z_us))
    # independent: dense-sample sum of |u delta d| (measured here: <= 1.1e-7, turning points inside samples)
    assert traj.actuator_abs_work[-1] == pytest.approx(np.sum(abs_power), rel=1e-6)
    assert traj.actuator_abs_work[-1] > abs(traj.actuator_work[-1])  # independent: triangle inequality


def test_rigid_suspension_limit_matches_energy_solution():
    """k_s -> inf: 1/2 M v0^2 + M g z = int_0^z F dz at the end of the first sinkage (undamped).

    A finite spring keeps energy in the relative mode, so the first-stop sinkage converges like
    1/k_s (measured: -1.0e-3, -1.0e-4, -1.0e-5 relative at 1e7, 1e8, 1e9 N/m); Richardson
    extrapolation of the last two removes that term.
    """
    v0 = 1.0
    sinkage = []
    for k_s in (1e7, 1e8, 1e9):
        rover = RoverParameters(k_s=k_s, c_s=0.0, stroke_min=-math.inf, stroke_max=math.inf)
        traj = simulate(rover, SAND, impact_velocity=v0, duration=0.08, output_dt=1e-3)
        t_stop, was, now = traj.events[0]
        assert (was, now) == ("sinkage", "stuck")
        sinkage.append(traj.rut_depth[np.searchsorted(traj.t, t_stop)])
    sim = RoverSimulator(rover, SAND)
    m = rover.total_mass

    def balance(z):
        return kn.soil_work(z, sim.params) - m * rover.gravity * z - 0.5 * m * v0**2

    z_rigid = optimize.brentq(balance, 1e-6, rover.radius, xtol=1e-16)
    err = [z / z_rigid - 1 for z in sinkage]
    # independent: 1/k_s convergence to the energy solution (measured here: ratios 9.959 and 9.9996)
    assert err[0] / err[1] == pytest.approx(10.0, rel=0.02)
    assert err[1] / err[2] == pytest.approx(10.0, rel=0.02)
    assert abs(err[2]) < 1.1e-5  # regression value (measured here: -1.014e-5)
    extrapolated = (10.0 * sinkage[2] - sinkage[1]) / 9.0
    assert extrapolated == pytest.approx(z_rigid, rel=1e-8)  # independent: energy solution (measured here: -4.8e-10)


def test_static_equilibrium_sinkage():
    """At rest at the static sinkage the rover stays put; slightly shallower, it sinks to it."""
    z_star = static_sinkage(ROVER, SAND)
    sim = RoverSimulator(ROVER, SAND)
    # independent: static equilibrium F(z*) = M g; round-off (measured 1.0e-15)
    assert sim.loading_force(z_star) == pytest.approx(ROVER.total_mass * ROVER.gravity, rel=1e-12)
    d = ROVER.static_compression
    st = kn.KernelState([z_star * (1 - 1e-9) + d, z_star * (1 - 1e-9), 0.0, 0.0], 0.0, kn.STUCK, 0, z_star * (1 - 1e-9))
    events = []
    sim.advance(st, 2.0, 0.0, events)
    # the weight exceeds the soil's capacity by 1e-9 relative: it creeps to z_star and rests
    # independent: equilibrium at z*, at rest (measured here: zmax 3.6e-10 relative, v_s 3.2e-15 m/s)
    assert st.zmax == pytest.approx(z_star, rel=1e-8)
    assert st.stage == kn.STUCK
    assert abs(st.y[2]) < 1e-6
    # deeper rut: the rover simply rests, nothing moves
    st = kn.KernelState([1.2 * z_star + d, 1.2 * z_star, 0.0, 0.0], 0.0, kn.STUCK, 0, 1.2 * z_star)
    sim.advance(st, 2.0, 0.0, events)
    # independent: nothing moves, round-off (measured: exact)
    assert st.stage == kn.STUCK and st.y[0] == pytest.approx(1.2 * z_star + d, abs=1e-15)


def test_pullout_condition_eq34():
    """At a passive pull-out from the stuck stage the body accelerates down at (1 + 1/eta) g."""
    rover = ROVER.with_damping_ratio(0.0)
    sim = RoverSimulator(rover, SAND)
    st = sim.initial_state(drop_height=0.3)
    found = 0
    while st.t < 3.0 and found < 2:
        events = []
        sim.advance(st, 3.0, 0.0, events, stop_on_stage=True)
        if events and events[-1][1:] == (kn.STUCK, kn.AIR):
            d = st.y[0] - st.y[1]
            accel = rover.gravity - kn.suspension_push(d, st.y[2], 0.0, st.zone, sim.params) / rover.m_s
            # independent: Eq. (34) closed form (measured here: <= 6.0e-15)
            assert accel == pytest.approx((1 + 1 / rover.eta) * rover.gravity, rel=1e-9)
            found += 1
    assert found >= 1  # regression value (measured here: 2, the loop's cap; 4 pull-outs in 3 s)


def test_plastic_rut_and_stage_invariants():
    traj = simulate(ROVER.with_damping_ratio(0.0), SAND, drop_height=0.4, duration=3.0, output_dt=5e-4)
    # independent: plastic-soil stage invariants, exact or round-off (measured: hold exactly, stuck reaction >= 5.5 N)
    assert np.all(np.diff(traj.rut_depth) >= 0)
    stuck = traj.stage_names == "stuck"
    np.testing.assert_allclose(traj.v_us[stuck], 0.0, atol=0)
    np.testing.assert_allclose(traj.z_us[stuck], traj.rut_depth[stuck], atol=0)
    air = traj.stage_names == "air"
    assert np.all(traj.z_us[air] <= traj.rut_depth[air] + 1e-15)
    assert np.all(traj.soil_force[air] == 0)
    sink = traj.stage_names == "sinkage"
    assert np.all(traj.v_us[sink] >= -1e-12)
    stuck_force = traj.soil_force[stuck]
    assert np.all(stuck_force >= -1e-9)


def test_paper_law_sinks_deeper():
    a = simulate(ROVER, SAND, drop_height=0.3, duration=0.6, law="paper")
    b = simulate(ROVER, SAND, drop_height=0.3, duration=0.6, law="series")
    # independent: the paper's force is below Eq. (17)'s (sqrt(f) < 2^1.5 J_0); measured here: 50.1 mm vs 44.4 mm
    assert a.peak_sinkage > b.peak_sinkage


def test_bad_simulation_input():
    with pytest.raises(ValueError, match="exactly one of drop_height"):
        simulate(ROVER, SAND, duration=1.0)
    with pytest.raises(ValueError, match="drop_height must be in"):
        simulate(ROVER, SAND, drop_height=-0.1, duration=1.0)
    with pytest.raises(ValueError, match="exceeds force_limit"):
        simulate(ROVER, SAND, drop_height=0.1, duration=0.1, force=1e4)
    with pytest.raises(ValueError, match="actuator force must be finite"):
        simulate(ROVER, SAND, drop_height=0.1, duration=0.1, force=lambda t, y: float("nan"))
    with pytest.raises(ValueError, match="duration must be in"):
        simulate(ROVER, SAND, drop_height=0.1, duration=0.0)
    with pytest.raises(ValueError, match="law must be one of"):
        simulate(ROVER, SAND, drop_height=0.1, duration=0.1, law="fem")


def test_buried_wheel_raises():
    mud = SoilParameters(n=1.0, k1=10.0, k2=1e3)
    with pytest.raises(BuriedWheelError, match="wheel sinkage reached the wheel radius"):
        simulate(ROVER, mud, drop_height=0.5, duration=2.0)


def test_simulate_bounds_its_output_and_control_samples():
    r = RoverParameters()
    soil = soil_preset("dry_sand", r.width)
    with pytest.raises(ValueError, match="output_dt .* exceeds 1,000,000"):
        simulate(r, soil, drop_height=0.3, duration=2.0, output_dt=1e-8)
    with pytest.raises(ValueError, match="control_period .* exceeds 1,000,000"):
        simulate(r, soil, drop_height=0.3, duration=2.0, force=lambda t, y: 0.0, control_period=1e-9)


def test_impact_velocity_and_start_together_is_an_error():
    from rover_soil_env.dynamics import RoverSimulator

    r = RoverParameters()
    sim = RoverSimulator(r, soil_preset("dry_sand", r.width))
    with pytest.raises(ValueError, match="start"):
        sim.initial_state(impact_velocity=1.0, start="rest")


def test_simulation_error_is_not_hidden():
    assert issubclass(SimulationError, RuntimeError)
