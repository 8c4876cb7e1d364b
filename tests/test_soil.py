"""Soil parameter validation, Bekker <-> Reece conversion and presets."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rover_soil_env.soil import SOIL_PRESETS, SoilParameters, from_bekker, preset_names, soil_preset
from rover_soil_env.terramechanics import pressure_sinkage


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("n", 0.0, r"n must be in \(0, 2\]"),
        ("n", 2.5, r"n must be in \(0, 2\]"),
        ("n", float("nan"), "n must be finite"),
        # k1 = -1 with k2 > 0 is a valid sand since the negative-k1 change (issue: soils from measurements)
        ("k1", 2e12, "k1 must be in"),
        ("k2", -1.0, "k2 must be in"),
        ("c", -5.0, "c must be in"),
        ("phi", math.pi / 2, "phi must be in"),
        ("K", 0.0, "K must be in"),
        ("c1", 1.2, "c1 must be in"),
        ("c2", -0.1, "c2 must be in"),
    ],
)
def test_invalid_fields_name_the_field(field, value, match):
    kwargs = dict(n=1.0, k1=1e3, k2=1e5)
    kwargs[field] = value
    with pytest.raises(ValueError, match=match):
        SoilParameters(**kwargs)


def test_k1_k2_not_both_zero():
    with pytest.raises(ValueError, match="k1 .* and k2 .* must not both be zero"):
        SoilParameters(n=1.0, k1=0.0, k2=0.0)


def test_c1_plus_c2_bounded():
    with pytest.raises(ValueError, match="c1 \\+ c2"):
        SoilParameters(n=1.0, k1=1.0, k2=1.0, c1=0.7, c2=0.5)


def test_from_dict_validation():
    soil = SoilParameters.from_dict({"n": 0.8, "k1": 1e3, "k2": 2e5, "phi_deg": 30.0})
    assert soil.phi == pytest.approx(math.radians(30.0))  # independent: degree conversion (default approx rel 1e-6)
    with pytest.raises(ValueError, match="unknown soil field"):
        SoilParameters.from_dict({"n": 0.8, "k1": 1e3, "k2": 2e5, "kphi": 3})
    with pytest.raises(ValueError, match="missing required"):
        SoilParameters.from_dict({"n": 0.8, "k1": 1e3})
    with pytest.raises(ValueError, match="either phi"):
        SoilParameters.from_dict({"n": 0.8, "k1": 1e3, "k2": 1.0, "phi": 0.1, "phi_deg": 5})


@given(
    n=st.floats(0.05, 2.0),
    k_c=st.floats(0.0, 1e6),
    k_phi=st.floats(1.0, 1e8),
    b=st.floats(0.01, 1.0),
    z=st.one_of(st.just(0.0), st.floats(1e-12, 0.3)),
)
def test_bekker_reece_same_pressure_both_ways(n, k_c, k_phi, b, z):
    soil = from_bekker(n=n, k_c=k_c, k_phi=k_phi, width=b)
    bekker_pressure = (k_c / b + k_phi) * z**n
    # independent: Bekker's form and the exact k = k_(c|phi) b^(n-1) identities; round-off (measured <= 6.7e-16)
    assert pressure_sinkage(z, soil, b) == pytest.approx(bekker_pressure, rel=1e-12, abs=1e-300)
    back = soil.to_bekker(b)
    assert back.k_c == pytest.approx(k_c, rel=1e-12, abs=1e-300)
    assert back.k_phi == pytest.approx(k_phi, rel=1e-12)
    again = back.to_reece(b)
    assert again.k1 == pytest.approx(soil.k1, rel=1e-12, abs=1e-300)
    assert again.k2 == pytest.approx(soil.k2, rel=1e-12)


def test_presets_are_complete_and_valid():
    required = {"dry_sand", "sandy_loam", "clayey_soil", "lete_sand", "lunar_nominal", "mars_dlr_simulant"}
    assert required <= set(preset_names())
    for name in preset_names():
        assert SOIL_PRESETS[name].source, f"preset {name} has no source"
        soil = soil_preset(name, 0.16)
        assert soil.name == name
        # the Reece form reproduces the published Bekker pressure at the conversion width
        # independent: Bekker's form with the preset's own n, k_c, k_phi; round-off (measured <= 3.3e-16)
        p = SOIL_PRESETS[name]
        z = np.linspace(0, 0.1, 7)
        np.testing.assert_allclose(pressure_sinkage(z, soil, 0.16), (p.k_c / 0.16 + p.k_phi) * z**p.n, rtol=1e-12)


def test_preset_values_as_published():
    # independent: Wong, Theory of Ground Vehicles, as published (exact equality)
    dry = SOIL_PRESETS["dry_sand"]
    assert (dry.n, dry.k_c, dry.k_phi, dry.c, dry.phi_deg, dry.K) == (1.1, 0.99e3, 1528.43e3, 1.04e3, 28.0, 0.010)
    lete = SOIL_PRESETS["lete_sand"]
    assert (lete.n, lete.k_c, lete.k_phi, lete.c, lete.phi_deg, lete.K) == (0.79, 102e3, 5301e3, 1.3e3, 31.1, 0.012)


def test_unknown_preset():
    with pytest.raises(ValueError, match="unknown soil preset 'mud'"):
        soil_preset("mud", 0.16)
