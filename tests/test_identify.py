"""Identification of pressure-sinkage parameters from plate tests (rover_soil_env.identify, rover-soil identify)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import ROOT

import rover_soil_env
from rover_soil_env import identify as idf
from rover_soil_env.dynamics import RoverParameters, RoverSimulator
from rover_soil_env.envs.config import resolve_soil
from rover_soil_env.identify import cli as identify_cli
from rover_soil_env.soil import SoilParameters, from_bekker, load_soil
from rover_soil_env.terramechanics import clamped_wheel_force, pressure_sinkage

# The project's shared data when it is next to the checkout, else the verbatim copy in tests/data
# (MIT licence, provenance in its README), so that CI on a fresh clone fits the real plates too.
_SHARED = ROOT.parent / "shared/data/cmu-sandbox-plates"
_COPY = ROOT / "tests/data/cmu-sandbox-plates"
CMU_DIR = Path(os.environ.get("ROVER_SOIL_CMU_PLATES", _SHARED if _SHARED.is_dir() else _COPY))
CMU_FILES = sorted(CMU_DIR.glob("plate_*mm_*.csv"))

DIAMETERS = (0.06, 0.08, 0.10)
TRUE = {
    "bekker": {"n": 1.2, "k_c": -1.5e5, "k_phi": 9.0e6},
    "reece": {"n": 1.3, "k1": -6.0e4, "k2": 3.0e6},
    "size-power": {"n": 1.3, "k": 1.0e8, "m": -1.2},
}


def _synthetic(model: str, seed: int = 1, **kw) -> list[idf.PlateTest]:
    args = dict(repeats=3, z_max=0.03, points=200, noise=0.02, test_spread=0.05, seed=seed)
    args.update(kw)
    return idf.synthetic_plate_tests(model, TRUE[model], DIAMETERS, **args)


# --------------------------------------------------------------------------------------
# negative k1 / k_c soils: accepted, checked at the width
# --------------------------------------------------------------------------------------


def test_negative_kc_accepted_where_the_modulus_is_positive():
    soil = from_bekker(n=1.4, k_c=-2.3e5, k_phi=1.2e7, width=0.16)
    assert soil.k1 < 0  # independent: k1 = k_c b^(n-1) has the sign of k_c
    z = np.linspace(0.0, 0.05, 6)
    # independent: Bekker's p = (k_c / b + k_phi) z^n by hand; round-off only
    np.testing.assert_allclose(pressure_sinkage(z, soil, 0.16), (-2.3e5 / 0.16 + 1.2e7) * z**1.4, rtol=1e-12)
    assert soil.modulus(0.16) == pytest.approx(soil.k1 + soil.k2 * 0.16)  # independent: k1 + k2 b by hand
    # a Reece round trip at the same width
    back = soil.to_bekker(0.16)
    assert back.k_c == pytest.approx(-2.3e5) and back.k_phi == pytest.approx(1.2e7)  # independent: the values given


def test_negative_modulus_error_names_width_and_modulus():
    with pytest.raises(ValueError, match=r"width b = 0.01 m: k_c / b \+ k_phi = .* <= 0"):
        from_bekker(n=1.4, k_c=-2.3e5, k_phi=1.2e7, width=0.01)
    soil = from_bekker(n=1.4, k_c=-2.3e5, k_phi=1.2e7, width=0.16)
    with pytest.raises(ValueError, match=r"width b = 0.01 m: k1 \+ k2 b = .* Pa <= 0"):
        soil.check_width(0.01)
    with pytest.raises(ValueError, match="width b = 0.01 m"):
        clamped_wheel_force(0.01, soil, 0.13, 0.01)
    with pytest.raises(ValueError, match="width b = 0.01 m"):
        RoverSimulator(RoverParameters(width=0.01), soil)
    with pytest.raises(ValueError, match="width b = 0.01 m"):
        resolve_soil(soil, 0.01)
    with pytest.raises(ValueError, match="k_phi must be in"):
        from_bekker(n=1.0, k_c=-1.0, k_phi=0.0, width=0.1)


def test_constructor_accepts_negative_k1_only_with_positive_k2():
    soil = SoilParameters(n=1.0, k1=-1.0, k2=1e5)
    assert soil.modulus(0.16) == pytest.approx(-1.0 + 1e5 * 0.16)  # independent: k1 + k2 b by hand
    with pytest.raises(ValueError, match=r"width b = 1e-06 m"):
        soil.check_width(1e-6)  # independent: below b = -k1 / k2 = 1e-5 m the modulus is negative
    with pytest.raises(ValueError, match="k2 must be in .*needs k2 > 0"):
        SoilParameters(n=1.0, k1=-1.0, k2=0.0)
    assert SoilParameters.from_dict({"n": 1.0, "k1": -1.0, "k2": 1e5}) == soil
    assert SoilParameters.from_dict(soil.as_dict()) == soil


def test_env_runs_a_negative_k1_soil_and_rejects_it_at_a_too_small_width(env):
    soil = {"n": 1.37, "k1": -1.2e5, "k2": 5.9e6}
    obs, info = env.reset(seed=0, options={"soil": soil, "drop_height": 0.2})
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        assert np.all(np.isfinite(obs))
    assert info["soil_k1"] == pytest.approx(-1.2e5)  # independent: the soil given
    narrow = gym.make(rover_soil_env.ENV_ID, rover={"width": 0.01})
    with pytest.raises(ValueError, match="width b = 0.01 m"):
        narrow.reset(seed=0, options={"soil": soil})
    paper = gym.make(rover_soil_env.ENV_ID, law="paper")
    paper.reset(seed=0, options={"soil": soil})


# --------------------------------------------------------------------------------------
# synthetic plates
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("model", idf.MODELS)
def test_synthetic_parameters_recovered_within_their_intervals(model):
    tests = _synthetic(model)
    boot = idf.bootstrap(tests, model, resamples=80, seed=3)
    for name, true in TRUE[model].items():
        lo, hi = boot.interval(name)
        assert lo <= true <= hi, (name, true, lo, hi)  # independent: the parameters the data was made with
        # regression value (measured here: point errors <= 0.1 % for n, 2-7 % for the moduli, 13 % for
        # size-power's k; 0.061 on size-power's m, within max(0.15 |m|, 0.05) = 0.18)
        assert boot.point.params[name] == pytest.approx(true, rel=0.15, abs=0.05)


def test_offsets_recover_a_known_shift():
    shifts = np.array([0.0015, -0.001, 0.0005, 0.002, 0.0, -0.0015, 0.001, -0.0005, 0.0])
    tests = _synthetic("bekker", test_spread=0.0, offsets=shifts)
    fit = idf.fit_model(tests, "bekker")
    np.testing.assert_allclose(fit.offsets, shifts, atol=2e-4)  # regression value (measured here: 1.3e-5 m)
    assert fit.params["n"] == pytest.approx(TRUE["bekker"]["n"], rel=0.03)  # regression value (measured here: 0.02 %)
    # excluding the offset biases the fit: a worse fit and a worse n
    none = idf.fit_model(tests, "bekker", offset="none")
    assert none.rms_rel_error > 3 * fit.rms_rel_error  # regression value (measured here: 13.4 times)
    assert abs(none.params["n"] - 1.2) > abs(fit.params["n"] - 1.2)  # regression value (measured here: 0.108 vs 0.0003)
    assert np.all(none.offsets == 0.0)


@pytest.mark.parametrize("model", ["bekker", "size-power"])
def test_cross_validation_picks_the_true_model(model):
    diam = (0.04, 0.07, 0.12, 0.2)
    params = {"bekker": {"n": 0.8, "k_c": 4.0e5, "k_phi": 1.0e6}, "size-power": {"n": 0.8, "k": 5.0e5, "m": 0.9}}
    tests = idf.synthetic_plate_tests(
        model, params[model], diam, repeats=2, noise=0.02, test_spread=0.03, points=150, seed=5
    )
    cv = idf.cross_validate(tests)
    assert cv.best == model, cv.to_dict()
    assert cv.diameters == diam


def test_bootstrap_is_reproducible_with_a_seed():
    tests = _synthetic("size-power")
    # 4 resamples: equal or not does not depend on how many (the recovery test above runs 80)
    a = idf.bootstrap(tests, "size-power", resamples=4, seed=11)
    b = idf.bootstrap(tests, "size-power", resamples=4, seed=11)
    c = idf.bootstrap(tests, "size-power", resamples=4, seed=12)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples, c.samples)


def test_circular_plate_b_is_the_radius():
    """Bekker's b of a circular plate is its radius: data made with b = d/2 is recovered with the default."""
    assert "its **radius**, ``b = d / 2``" in idf.__doc__ and "(Bekker's)" in idf.__doc__
    true = {"n": 1.1, "k_c": 2.0e5, "k_phi": 4.0e6}
    tests = idf.synthetic_plate_tests("bekker", true, DIAMETERS, noise=0.005, plate_length="radius", seed=2)
    radius = idf.fit_model(tests, "bekker", offset="none")
    assert radius.plate_length == "radius"
    for key, value in true.items():
        assert radius.params[key] == pytest.approx(value, rel=0.02)  # regression value (measured here: <= 0.05 %)
    # the same data read with b = diameter: k_c doubles, k_phi and n are unchanged
    diameter = idf.fit_model(tests, "bekker", offset="none", plate_length="diameter")
    # independent: b doubles, so k_c / b is the same with twice k_c; regression value (measured here: 0.03 % and 0.05 %)
    assert diameter.params["k_c"] == pytest.approx(2 * true["k_c"], rel=0.02)
    assert diameter.params["k_phi"] == pytest.approx(true["k_phi"], rel=0.02)
    # and the pressure under a given plate is what was generated
    z = np.linspace(0.0, 0.03, 5)
    expected = (true["k_c"] / 0.04 + true["k_phi"]) * z ** true["n"]  # independent: Bekker's formula, b = 0.04 m
    # regression value (measured here: 0.03 %)
    np.testing.assert_allclose(radius.pressure(0.08, z), expected, rtol=0.03)


