"""Terramechanics: Eqs. (1)-(26) against adaptive quadrature, closed forms and the paper's figures; bad input refused."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from rover_soil_env import terramechanics as tm
from rover_soil_env.soil import SoilParameters, soil_preset

R, B = 0.13, 0.16


def _soil(n=0.8, c=800.0, phi_deg=30.0, K=0.012):
    return SoilParameters(n=n, k1=5e3, k2=8e5, c=c, phi=math.radians(phi_deg), K=K)


def _quad(f, a, b):
    return integrate.quad(f, a, b, epsabs=0.0, epsrel=1e-12, limit=400)[0]


def _driven_reference(z, i, soil, theta_2=0.0):
    th1 = math.acos(1 - z / R)
    thm = (soil.c1 + soil.c2 * i) * th1

    def sig(t):
        return float(tm.normal_stress(t, th1, thm, soil, R, B, theta_2))

    def tau(t):
        return float(tm.shear_stress(t, th1, thm, i, soil, R, B, theta_2))

    zones = [(theta_2, thm), (thm, th1)]
    fx = sum(_quad(lambda t: tau(t) * math.cos(t) - sig(t) * math.sin(t), a, b) for a, b in zones)
    fz = sum(_quad(lambda t: sig(t) * math.cos(t) + tau(t) * math.sin(t), a, b) for a, b in zones)
    tq = sum(_quad(tau, a, b) for a, b in zones)
    return R * B * fx, R * B * fz, R * R * B * tq


@pytest.mark.parametrize("n", [0.2, 0.8, 1.6])
@pytest.mark.parametrize("slip", [0.0, 0.3, 0.6])
@pytest.mark.parametrize("z", [0.005, 0.03, 0.065])
@pytest.mark.parametrize("theta_2", [0.0, -0.1])
def test_driven_wheel_integral_matches_adaptive_quadrature(n, slip, z, theta_2):
    soil = _soil(n=n)
    got = tm.driven_wheel_forces(z, slip, soil, R, B, theta_2=theta_2)
    ref = _driven_reference(z, slip, soil, theta_2)
    scale = max(abs(v) for v in ref)
    for g, r in zip(got, ref):
        # 1e-6 relative to each force, or to the largest component for a component near zero
        # independent: scipy quad (epsrel 1e-12); measured here: <= 4.8e-13 of the same scale
        assert abs(float(g) - r) <= 1e-6 * max(abs(r), 1e-3 * scale)


def test_driven_wheel_vectorised_shapes():
    soil = _soil()
    z = np.linspace(0.001, 0.06, 5)[:, None]
    i = np.linspace(0.0, 0.6, 4)[None, :]
    fx, fz, tq = tm.driven_wheel_forces(z, i, soil, R, B)
    assert fx.shape == fz.shape == tq.shape == (5, 4)
    for k in (0, 3):
        single = tm.driven_wheel_forces(float(z[2, 0]), float(i[0, k]), soil, R, B)
        assert single[1] == pytest.approx(fz[2, k], rel=1e-13)  # independent: round-off (measured: identical)


def test_driven_wheel_physics_signs():
    soil = _soil()
    fx0, fz0, t0 = tm.driven_wheel_forces(0.03, 0.0, soil, R, B)
    fx6, fz6, t6 = tm.driven_wheel_forces(0.03, 0.6, soil, R, B)
    # independent: physics signs (the soil carries the wheel; thrust and torque grow with slip)
    assert fz0 > 0 and fz6 > 0
    assert fx6 > fx0  # more slip, more thrust
    assert t6 > t0 > 0


def test_driven_wheel_bad_input():
    soil = _soil()
    with pytest.raises(ValueError, match="sinkage must be in"):
        tm.driven_wheel_forces(-0.01, 0.1, soil, R, B)
    with pytest.raises(ValueError, match="slip must be in"):
        tm.driven_wheel_forces(0.01, 1.5, soil, R, B)
    with pytest.raises(ValueError, match="theta_2 must be in"):
        tm.driven_wheel_forces(0.01, 0.1, soil, R, B, theta_2=0.2)
    with pytest.raises(ValueError, match="method must be"):
        tm.driven_wheel_forces(0.01, 0.1, soil, R, B, method="fast")
    with pytest.raises(ValueError, match="radius must be"):
        tm.driven_wheel_forces(0.01, 0.1, soil, -R, B)


def test_stress_profiles_shape():
    soil = _soil(n=1.0)
    th1 = math.acos(1 - 0.03 / R)
    thm = 0.5 * th1
    theta = np.linspace(-0.2, th1 + 0.1, 401)
    sig = tm.normal_stress(theta, th1, thm, soil, R, B)
    assert sig[theta > th1].max() == 0.0 and sig[theta < 0].max() == 0.0  # independent: Eqs. (5)-(6), no contact
    # continuous peak at theta_m equal to Eq. (5) there
    peak = soil.modulus(B) * (R / B) * (math.cos(thm) - math.cos(th1))
    assert sig.max() == pytest.approx(peak, rel=1e-3)  # independent: Eq. (5); 1e-3 for the grid (measured -6.8e-4)
    # independent: Eq. (5) at theta_m; round-off (measured: exact)
    assert float(tm.normal_stress(thm, th1, thm, soil, R, B)) == pytest.approx(peak, rel=1e-12)
    # Eq. (8): zero shear displacement at the entry point
    assert float(tm.shear_displacement(th1, th1, 0.3, R)) == pytest.approx(0.0, abs=1e-15)  # independent: round-off


def test_janosi_and_slip():
    soil = _soil()
    # independent: Mohr-Coulomb limit c + sigma tan(phi), odd symmetry, slip definition (default approx rel 1e-6)
    assert float(tm.janosi_shear(1e4, 1e3, soil)) == pytest.approx(soil.c + 1e4 * math.tan(soil.phi))
    assert float(tm.janosi_shear(1e4, -0.01, soil)) == -float(tm.janosi_shear(1e4, 0.01, soil))
    assert float(tm.slip_ratio(0.5, 1.0)) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="wheel_speed"):
        tm.slip_ratio(0.5, 0.0)


def triangular_errors(n_values, slips, z=0.03):
    """Relative error of the triangular method against the integral, per (n, slip)."""
    out = {}
    for n in n_values:
        soil = _soil(n=n)
        for s in slips:
            tri = tm.driven_wheel_forces(z, s, soil, R, B, method="triangular")
            ref = tm.driven_wheel_forces(z, s, soil, R, B)
            out[(n, s)] = tuple(float(a / b - 1) for a, b in zip(tri, ref))
    return out


def test_triangular_equivalent_reported_error():
    """The paper claims area errors < 0.4 % (Fig. 4). Measured here: F_z within 12 %, see docs/physics.md."""
    errs = triangular_errors(np.linspace(0.2, 1.6, 8), np.linspace(0.0, 0.6, 7))
    fz = np.array([e[1] for e in errs.values()])
    assert np.all(np.isfinite(fz))
    # regression value (measured here: worst F_z error -11.55 % at n = 0.2, slip 0.6), not the paper's 0.4 %
    assert np.max(np.abs(fz)) < 0.12


def test_triangle_closed_form_integrals_exact():
    """With fac = 1 the triangular method integrates a triangle: check one case by quadrature."""
    soil = _soil(n=0.5)
    z, s = 0.04, 0.2
    th1 = math.acos(1 - z / R)
    thm = (soil.c1 + soil.c2 * s) * th1
    scale = soil.modulus(B) * (R / B) ** soil.n
    sig_m = scale * (math.cos(thm) - math.cos(th1)) ** soil.n
    fac_ns, _ = tm.modifying_factors(soil.n)

    def tri(t):
        return fac_ns * sig_m * ((th1 - t) / (th1 - thm) if t >= thm else t / thm)

    ref_sig = _quad(lambda t: tri(t) * math.cos(t), 0.0, th1)
    no_shear = soil.with_(c=0.0, phi=0.0)
    fz = tm.driven_wheel_forces(z, s, no_shear, R, B, method="triangular")[1]
    assert fz == pytest.approx(R * B * ref_sig, rel=1e-12)  # independent: scipy quad; round-off (measured 2.2e-15)


# ---------------------------------------------------------------- clamped wheel, Eq. (17)


def _clamped_reference(z, soil):
    th1 = math.acos(1 - z / R)
    scale = soil.modulus(B) * (R / B) ** soil.n
    return 2 * R * B * _quad(lambda t: scale * (math.cos(t) - math.cos(th1)) ** soil.n * math.cos(t), 0.0, th1)


@pytest.mark.parametrize("n", [0.2, 0.5, 1.0, 1.6])
@pytest.mark.parametrize("z_over_r", [0.01, 0.1, 0.3, 0.5])
def test_clamped_integral_and_series_against_quad(n, z_over_r):
    soil = _soil(n=n)
    z = z_over_r * R
    ref = _clamped_reference(z, soil)
    # independent: scipy quad of Eq. (17); measured here: integral, exact <= 6.2e-15, series <= 1.5e-4 (4 terms)
    assert float(tm.clamped_wheel_force(z, soil, R, B, "integral")) == pytest.approx(ref, rel=1e-10)
    assert float(tm.clamped_wheel_force(z, soil, R, B, "exact")) == pytest.approx(ref, rel=1e-10)
    assert float(tm.clamped_wheel_force(z, soil, R, B, "series")) == pytest.approx(ref, rel=1e-3)


def clamped_error_table(method):
    n_values, zr = np.linspace(0.2, 1.6, 15), np.linspace(0.01, 0.5, 50)
    worst = {}
    for n in n_values:
        soil = _soil(n=n)
        f = tm.clamped_wheel_force(zr * R, soil, R, B, method)
        ref = tm.clamped_wheel_force(zr * R, soil, R, B, "integral")
        worst[float(n)] = float(np.max(np.abs(f / ref - 1)))
    return worst


def test_series_closed_form_within_one_percent_everywhere():
    worst = clamped_error_table("series")
    assert max(worst.values()) < 2e-4  # regression value (measured here: 1.54e-4 at n = 0.2, z/r = 0.5)


def test_paper_closed_form_error_is_large():
    """Eqs. (24)-(26) under-predict Eq. (17): the measured worst case is 44 % at n = 0.2."""
    worst = clamped_error_table("paper")
    # independent: z -> 0 limit 1 - sqrt(f) / (2^1.5 J_0) = 43.6 % at n = 0.2, 12.4 % at n = 1.6 (docs/physics.md)
    assert worst[0.2] > 0.40  # measured here: 43.5 %
    assert min(worst.values()) > 0.10  # measured here: 12.3 % at n = 1.6


def test_series_work_is_integral_of_force():
    soil = _soil(n=0.7)
    z = 0.05
    # independent: scipy quad of the force (measured here: <= 1e-15)
    ref = _quad(lambda x: float(tm.clamped_wheel_force(x, soil, R, B, "series")), 0.0, z)
    assert float(tm.clamped_wheel_work(z, soil, R, B, "series")) == pytest.approx(ref, rel=1e-10)
    ref_p = _quad(lambda x: float(tm.clamped_wheel_force(x, soil, R, B, "paper")), 0.0, z)
    assert float(tm.clamped_wheel_work(z, soil, R, B, "paper")) == pytest.approx(ref_p, rel=1e-10)


def test_paper_eq24_and_triangle_consistency():
    """Eq. (24) = Eq. (22) with sigma_m of Eq. (23); Eq. (18) differs only by the line fit."""
    soil = _soil(n=0.9)
    z = 0.002
    kz = tm.clamped_wheel_kz_paper(soil, R, B)
    sigma_m = soil.modulus(B) * (z / B) ** soil.n
    # independent: Eqs. (22)-(23) as printed; round-off (measured 6.7e-16)
    assert float(tm.clamped_wheel_force(z, soil, R, B, "paper")) == pytest.approx(
        R * B * sigma_m * math.sqrt(tm.F_PAPER * z / R), rel=1e-12
    )
    # independent: Eq. (24) with the printed f = 2.0408 (measured 4.0e-6, the rounding of 2/0.98)
    assert kz == pytest.approx(soil.modulus(B) * math.sqrt(2.0408 * R) / B ** (soil.n - 1), rel=1e-4)
    z = 2e-6
    tri = float(tm.clamped_wheel_force(z, soil, R, B, "triangle"))
    # small angles: 2 (1 - cos t)/t ~ t  while Eq. (22) uses sqrt(f) = 1/0.98 * sqrt(2 * 0.98)
    # independent: small-angle limit (measured -1.3e-6)
    assert tri / float(tm.clamped_wheel_force(z, soil, R, B, "paper")) == pytest.approx(0.98**0.5, rel=1e-5)


@settings(max_examples=60, deadline=None)
@given(n=st.floats(0.1, 2.0), z1=st.floats(1e-5, 0.12), z2=st.floats(1e-5, 0.12))
def test_clamped_force_monotone_in_sinkage(n, z1, z2):
    soil = _soil(n=n)
    lo, hi = sorted((z1, z2))
    for method in ("series", "exact", "paper", "integral"):
        f_lo, f_hi = tm.clamped_wheel_force([lo, hi], soil, R, B, method)
        assert f_lo <= f_hi * (1 + 1e-12)  # independent: monotone integrand; 1e-12 is round-off


def test_clamped_bad_input():
    soil = _soil()
    with pytest.raises(ValueError, match="sinkage must be in"):
        tm.clamped_wheel_force(0.2, soil, R, B)
    with pytest.raises(ValueError, match="method must be one of"):
        tm.clamped_wheel_force(0.01, soil, R, B, "fem")


# ---------------------------------------------------------------- the paper's own figures


def test_eq35_kz_ratio_and_eq36_force_ratio():
    b = 0.06
    s1 = SoilParameters(n=0.2, k1=1e3, k2=1e5)
    s2 = s1.with_(n=1.6)
    ratio_kz = tm.clamped_wheel_kz_paper(s2, R, b) / tm.clamped_wheel_kz_paper(s1, R, b)
    assert ratio_kz == pytest.approx(b ** (0.2 - 1.6), rel=1e-12)  # independent: closed form; round-off
    assert ratio_kz == pytest.approx(51.36, abs=0.005)  # independent: paper's printed Eq. (35) (measured 51.3557)
    z = b / 2
    ratio_f = float(tm.clamped_wheel_force(z, s2, R, b, "paper") / tm.clamped_wheel_force(z, s1, R, b, "paper"))
    assert ratio_f == pytest.approx((z / b) ** (1.6 - 0.2), rel=1e-12)  # independent: closed form; round-off
    assert ratio_f == pytest.approx(0.379, abs=0.0005)  # independent: paper's printed Eq. (36) (measured 0.37893)
    # at z = b the exponent's effect vanishes (the paper's intersecting point)
    fb1 = float(tm.clamped_wheel_force(b, s1, R, b, "paper"))
    fb2 = float(tm.clamped_wheel_force(b, s2, R, b, "paper"))
    assert fb1 == pytest.approx(fb2, rel=1e-12)  # independent: (z/b)^n = 1 at z = b; round-off


def test_f_factor_and_eq19_refit():
    assert tm.F_PAPER == pytest.approx(2.0408, abs=5e-5)  # independent: paper's printed f = 2.0408 (measured 2.040816)
    # least squares through the origin, uniform samples on (0, 45 deg]
    # independent: continuous fit 6 (T - sin T) / T^3 = 0.96961 at T = 45 deg (measured 0.96959)
    assert tm.fit_eq19_gradient() == pytest.approx(0.9696, abs=1e-4)
    # independent: continuous least-squares slope by quad, 0.95448 (measured 0.95445)
    assert tm.fit_eq19_gradient(through_origin=False) == pytest.approx(0.9544, abs=1e-4)
    # the paper's 0.98 is what a through-origin fit gives up to about 36 deg
    # independent: paper's printed 0.98 (Eq. 19); 6 (T - sin T) / T^3 = 0.98001 at 36.4 deg (measured 0.98000)
    assert tm.fit_eq19_gradient(36.4) == pytest.approx(0.98, abs=2e-4)


def test_presets_in_clamped_force():
    soil = soil_preset("lunar_nominal", B)
    assert float(tm.clamped_wheel_force(0.02, soil, R, B)) > 0  # independent: physics sign


def test_stress_areas_against_quadrature_and_triangle():
    soil = _soil(n=0.6)
    z, s = 0.04, 0.3
    th1 = math.acos(1 - z / R)
    thm = (soil.c1 + soil.c2 * s) * th1
    sig_area, tau_area = tm.stress_areas(z, s, soil, R, B)
    ref_sig = _quad(lambda t: float(tm.normal_stress(t, th1, thm, soil, R, B)), 0.0, thm) + _quad(
        lambda t: float(tm.normal_stress(t, th1, thm, soil, R, B)), thm, th1
    )
    ref_tau = _quad(lambda t: float(tm.shear_stress(t, th1, thm, s, soil, R, B)), 0.0, thm) + _quad(
        lambda t: float(tm.shear_stress(t, th1, thm, s, soil, R, B)), thm, th1
    )
    # independent: scipy quad; measured here: <= 4.4e-16
    assert float(sig_area) == pytest.approx(ref_sig, rel=1e-6)
    assert float(tau_area) == pytest.approx(ref_tau, rel=1e-6)
    tri_sig, _ = tm.stress_areas(z, s, soil, R, B, method="triangular")
    fac_ns, _ = tm.modifying_factors(soil.n)
    peak = float(tm.normal_stress(thm, th1, thm, soil, R, B))
    # independent: triangle area 1/2 theta_1 fac_ns sigma_m; round-off (measured: exact)
    assert float(tri_sig) == pytest.approx(0.5 * th1 * fac_ns * peak, rel=1e-12)


def test_terramechanics_refuses_nan_and_out_of_range():
    from rover_soil_env import terramechanics as tm

    soil = soil_preset("dry_sand", 0.16)
    for call, name in (
        (lambda: tm.pressure_sinkage(math.nan, soil, 0.16), "sinkage"),
        (lambda: tm.janosi_shear(math.nan, 0.01, soil), "normal_stress"),
        (lambda: tm.slip_ratio(math.nan, 1.0), "travel_speed"),
        (lambda: tm.normal_stress(math.nan, 0.3, 0.1, soil, 0.13, 0.16), "theta"),
        (lambda: tm.series_coefficients(-1.0, 1e5, 0.13, 0.16), "n must be in"),
        (lambda: tm.driven_wheel_forces(0.02, 0.1, soil, 0.13, 0.16, n_nodes=0), "n_nodes"),
    ):
        with pytest.raises(ValueError, match=name):
            call()
    with pytest.raises(ValueError, match="k2 must be in"):
        soil.with_(k2=1e308)
