"""The package's structure: layers, one definition of each concept, docs generated from code."""

from __future__ import annotations

import ast
import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

import rover_soil_env
from rover_soil_env.envs import spec
from rover_soil_env.kernel import layout

PACKAGE = ROOT / "rover_soil_env"


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)


BLOCK_OPTIONAL = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in ("gymnasium", "matplotlib", "torch", "PIL", "stable_baselines3", "yaml"):
            raise ImportError("blocked: " + name)
sys.meta_path.insert(0, Block())
"""


def test_physics_imports_and_runs_without_gymnasium_matplotlib_or_torch():
    code = BLOCK_OPTIONAL + (
        "import rover_soil_env\n"
        "from rover_soil_env import RoverParameters, simulate, soil_preset\n"
        "from rover_soil_env import kernel, laws, terramechanics, dynamics\n"
        "from rover_soil_env.envs import spec, config\n"
        "r = RoverParameters()\n"
        "t = simulate(r, soil_preset('dry_sand', r.width), drop_height=0.2, duration=1.0)\n"
        # independent: physics sign (a drop sinks the wheel)
        "assert t.peak_sinkage > 0\n"
        "print('ok')\n"
    )
    proc = _run(code)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-3000:]


def test_physics_import_loads_no_optional_dependency():
    proc = _run(
        "import sys, rover_soil_env.dynamics, rover_soil_env.terramechanics, rover_soil_env.laws\n"
        "print(sorted(m for m in ('gymnasium', 'matplotlib', 'torch', 'PIL') if m in sys.modules))"
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stderr[-3000:]


@pytest.mark.parametrize(
    "order",
    ["import rover_soil_env\nimport gymnasium as gym\n", "import gymnasium as gym\nimport rover_soil_env\n"],
    ids=["package-first", "gymnasium-first"],
)
def test_env_registered_in_either_import_order(order):
    proc = _run(order + "env = gym.make('RoverSoilDrop-v0')\nprint(env.reset(seed=0)[0].shape)")
    assert proc.returncode == 0 and proc.stdout.strip() == "(7,)", proc.stderr[-3000:]


PRIVATE_IMPORT = re.compile(r"import.*\._|from .*\._")


@pytest.mark.parametrize("folder", ["agents", "benchmarks", "scripts"])
def test_no_private_module_imported_outside_the_package(folder):
    offenders = []
    for path in sorted((ROOT / folder).rglob("*.py")):
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if PRIVATE_IMPORT.search(line):
                offenders.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert not offenders


def _imports(path: Path) -> list[ast.ImportFrom]:
    return [n for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.ImportFrom)]


def test_the_library_imports_nothing_of_the_application():
    """Issue 21: no module under rover_soil_env/ imports agents (nor tools or benchmarks), at any
    depth: at the top of a module or inside a function. The README generator that runs the
    application lives in tools/."""
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            else:
                continue
            for name in names:
                if name.split(".")[0] in ("agents", "tools", "benchmarks"):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name}")
    assert not offenders


def test_the_tools_are_not_in_the_wheel():
    """tools/ is for the repository (python -m tools.readme), not installed with the package."""
    line = re.search(r"^include = \[(.*)\]$", (ROOT / "pyproject.toml").read_text(), re.M)
    assert line is not None  # [tool.setuptools.packages.find]
    include = re.findall(r'"([^"]+)"', line.group(1))
    assert "rover_soil_env*" in include and not any(p.startswith("tools") for p in include), include


def test_no_private_names_cross_modules_inside_the_package():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in _imports(path):
            module = node.module or ""
            if module == "__future__":
                continue
            private_module = any(part.startswith("_") for part in module.split("."))
            private_names = [a.name for a in node.names if a.name.startswith("_")]
            if private_module or private_names:
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: from {module} import {private_names}")
    assert not offenders


def test_the_contact_law_is_built_in_one_function():
    """Only laws.py turns a soil into loading-curve coefficients (terramechanics defines the formulas)."""
    builders = {"series_coefficients", "clamped_wheel_coefficients", "clamped_wheel_kz_paper"}
    users = set()
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                name = getattr(node.func, "id", None) or getattr(node.func, "attr", None)
                if name in builders:
                    users.add(path.relative_to(PACKAGE).as_posix())
    assert users <= {"laws.py", "terramechanics.py"}, users
    laws_calls = [
        n.func.id
        for n in ast.walk(ast.parse((PACKAGE / "laws.py").read_text()))
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in builders
    ]
    assert laws_calls == ["series_coefficients"]


def test_env_id_and_version_defined_once():
    literal = '"RoverSoilDrop-v0"'
    where = [
        p.relative_to(ROOT).as_posix()
        for folder in ("rover_soil_env", "agents", "benchmarks", "scripts")
        for p in (ROOT / folder).rglob("*.py")
        if literal in p.read_text()
    ]
    assert where == ["rover_soil_env/envs/spec.py"]
    assert rover_soil_env.ENV_ID == spec.ENV_ID
    assert rover_soil_env.__version__ == importlib.metadata.version("rover-soil-env")
    assert "__version__ =" not in (PACKAGE / "__init__.py").read_text().split("try:")[0]


def test_kernel_layout_names_every_index_once():
    """Each array's index constants, listed here by hand, are its positions 0 .. size - 1, each once,
    and each points at the field of its name; the size is the number of fields and of constants."""
    y = {"z_s": layout.Z_S, "z_us": layout.Z_US, "v_s": layout.V_S, "v_us": layout.V_US}
    params = {
        "m_s": layout.M_S,
        "m_us": layout.M_US,
        "k_s": layout.K_S,
        "c_s": layout.C_S,
        "gravity": layout.GRAV,
        "stroke_min": layout.D_MIN,
        "stroke_max": layout.D_MAX,
        "bump_stiffness": layout.K_BUMP,
        "radius": layout.RADIUS,
        "law_exponent": layout.P_EXP,
        "rtol": layout.RTOL,
        "atol_z": layout.ATOL_Z,
        "atol_v": layout.ATOL_V,
    }
    fs = {
        "t": layout.F_T,
        "rut_depth": layout.F_ZMAX,
        "last_step": layout.F_H,
        "actuator_net_work": layout.F_WORK,
        "actuator_work": layout.F_ABSWORK,
    }
    js = {
        "stage": layout.J_STAGE,
        "zone": layout.J_ZONE,
        "boundary": layout.J_BND,
        "events": layout.J_NEV,
        "rk_steps": layout.J_RKS,
        "rk_evaluations": layout.J_RKE,
        "flags": layout.J_FLAGS,
    }
    assert layout.N_Y == 4  # independent: the two-mass model's state, a position and a velocity per mass
    for fields, size, constants in (
        (layout.Y_FIELDS, layout.N_Y, y),
        (layout.PARAM_FIELDS, layout.N_FIXED, params),
        (layout.FS_FIELDS, layout.N_FS, fs),
        (layout.JS_FIELDS, layout.N_JS, js),
    ):
        names = [f if isinstance(f, str) else f[0] for f in fields]
        assert len(set(names)) == len(names), names  # no field named twice
        assert sorted(constants.values()) == list(range(size)), constants  # every index once, none out of range
        assert len(names) == size and {names[i]: i for i in constants.values()} == constants, (names, constants)
    bits = [layout.BND_STAGE, layout.BND_UP, layout.BND_DN, layout.BND_RF]
    assert sorted(bits) == [1, 2, 4, 8]


def test_observation_space_and_docstring_come_from_the_spec():
    import gymnasium as gym

    for mode, privileged in (("default", False), ("privileged", True)):
        env = gym.make("RoverSoilDrop-v0", observation_mode=mode)
        names = spec.observation_names(privileged)
        assert env.observation_space.shape == (len(names),)
        low, high = spec.observation_bounds(env.unwrapped.config.rover.radius, privileged)
        np.testing.assert_array_equal(env.observation_space.low, low.astype(np.float32))
        np.testing.assert_array_equal(env.observation_space.high, high.astype(np.float32))
        _, info = env.reset(seed=0)
        assert {f"reward_{n}" for n in spec.REWARD_NAMES} <= set(info)
    doc = rover_soil_env.envs.RoverSoilDropEnv.__doc__
    for line in spec.observation_markdown().splitlines() + spec.reward_markdown().splitlines():
        assert line in doc
    assert "{observation_table}" not in doc and "{reward_table}" not in doc


def test_observation_signature_mismatch_names_the_difference():
    ok = spec.observation_signature()
    spec.check_observation_signature(ok)
    swapped = dict(ok, names=[ok["names"][1], ok["names"][0], *ok["names"][2:]])
    with pytest.raises(ValueError, match="order"):
        spec.check_observation_signature(swapped)
    with pytest.raises(ValueError, match="trained for env 'Pendulum-v1'"):
        spec.check_observation_signature(dict(ok, env_id="Pendulum-v1"))


@pytest.mark.slow
def test_readme_tables_match_their_generators():
    """Every deterministic README table is what `python -m tools.readme` prints."""
    from tools.readme import README, drift

    diff = drift(README.read_text())
    assert diff == "", "README tables drifted; run `python -m tools.readme --write`:\n" + diff