def test_wheel_conversion_uses_the_plate_of_radius_b():
    tests = _synthetic("size-power")
    fit = idf.fit_model(tests, "size-power")
    z = np.linspace(0.0, 0.03, 7)
    for b in (0.05, 0.16):
        soil = fit.to_reece(b)
        assert soil.k1 == 0.0  # independent: the size-power model has no k_c term
        # the Eq. (1) pressure at width b is the plate model's pressure under a plate of diameter 2 b
        # independent: the same pressure written two ways; round-off only (also below)
        np.testing.assert_allclose(pressure_sinkage(z, soil, b), fit.pressure(2 * b, z), rtol=1e-12)
    np.testing.assert_allclose(
        pressure_sinkage(z, fit.to_reece(0.05, plate_diameter=0.116), 0.05), fit.pressure(0.116, z), rtol=1e-12
    )
    bekker = idf.fit_model(_synthetic("bekker"), "bekker")
    np.testing.assert_allclose(pressure_sinkage(z, bekker.to_reece(0.05), 0.05), bekker.pressure(0.1, z), rtol=1e-12)
    reece = idf.fit_model(_synthetic("reece"), "reece")
    np.testing.assert_allclose(pressure_sinkage(z, reece.to_reece(0.16), 0.16), reece.pressure(0.32, z), rtol=1e-12)


def test_predict_wheel_band_contains_the_point_fit():
    tests = _synthetic("bekker")
    boot = idf.bootstrap(tests, "bekker", resamples=30, seed=0)
    z = np.linspace(0.0, 0.04, 9)
    pred = idf.predict_wheel(boot, 0.058, 0.05, z)
    expected = clamped_wheel_force(z, boot.point.to_reece(0.05), 0.058, 0.05, method="exact")
    np.testing.assert_allclose(pred.force, expected)  # independent: the exact wheel force of the point fit
    # regression value (measured here: lo <= 0.983 force and force <= 0.976 hi); 1.001: room for round-off
    assert np.all(pred.lo[1:] <= pred.force[1:] * 1.001) and np.all(pred.force[1:] <= pred.hi[1:] * 1.001)
    assert pred.invalid == 0


def test_single_diameter_fits_n_and_one_modulus():
    true = {"n": 1.1, "k_c": 0.0, "k_phi": 5.0e6}
    tests = idf.synthetic_plate_tests("bekker", true, (0.08,), repeats=3, noise=0.01, seed=4)
    warnings = idf.check_tests(tests)
    assert any("not identifiable" in w for w in warnings)
    result = idf.identify(tests, resamples=10)
    assert list(result.fits) == ["size-independent"] and result.cv is None
    fit = result.fits["size-independent"].point
    assert set(fit.params) == {"n", "k_phi"}
    assert fit.params["k_phi"] == pytest.approx(5.0e6, rel=0.05)  # regression value (measured here: 0.06 %)
    with pytest.raises(ValueError, match="three or more plate diameters"):
        idf.cross_validate(tests)


# --------------------------------------------------------------------------------------
# the CMU plates
# --------------------------------------------------------------------------------------


@pytest.mark.skipif(len(CMU_FILES) != 9, reason=f"CMU plate data not found in {CMU_DIR}")
def test_cmu_plates_fit_in_the_documented_range(env):
    """Regression values of the fit in docs/identify.md ("Your own soil"), not physical truths."""
    tests = idf.read_plate_tests(CMU_FILES)
    assert sorted({t.diameter for t in tests}) == [0.06, 0.08, 0.1]  # independent: the data's file names
    bekker = idf.fit_model(tests, "bekker")
    assert 1.30 <= bekker.params["n"] <= 1.45  # regression value (measured here: 1.371)
    # regression value (measured here: -2.37e5); negative: larger plates sink less
    assert -3.0e5 <= bekker.params["k_c"] <= -1.8e5
    assert 0.9e7 <= bekker.params["k_phi"] <= 1.5e7  # regression value (measured here: 1.17e7)
    assert np.all(np.abs(bekker.offsets) < 0.003)  # regression value (measured here: largest 2.1 mm)
    size_power = idf.fit_model(tests, "size-power")
    assert 1.33 <= size_power.params["n"] <= 1.48  # regression value (measured here: 1.406)
    assert -1.45 <= size_power.params["m"] <= -1.18  # regression value (measured here: -1.309)
    cv = idf.cross_validate(tests)
    assert cv.best == "size-power"
    assert cv.mean_rms("size-power") < 0.15 < cv.mean_rms("bekker")  # regression value (measured here: 0.101 and 0.263)
    # the fitted soil runs in the env at the default rover width
    soil = bekker.to_reece(RoverParameters().width)
    env.reset(seed=0, options={"soil": soil, "drop_height": 0.3})
    for _ in range(20):
        env.step(np.zeros(1, dtype=np.float32))


# --------------------------------------------------------------------------------------
# files and the CLI
# --------------------------------------------------------------------------------------


def _write_csv(path: Path, rows: list[tuple], header: str = "sinkage_m,force_N") -> Path:
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def _good_rows(scale: float = 1.0, n: int = 30) -> list[tuple[float, float]]:
    z = np.linspace(0.0005, 0.02, n)
    return [(float(a), float(scale * 2e5 * a**1.3)) for a in z]


@pytest.fixture
def plate_dir(tmp_path: Path) -> Path:
    for d, scale in ((60, 1.0), (80, 1.6), (100, 2.4)):
        for r in (1, 2):
            _write_csv(tmp_path / f"plate_{d}mm_test_{r}.csv", _good_rows(scale * (1 + 0.05 * r)))
    return tmp_path


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    code = identify_cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("rows", "header", "match"),
    [
        (None, "sinkage_m,force", r"bad\.csv: row 0 \(line 1, the header\): missing column\(s\) \['force_N'\]"),
        ("nan", None, r"bad\.csv: row 4 \(line 5\): force_N is nan"),
        ("negative", None, r"bad\.csv: row 1 \(line 2\): negative sinkage_m"),
        ("decreasing", None, r"bad\.csv: row 7 \(line 8\): sinkage_m decreases"),
        ("text", None, r"bad\.csv: row 3 \(line 4\): sinkage_m is 'abc', not a number"),
    ],
)
def test_cli_bad_rows_name_file_and_row(plate_dir, capsys, rows, header, match):
    good = _good_rows()
    if rows == "nan":
        good[3] = (good[3][0], float("nan"))
    elif rows == "negative":
        good[0] = (-0.001, good[0][1])
    elif rows == "decreasing":
        good[6] = (good[4][0], good[6][1])
    elif rows == "text":
        good[2] = ("abc", good[2][1])
    bad = _write_csv(plate_dir / "bad.csv", good, header or "sinkage_m,force_N")
    files = sorted(str(p) for p in plate_dir.glob("plate_*.csv")) + [str(bad)]
    code, out, err = _run(files + ["--diameter"] + ["0.08"] * len(files) + ["--out", str(plate_dir / "o")], capsys)
    assert code == 2
    assert err.startswith("error: ")
    assert "Traceback" not in err
    assert bad.name in err
    import re

    assert re.search(match, err), err


def test_python_dash_m_runs_the_command_of_the_library(plate_dir):
    """``python -m rover_soil_env.identify`` is ``rover-soil identify`` without agents: its version
    line, and bad input as one line with status 2."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}

    def run(*args: str) -> subprocess.CompletedProcess:
        cmd = [sys.executable, "-m", "rover_soil_env.identify", *args]
        return subprocess.run(cmd, capture_output=True, text=True, cwd=plate_dir, env=env, timeout=120)

    done = run("--version")
    assert done.returncode == 0 and done.stdout == f"rover-soil identify {rover_soil_env.__version__}\n", done.stderr
    done = run("no-such-plate.csv", "--no-plots")
    assert done.returncode == 2 and done.stderr == "error: file not found: no-such-plate.csv\n", done.stderr


def test_cli_single_test(plate_dir, capsys):
    one = sorted(plate_dir.glob("plate_*.csv"))[0]
    code, _, err = _run([str(one), "--out", str(plate_dir / "o")], capsys)
    assert code == 2
    assert f"{one.name}: only one plate test" in err


def test_cli_single_diameter_says_so_and_fits_n_and_one_modulus(plate_dir, capsys):
    files = [str(p) for p in sorted(plate_dir.glob("plate_60mm_*.csv"))]
    out_dir = plate_dir / "one"
    code, out, err = _run(files + ["--out", str(out_dir), "--bootstrap", "5", "--no-plots"], capsys)
    assert code == 0, err
    assert "one plate diameter (60 mm): the size dependence is not identifiable" in out
    fit = json.loads((out_dir / "fit.json").read_text())
    assert list(fit["models"]) == ["size-independent"]
    assert set(fit["models"]["size-independent"]["params"]) == {"n", "k_phi"}


@pytest.mark.parametrize("value", ["0", "-0.06"])
def test_cli_diameter_must_be_positive(plate_dir, capsys, value):
    files = [str(p) for p in sorted(plate_dir.glob("plate_*.csv"))]
    code, _, err = _run(files + ["--diameter", value, "--out", str(plate_dir / "o")], capsys)
    assert code == 2 and "--diameter must be > 0 m" in err
    with pytest.raises(idf.PlateDataError, match=r"plate_100mm_test_1\.csv: plate diameter must be > 0 m"):
        idf.read_plate_csv(files[0], float(value))


def test_cli_diameter_needed_when_the_name_has_none(plate_dir, capsys):
    plain = _write_csv(plate_dir / "test_a.csv", _good_rows())
    files = [str(p) for p in sorted(plate_dir.glob("plate_*.csv"))] + [str(plain)]
    code, _, err = _run(files + ["--out", str(plate_dir / "o")], capsys)
    assert code == 2 and "test_a.csv: cannot tell the plate diameter" in err
    code, _, err = _run(files + ["--diameter", "0.06", "0.08", "--out", str(plate_dir / "o")], capsys)
    assert code == 2 and "one --diameter for all files or one per file" in err


def test_cli_writes_fit_report_plots_and_a_loadable_soil(env, plate_dir, capsys):
    files = [str(p) for p in sorted(plate_dir.glob("plate_*.csv"))]
    out_dir = plate_dir / "out"
    code, out, err = _run(
        files + ["--out", str(out_dir), "--bootstrap", "8", "--predict-wheel", "0.058", "0.05"], capsys
    )
    assert code == 0, err
    assert "plate diameter 0.06 m from the file name" in out
    for name in ("fit.json", "report.md", "fits.png", "soil.yml", "soil.json", "wheel_prediction.csv"):
        assert (out_dir / name).is_file(), name
    for model in idf.MODELS:
        assert (out_dir / f"soil_{model}.yml").is_file()
    report = (out_dir / "report.md").read_text()
    assert "Cross-validation" in report and "radius 0.058 m, width 0.05 m" in report
    from_json = SoilParameters.from_dict(json.loads((out_dir / "soil.json").read_text()))
    assert load_soil(out_dir / "soil.yml") == from_json
    assert load_soil(out_dir / "soil.json", 0.16) == from_json
    env.reset(seed=0, options={"soil": str(out_dir / "soil.yml"), "drop_height": 0.1})
    info = env.step(np.zeros(1, dtype=np.float32))[4]
    # independent: the soil file given
    assert info["soil_n"] == pytest.approx(from_json.n) and info["soil_k1"] == pytest.approx(from_json.k1)
    header = (out_dir / "wheel_prediction.csv").read_text().splitlines()[0]
    assert header.startswith("sinkage_m,bekker_force_N,bekker_lo_N,bekker_hi_N")


def test_soil_files_round_trip_and_bekker_form(tmp_path):
    yaml = pytest.importorskip("yaml")
    soil = from_bekker(n=1.37, k_c=-2.37e5, k_phi=1.17e7, width=0.16, name="x", K=1e-05)
    for ext in ("yml", "json"):
        path = idf.write_soil_file(idf.soil_file_values(soil), tmp_path / f"s.{ext}", "a comment")
        assert load_soil(path, 0.16) == soil
    # YAML 1.1 reads 1e-05 as a string: the writer adds the decimal point
    assert isinstance(yaml.safe_load((tmp_path / "s.yml").read_text())["K"], float)
    bek = tmp_path / "b.json"
    bek.write_text(json.dumps({"n": 1.37, "k_c": -2.37e5, "k_phi": 1.17e7, "name": "x", "K": 1e-05}))
    assert load_soil(bek, 0.16) == soil
    with pytest.raises(ValueError, match="needs the wheel width"):
        load_soil(bek)
    with pytest.raises(ValueError, match=r"b\.json.*width b = 0.01 m"):
        load_soil(bek, 0.01)
    (tmp_path / "list.yml").write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="must hold one mapping"):
        load_soil(tmp_path / "list.yml")
    with pytest.raises(ValueError, match=r"soil file .*missing\.yml. does not exist"):
        resolve_soil(str(tmp_path / "missing.yml"), 0.16)
    (tmp_path / "evil.yml").write_text("n: !!python/object/apply:os.system ['echo hi']\nk1: 1\nk2: 1\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_soil(tmp_path / "evil.yml")


def test_env_takes_a_fit_object_directly(env):
    fit = idf.fit_model(_synthetic("bekker"), "bekker")
    soil = resolve_soil(fit, 0.16)
    assert soil == fit.to_reece(0.16)
    env.reset(seed=0, options={"soil": fit, "drop_height": 0.1})
    assert math.isfinite(float(env.step(np.zeros(1, dtype=np.float32))[1]))


@pytest.mark.usefixtures("close_figures")
def test_identify_fit_legends_are_readable(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from rover_soil_env import identify as idf

    tests = idf.synthetic_plate_tests(
        "size-power", {"n": 1.3, "k": 1.0e8, "m": -1.2}, (0.06, 0.08, 0.10), repeats=3, points=80, seed=1
    )
    # names as in the CMU data set
    tests = [
        dataclasses.replace(t, name=f"plate_{t.diameter * 1000:.0f}mm_force-displacement_{j + 1}.csv")
        for j, t in enumerate(tests)
    ]
    result = idf.identify(tests, ["bekker", "size-power"], resamples=4, seed=0)
    monkeypatch.setattr(plt, "close", lambda *a, **k: None)  # keep the figure to inspect it
    idf.plot_fits(result, tmp_path / "fits.png")
    fig = plt.gcf()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 3  # one per plate diameter, not one per panel
    for legend in legends:
        sizes = [t.get_fontsize() for t in legend.get_texts()]
        assert min(sizes) >= 8, sizes  # regression value (measured here: 9 pt); 8 pt: the smallest readable
        labels = [t.get_text() for t in legend.get_texts()]
        assert all(len(label) <= 12 for label in labels), labels  # independent: "test 1", "95 % band", "fit"
