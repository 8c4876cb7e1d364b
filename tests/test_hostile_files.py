"""Hostile files (issue 20): nothing runs, hangs or eats memory, and every error is one short line naming the file."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

from rover_soil_env.files import FileFormatError, check_zip, parse_json, parse_yaml, read_text
from rover_soil_env.soil import load_soil

#: The audit's 477-byte alias bomb: 9 levels of 9 aliases, 9^9 = 387 M strings once expanded.
ALIAS_BOMB = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{','.join([f'*{chr(97 + i)}'] * 9)}]\n" for i in range(8)
)
SHORT = 400  # the longest error message a hostile file may cause [characters]


def _refused_quickly(call, match: str, seconds: float = 5.0) -> str:
    start = time.perf_counter()
    with pytest.raises(ValueError, match=match) as info:
        call()
    # independent: a hang guard (an unchecked bomb takes minutes and gigabytes), not a tuned value
    assert time.perf_counter() - start < seconds
    message = str(info.value)
    assert len(message) < SHORT, message[:1000]  # independent: SHORT, the limit set above
    return message


def test_the_alias_bomb_is_the_audits():
    assert len(ALIAS_BOMB) < 600 and ALIAS_BOMB.count("*") == 72  # independent: the audit's file (342 characters)


@pytest.mark.parametrize("name", ["soil.yml", "soil.yaml"])
def test_alias_bomb_in_a_soil_file_is_refused_at_once(tmp_path, name):
    path = tmp_path / name
    path.write_text(ALIAS_BOMB)
    message = _refused_quickly(lambda: load_soil(path), "anchors")
    assert str(path) in message


def test_alias_bomb_in_a_training_config_is_refused_at_once(tmp_path):
    from agents.training.config import load_train_config
    from agents.training.schema import ConfigError

    path = tmp_path / "cfg.yml"
    path.write_text(
        "RoverSoilDrop-v0:\n  n_envs: 2\n" + "".join("  " + line + "\n" for line in ALIAS_BOMB.splitlines())
    )
    message = _refused_quickly(lambda: load_train_config(path, "ppo"), "anchors")
    assert str(path) in message
    with pytest.raises(ConfigError):
        load_train_config(path, "ppo")


def test_a_plain_alias_and_duplicate_keys_are_refused(tmp_path):
    with pytest.raises(FileFormatError, match="line 2: YAML aliases"):
        parse_yaml("a: 1\nb: *x\n", "f.yml")
    path = tmp_path / "soil.yml"
    path.write_text("n: 0.8\nk1: 1000\nk1: 2000\nk2: 1.0e6\n")
    message = _refused_quickly(lambda: load_soil(path), "line 3: duplicate key 'k1'")
    assert str(path) in message
    path = tmp_path / "soil.json"
    path.write_text('{"n": 0.8, "k1": 1000, "k2": 1e6, "n": 1.1}')
    _refused_quickly(lambda: load_soil(path), "duplicate key 'n'")


def test_deep_nesting_is_refused_without_recursion(tmp_path):
    deep = "[" * 100_000 + "]" * 100_000
    _refused_quickly(lambda: parse_json(deep, "f.json"), "nested 100000 levels deep")
    path = tmp_path / "soil.json"
    path.write_text(deep)
    _refused_quickly(lambda: load_soil(path), "nested")
    path = tmp_path / "soil.yml"
    path.write_text(deep)
    _refused_quickly(lambda: load_soil(path), "nested deeper than 32", seconds=10)
    assert parse_json('{"a": "[[[[[[", "b": [[1]]}', "f.json") == {"a": "[[[[[[", "b": [[1]]}  # strings skipped


@pytest.mark.parametrize("name", ["soil.yml", "plate_60mm_x.csv"])
def test_a_fifo_is_refused_not_read_forever(tmp_path, name):
    """A FIFO named like a soil file or a plate test: refused at once (in a child, so a hang cannot hang the suite)."""
    fifo = tmp_path / name
    os.mkfifo(fifo)
    reader = "load_soil" if name.endswith(".yml") else "read_plate_csv"
    code = (
        "import sys\n"
        "from rover_soil_env.soil import load_soil\n"
        "from rover_soil_env.identify import read_plate_csv\n"
        f"try:\n    {reader}(sys.argv[1])\nexcept ValueError as exc:\n    print(exc)\n"
    )
    done = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True, text=True, timeout=60)
    assert "not a regular file" in done.stdout, done.stdout + done.stderr[-2000:]


def test_non_regular_oversize_and_non_utf8_files_name_the_file(tmp_path):
    folder = tmp_path / "soil.yml"
    folder.mkdir()
    _refused_quickly(lambda: load_soil(folder), "is a folder")
    folder.rmdir()
    path = tmp_path / "soil.yml"
    path.write_bytes(b"n: 0.8\nname: \xff\xfe\n")
    assert str(path) in _refused_quickly(lambda: load_soil(path), "not UTF-8")
    path.write_bytes(b"# " + b"x" * (2 * 2**20) + b"\n")
    _refused_quickly(lambda: load_soil(path), "at most 1,048,576 are read")
    _refused_quickly(lambda: read_text(path, "plate test", max_bytes=1000), "plate test")
    _refused_quickly(lambda: load_soil(tmp_path / "missing.yml"), "does not exist")


def test_a_zip_bomb_is_refused_before_anything_is_inflated(tmp_path):
    """1.5 GB of zeros in a small archive: the declared size is checked, nothing is decompressed."""
    path = tmp_path / "bomb.npz"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        info = zipfile.ZipInfo("data")
        info.compress_type = zipfile.ZIP_DEFLATED
        with archive.open(info, "w", force_zip64=True) as entry:
            block = bytes(2**24)
            for _ in range(96):  # 1.5 GiB
                entry.write(block)
    assert path.stat().st_size < 5 * 2**20  # regression value (measured here: 1,565,576 bytes for 1.5 GiB)
    _refused_quickly(lambda: check_zip(path, "labels", max_entry_bytes=2**28), "entry 'data' inflates to 1,610,612,736")
    path.write_bytes(b"not a zip")
    _refused_quickly(lambda: check_zip(path, "labels"), "not a valid zip archive")


def _shipped_labels_copy(tmp_path: Path) -> Path:
    import shutil

    from agents.evaluation.labels import SHIPPED_LABELS

    for suffix in (".json", ".npz"):
        shutil.copy(SHIPPED_LABELS / f"undamped{suffix}", tmp_path / f"undamped{suffix}")
    return tmp_path / "undamped.json"


@pytest.mark.parametrize(
    "corrupt, match",
    [
        (lambda doc: [doc], "format 'list'"),
        (lambda doc: {k: v for k, v in doc.items() if k != "results"}, "'results' must be a list"),
        (lambda doc: {**doc, "results": "x" * 200_000}, "'results' must be a list"),
        (lambda doc: {k: v for k, v in doc.items() if k != "recipe"}, "recipe"),
        (lambda doc: {**doc, "env_kwargs": [1]}, "'env_kwargs' must be a mapping"),
    ],
)
def test_malformed_label_files_name_the_file(tmp_path, corrupt, match):
    from agents.evaluation.labels import load_labels

    jpath = _shipped_labels_copy(tmp_path)
    jpath.write_text(json.dumps(corrupt(json.loads(jpath.read_text()))))
    message = _refused_quickly(lambda: load_labels(tmp_path, "undamped"), match)
    assert str(jpath) in message


def test_deep_label_json_and_labels_without_actions_name_the_file(tmp_path):
    from agents.evaluation.labels import load_labels

    jpath = _shipped_labels_copy(tmp_path)
    npath = jpath.with_suffix(".npz")
    with np.load(npath) as data:
        arrays = {k: data[k] for k in data.files if k != "actions"}
    np.savez(npath, **arrays)
    assert str(npath) in _refused_quickly(
        lambda: load_labels(tmp_path, "undamped"), r"missing array\(s\) \['actions'\]"
    )
    jpath.write_text("[" * 50_000 + "]" * 50_000)
    assert str(jpath) in _refused_quickly(lambda: load_labels(tmp_path, "undamped"), "nested 50000 levels deep")


def test_the_shipped_files_still_load():
    """The limits refuse nothing the project ships: every soil file, config and label file."""
    from agents.evaluation.labels import SHIPPED_LABELS, load_labels
    from agents.training.config import load_yaml

    for path in sorted((ROOT / "configs").glob("*.yml")) + sorted((ROOT / "agents" / "configs").glob("*.yml")):
        assert load_yaml(path) is not None, path
    names = sorted({p.stem for p in SHIPPED_LABELS.glob("*.json")})
    assert len(names) >= 15  # regression value (measured here: 15 shipped label files)
    for name in names:
        assert load_labels(SHIPPED_LABELS, name) is not None, name


PLATES = ROOT / "tests" / "data" / "cmu-sandbox-plates"


def test_identify_refuses_sinkage_in_mm_and_diameters_in_mm_naming_the_unit(tmp_path):
    from rover_soil_env.identify import PlateDataError, read_plate_csv

    source = sorted(PLATES.glob("plate_60mm_*.csv"))[0]
    with pytest.raises(PlateDataError, match=r"plate diameter 60 m \(from --diameter\).*in mm\? 60 mm is 0.06 m"):
        read_plate_csv(source, diameter=60)
    lines = source.read_text().splitlines()
    header, rows = lines[0].split(","), [r.split(",") for r in lines[1:] if r.strip()]
    iz = header.index("sinkage_m")
    for r in rows:
        r[iz] = repr(float(r[iz]) * 1000)  # the same curve, sinkage written in mm
    mm = tmp_path / source.name
    mm.write_text("\n".join([",".join(header), *(",".join(r) for r in rows)]) + "\n")
    with pytest.raises(PlateDataError, match=r"sinkage_m reaches .* m, more than a plate test sinks.*in mm\?"):
        read_plate_csv(mm)
    # independent: 60 mm in its name; the real file still reads
    assert read_plate_csv(source).diameter == pytest.approx(0.06)


def test_identify_refuses_the_same_test_given_twice():
    from rover_soil_env.identify import PlateDataError, check_tests, read_plate_tests

    one = sorted(PLATES.glob("plate_*.csv"))[0]
    with pytest.raises(PlateDataError, match="the same test as"):
        check_tests(read_plate_tests([one] * 9))
    assert check_tests(read_plate_tests(sorted(PLATES.glob("plate_*.csv")))) == []  # the nine distinct tests


def test_a_yaml_11_string_number_gets_a_hint(tmp_path):
    path = tmp_path / "soil.yml"
    path.write_text("n: 0.8\nk1: 1e3\nk2: 1.0e+6\n")
    message = _refused_quickly(lambda: load_soil(path), "k1 must be a real number, got str '1e3'")
    assert "YAML 1.1" in message and "1.0e+3" in message and str(path) in message
    path.write_text("n: 0.8\nk1: 1.0e+3\nk2: 1.0e+6\n")
    assert load_soil(path).k1 == 1000.0  # independent: 1.0e+3 as written


def test_the_command_line_reports_parse_errors_in_one_line_and_debug_shows_the_traceback(monkeypatch, capsys):
    """A RecursionError, MemoryError or OSError reaching the CLI is one line, exit 2; --debug re-raises."""
    import types

    from agents import cli, commandline

    errors = (
        RecursionError("maximum recursion depth exceeded"),
        MemoryError("Unable to allocate 25.5 TiB"),
        OSError(5, "I/O error", "x.zip"),
    )
    for exc in errors:

        def main(argv, exc=exc):
            raise exc

        monkeypatch.setitem(sys.modules, "fake_command", types.SimpleNamespace(main=main))
        monkeypatch.setitem(cli.COMMANDS, "fake", ("fake_command", "a test command", "rl", ()))
        assert cli.main(["fake"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and type(exc).__name__ in err and "Traceback" not in err
        with pytest.raises(type(exc)):
            cli.main(["fake", "--debug"])
    line = commandline.error_line(MemoryError("Unable to allocate " + "x" * 5000))
    assert line.startswith("MemoryError: Unable to allocate") and len(line) <= commandline.MAX_MESSAGE


def test_a_rover_dict_is_checked_at_the_envs_gravity_and_the_gravity_bound_is_stated():
    import gymnasium as gym

    from rover_soil_env.dynamics import RoverParameters

    default = RoverParameters()
    m_s = 0.08 * default.k_s / 2.0  # static compression within the stroke up to 2 m/s^2 only
    env = gym.make("RoverSoilDrop-v0", gravity="moon", rover={"m_s": m_s})
    assert env.unwrapped.config.rover.gravity == 1.62  # independent: the Moon's surface gravity, 1.62 m/s^2
    with pytest.raises(ValueError, match="gravity 3.71 m/s.2.*this rover takes gravity up to 2 m/s"):
        gym.make("RoverSoilDrop-v0", gravity="mars", rover={"m_s": m_s})
    with pytest.raises(ValueError, match="not inside the rover dict"):
        gym.make("RoverSoilDrop-v0", rover={"gravity": 1.62})
    with pytest.raises(ValueError, match=r"gravity 100 m/s\^2.*up to 28.42 m/s\^2"):
        gym.make("RoverSoilDrop-v0", gravity=100)
    gym.make("RoverSoilDrop-v0", gravity=28.0).close()  # docs/security.md's bound for the default rover holds


def _policy_copy(tmp_path: Path) -> Path:
    import shutil

    run = tmp_path / "run"
    shutil.copytree(ROOT / "agents" / "policies" / "ppo", run)
    (run / "checksums.json").unlink(missing_ok=True)  # the tests edit files on purpose
    return run


def test_a_zip_bomb_model_is_refused_before_it_is_inflated(tmp_path):
    """The audit's case: a small model.zip whose data entry inflates to 1.5 GB (it took 38 s and 4.8 GB)."""
    from agents.training.policies import load_policy

    run = _policy_copy(tmp_path)
    with zipfile.ZipFile(run / "model.zip", "w", compression=zipfile.ZIP_DEFLATED) as archive:
        info = zipfile.ZipInfo("data")
        info.compress_type = zipfile.ZIP_DEFLATED
        with archive.open(info, "w", force_zip64=True) as entry:
            block = b" " * 2**24
            for _ in range(96):
                entry.write(block)
    assert (run / "model.zip").stat().st_size < 5 * 2**20  # regression value (measured here: 1,565,577 bytes)
    message = _refused_quickly(lambda: load_policy(run, "ppo"), "inflates to 1,610,612,736 bytes", seconds=60)
    assert str(run / "model.zip") in message


@pytest.mark.parametrize(
    "entry, value, match",
    [
        ("clip_obs", 0.0, r"clip_obs is 0.0; accepted: \[0.001, 1e\+06\]"),
        ("clip_obs", float("nan"), "clip_obs is nan"),
        ("epsilon", -1e9, "epsilon is -1000000000.0"),
        ("gamma", 2.0, "gamma is 2.0"),
    ],
)
def test_nonsense_normalisation_settings_are_refused_naming_the_file(tmp_path, entry, value, match):
    from agents.training.policies import load_policy

    run = _policy_copy(tmp_path)
    path = run / "vecnormalize.npz"
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays[entry] = np.array(value)
    np.savez(path, **arrays)
    message = _refused_quickly(lambda: load_policy(run, "ppo"), match, seconds=60)  # imports torch
    assert str(path) in message


def test_a_run_config_with_an_alias_or_a_duplicate_key_is_refused(tmp_path):
    from agents.training.policies import load_policy

    run = _policy_copy(tmp_path)
    text = (run / "config.yml").read_text()
    (run / "config.yml").write_text("bomb: &a [1, 2]\nagain: *a\n" + text)
    assert str(run / "config.yml") in _refused_quickly(lambda: load_policy(run, "ppo"), "anchors", seconds=60)
    (run / "config.yml").write_text(text + "\n" + text.splitlines()[0] + "\n")
    _refused_quickly(lambda: load_policy(run, "ppo"), "duplicate key", seconds=60)


def test_what_the_project_writes_has_no_aliases():
    """``safe_dump`` writes &id001/*id001 for a shared object; dump_yaml writes it out, so it reads back."""
    import yaml

    from rover_soil_env.files import dump_yaml

    shared = [1, 2]
    doc = {"a": shared, "b": shared}
    assert "&id" in yaml.safe_dump(doc)
    assert "&" not in dump_yaml(doc) and parse_yaml(dump_yaml(doc), "x.yml") == doc


@pytest.mark.parametrize(
    "actions, match",
    [
        (np.ones((2, 1), dtype=bool), "must hold real numbers, got dtype bool"),
        (np.ones((2, 1), dtype=complex), "must hold real numbers, got dtype complex128"),
        (np.array([["a"], ["b"]]), "must hold real numbers, got dtype <U1"),
        (np.zeros((2, 2)), r"actions must have shape \(2, 1\), got \(2, 2\)"),
        (np.zeros(3), r"actions must have shape \(2, 1\), got \(3,\)"),
        (np.array([[0.0], [np.nan]]), "actions must be finite"),
    ],
)
def test_the_sb3_adapter_checks_actions_as_the_envs_do(actions, match):
    pytest.importorskip("stable_baselines3")
    from rover_soil_env.sb3 import make_native_vec_env

    venv = make_native_vec_env(n_envs=2, seed=0)
    venv.reset()
    with pytest.raises(ValueError, match=match):
        venv.step_async(actions)
        venv.step_wait()
    venv.step_async(np.zeros((2, 1), dtype=np.float32))  # a good action still steps
    venv.step_wait()
    venv.close()


def _processes_with(marker: str) -> list[int]:
    """PIDs of the live processes whose environment holds ``marker``."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            if marker.encode() in (proc / "environ").read_bytes():
                status = (proc / "status").read_text()
                if "State:\tZ" not in status:
                    found.append(int(proc.name))
                else:
                    found.append(-int(proc.name))  # a zombie: defunct
        except OSError:
            continue
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc to find leftover processes")
@pytest.mark.parametrize("command", ["oracle", "evaluate"])
def test_sigint_during_oracle_planning_exits_at_once_without_traceback_or_leftovers(tmp_path, command):
    """The audit: one try of three did not exit in 120 s, the others printed KeyboardInterrupt
    tracebacks and left defunct helpers. Ctrl-C during planning now stops the pool."""
    marker = f"ROVER_SOIL_SIGINT_TEST={os.getpid()}-{command}"
    key, value = marker.split("=")
    args = ["--scenarios", "40", "--seed", "7", "--no-progress", "--out", str(tmp_path / "out")]
    if command == "evaluate":
        args += ["--controllers", "passive", "oracle", "--suspension", "damped"]
    else:
        args += ["--workers", "2"]
    env = {**os.environ, key: value, "ROVER_SOIL_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen(
        [sys.executable, "-m", "agents.cli", command, *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C as in a terminal: a run started in the background of a non-interactive shell
        # (`cmd &`) ignores SIGINT, and a child inherits that, so the signal would never arrive
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    # the parent, the forkserver and at least one planner (evaluate: and its two figure workers)
    started = 5 if command == "evaluate" else 3
    deadline = time.monotonic() + 120
    while len([p for p in _processes_with(marker) if p > 0]) < started and time.monotonic() < deadline:
        time.sleep(0.2)
    assert child.poll() is None, child.communicate()
    time.sleep(1.0)
    sent = time.monotonic()
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=60)
    waited = time.monotonic() - sent
    assert child.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err[-2000:]
    assert err.strip().splitlines()[-1] == "interrupted"
    # independent: the requirement, out at once after Ctrl-C (2 s); measured: 5 of 5 under 2 s when it was
    # set (commit cdd1267), 2.52 s and 5.60 s in a full run here at a load average of about 10 on 2 cores
    assert waited < 2.0, f"exited {waited:.2f} s after SIGINT"
    time.sleep(0.5)
    assert _processes_with(marker) == [], "helpers left alive or defunct"


def test_masses_whose_product_underflows_are_refused_by_name():
    from rover_soil_env.dynamics import RoverParameters

    for kwargs, name in (({"m_s": 1e-200, "m_us": 1e-200}, "m_s"), ({"m_us": 1e-300}, "m_us"), ({"m_s": 1e12}, "m_s")):
        with pytest.raises(ValueError, match=rf"{name} must be in \[0.001, 1e\+06\] kg"):
            RoverParameters(**kwargs)


def test_identify_refuses_a_huge_wheel_and_a_file_as_out_before_the_fit(tmp_path, capsys):
    from rover_soil_env.identify.cli import main

    plates = [str(p) for p in sorted(PLATES.glob("plate_*.csv"))]
    start = time.perf_counter()
    assert main([*plates, "--predict-wheel", "1e6", "1e6", "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    assert "--predict-wheel RADIUS WIDTH must each be in [0.005, 5] m" in capsys.readouterr().err
    taken = tmp_path / "a-file"
    taken.write_text("x")
    assert main([*plates, "--out", str(taken), "--no-plots"]) == 2
    assert f"--out {taken}: exists and is not a folder" in capsys.readouterr().err
    assert time.perf_counter() - start < 10  # independent: refused before the fit (about 20 s)


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda doc: {k: v for k, v in doc.items() if k != "config_file"}, "names no config_file"),
        (lambda doc: {**doc, "algo": ["x"] * 5000}, r"algo is \['x', 'x'"),
        (lambda doc: [doc], "expected a mapping at the top level"),
    ],
)
def test_resume_of_a_bad_run_config_is_one_error_naming_the_file(tmp_path, edit, match):
    import yaml

    from agents.training.schema import ConfigError
    from agents.training.train import train

    run = _policy_copy(tmp_path)
    doc = yaml.safe_load((run / "config.yml").read_text())
    (run / "config.yml").write_text(yaml.safe_dump(edit(doc)))
    with pytest.raises((ConfigError, ValueError), match=match) as info:
        train(None, None, resume=run, progress_bar=False)
    assert len(str(info.value)) < SHORT


def _one_error_line(err: str, *names: str) -> str:
    """The command's error: the last line of ``err``, short, naming each of ``names``; before it
    only progress lines (``rover-soil ...``): no traceback, no warning."""
    assert "Traceback" not in err, err[-3000:]
    lines = err.strip().splitlines()
    assert lines and lines[-1].startswith("error: "), err[-3000:]
    assert all(line.startswith("rover-soil ") for line in lines[:-1]), err[-3000:]
    line = lines[-1]
    assert len(line) < SHORT, line[:1000]
    for name in names:
        assert name in line, line
    return line


#: Address space of a command run by :func:`_run_cli` [bytes]: a buffer that is not refused up
#: front is then a quick MemoryError, never a machine driven out of memory.
CLI_ADDRESS_SPACE = 8 * 2**30


def _run_cli(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``python -m agents.cli ARGS`` of this tree, in ``tmp_path``, its memory capped at :data:`CLI_ADDRESS_SPACE`."""

    def cap() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (CLI_ADDRESS_SPACE, CLI_ADDRESS_SPACE))

    env = {**os.environ, "ROVER_SOIL_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "agents.cli", *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=cap if sys.platform.startswith("linux") else None,
    )


class _MakesAMarker:
    """Unpickled, it creates the file ``path`` (``open(path, "w")``): proof that code ran."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (open, (str(self.path), "w"))


@pytest.mark.parametrize("kind", ["pickle", "torch.save"])
def test_a_pickled_policy_pth_is_refused_naming_the_file_and_runs_nothing(tmp_path, kind):
    """The audit: torch's UnpicklingError reached the user, ending with its advice to pass
    weights_only=False. Now one line names the archive and the entry; the pickle never runs."""
    import io
    import pickle

    import torch

    marker = tmp_path / "marker"
    if kind == "pickle":
        payload = pickle.dumps(_MakesAMarker(marker))
        pickle.loads(payload).close()  # the payload is live: unpickled, it makes the marker
    else:
        buffer = io.BytesIO()
        torch.save({"weight": _MakesAMarker(marker)}, buffer)
        payload = buffer.getvalue()
        with zipfile.ZipFile(io.BytesIO(payload)) as saved:  # the pickle inside torch's zip format
            pickled = saved.read(next(n for n in saved.namelist() if n.endswith("data.pkl")))
        pickle.loads(pickled)["weight"].close()  # the payload is live (it holds no tensor to resolve)
    assert marker.exists()
    marker.unlink()
    run = _policy_copy(tmp_path)
    archive = run / "model.zip"
    with zipfile.ZipFile(archive) as source:
        entries = [(info, source.read(info)) for info in source.infolist()]
    with zipfile.ZipFile(archive, "w") as target:
        for info, data in entries:
            target.writestr(info, payload if info.filename == "policy.pth" else data)
    args = ["--controllers", f"ppo:{run}", "--suspension", "damped", "--scenarios", "2", "--no-progress"]
    done = _run_cli(tmp_path, "evaluate", *args, "--out", str(tmp_path / "out"))
    assert done.returncode == 2, done.stderr[-3000:]
    line = _one_error_line(done.stderr, str(archive), "'policy.pth'", "not a torch file of weights only")
    assert done.stderr.strip() == line  # no torch warning either
    for advice in ("weights_only=False", "`weights_only` set to `False`", "add_safe_globals", "safe_globals"):
        assert advice not in done.stderr
    assert not marker.exists(), "the pickle ran"
    assert not (tmp_path / "out").exists()
    from agents.files import UnsafeFileError
    from agents.training.loading import load_model  # train --resume loads the whole model: the same
    from rover_soil_env.envs.config import EnvConfig

    with pytest.raises(UnsafeFileError, match=r"entry 'policy.pth' is not a torch file of weights only"):
        load_model("ppo", run, EnvConfig(), device="cpu")
    assert not marker.exists(), "the pickle ran"


@pytest.mark.parametrize(
    "algo, hyperparameters, args, names",
    [
        (  # the audit's (n_envs 1e5, now above MAX_N_ENVS): SB3 asked for 25.5 TiB and raised MemoryError
            "ppo",
            "n_envs: 65536\n  n_steps: 10000000\n",
            [],
            ["key 'n_steps' and key 'n_envs'", "655,360,000,000 transitions of 56 bytes", "(33.4 TiB)"],
        ),
        ("ppo", "n_steps: 10000000\n", ["--n-envs", "65536"], ["key 'n_steps' and --n-envs", "(33.4 TiB)"]),
        ("sac", "buffer_size: 1000000000\n", [], ["key 'buffer_size'", "1,000,000,000 transitions of 72 bytes"]),
    ],
)
def test_a_buffer_too_large_to_allocate_is_refused_before_anything_is_built(
    tmp_path, algo, hyperparameters, args, names
):
    path = tmp_path / "huge.yml"
    path.write_text(f"RoverSoilDrop-v0:\n  n_timesteps: 1000\n  policy: MlpPolicy\n  {hyperparameters}")
    out = tmp_path / "run"
    done = _run_cli(tmp_path, "train", "--algo", algo, "--config", str(path), "--out", str(out), "--no-progress", *args)
    assert done.returncode == 2, done.stderr[-3000:]
    _one_error_line(done.stderr, str(path), *names, "at most 17,179,869,184 bytes (16.0 GiB) are allowed")
    assert not out.exists()  # refused before the run folder, the envs or the model


@pytest.mark.parametrize(
    "hyperparameters, args, name",
    [("n_envs: 100000000\n", [], "key 'n_envs'"), ("", ["--n-envs", "100000000"], "--n-envs")],
)
def test_too_many_envs_are_refused_before_they_are_built(tmp_path, hyperparameters, args, name):
    """A SAC config with n_envs 1e8 passed the buffer bound (7.2 GB) and then ran the machine out
    of memory building the envs."""
    path = tmp_path / "many.yml"
    path.write_text(f"RoverSoilDrop-v0:\n  n_timesteps: 1000\n  policy: MlpPolicy\n  {hyperparameters}")
    out = tmp_path / "run"
    done = _run_cli(
        tmp_path, "train", "--algo", "sac", "--config", str(path), "--out", str(out), "--no-progress", *args
    )
    assert done.returncode == 2, done.stderr[-3000:]
    _one_error_line(done.stderr, name, "must be in [1, 65,536], got 100,000,000")
    assert not out.exists()


def test_buffer_bytes_is_what_sb3_allocates_and_the_shipped_configs_are_far_below_the_bound():
    """The bound's arithmetic (agents.training.config.buffer_bytes) against SB3's buffers, and its margin."""
    from stable_baselines3.common.vec_env import VecFrameStack

    from agents.training.config import MAX_BUFFER_BYTES, TrainConfig, algo_class, buffer_bytes, load_train_config
    from rover_soil_env.sb3 import make_native_vec_env

    cases = [
        ("ppo", {"n_steps": 16, "batch_size": 8}, 3, None, {}),
        ("ppo", {"n_steps": 8, "batch_size": 8}, 2, 3, {"observation_mode": "privileged"}),
        ("sac", {"buffer_size": 1001}, 4, None, {}),
        ("sac", {"buffer_size": 2}, 5, 2, {}),  # fewer than n_envs: SB3 keeps one row of n_envs
        ("recurrent-ppo", {"n_steps": 8, "batch_size": 8}, 3, None, {}),  # the default LSTM: 1 layer of 256
        (
            "recurrent-ppo",
            {"n_steps": 4, "batch_size": 4, "lstm": {"lstm_hidden_size": 5, "n_lstm_layers": 2}},
            2,
            2,
            {},
        ),
    ]
    for algo, hp, n_envs, frame_stack, env_kwargs in cases:
        hp = dict(hp)
        lstm = hp.pop("lstm", {})
        venv = make_native_vec_env(n_envs, seed=0, **env_kwargs)
        venv = VecFrameStack(venv, frame_stack) if frame_stack else venv
        policy = "MlpLstmPolicy" if algo == "recurrent-ppo" else "MlpPolicy"
        model = algo_class(algo)(policy, venv, device="cpu", policy_kwargs=lstm or None, **hp)
        buffer = model.replay_buffer if algo == "sac" else model.rollout_buffer
        allocated = sum(v.nbytes for v in vars(buffer).values() if isinstance(v, np.ndarray))
        cfg = TrainConfig(ROOT / "x.yml", algo, n_envs, 1, policy, None, lstm, env_kwargs, {}, hp)
        cfg.frame_stack = frame_stack
        assert buffer_bytes(cfg)[2] == allocated, (algo, hp, n_envs, frame_stack, env_kwargs)
        venv.close()
    for name, algo in [(n, n.split("_")[0]) for n in ("ppo", "ppo_fast", "ppo_undamped", "sac", "sac_fast")] + [
        ("sac_native", "sac"),
        ("sac_undamped", "sac"),
        ("sbx_sac_fast", "sbx-sac"),
        ("ppo_hard", "ppo"),
        ("sac_hard", "sac"),
        ("recurrent_ppo_hard", "recurrent-ppo"),
    ]:
        cfg = load_train_config(name, algo)
        assert buffer_bytes(cfg)[2] < MAX_BUFFER_BYTES / 500, name  # 0.2 MB and 22 MB against 16 GiB


@pytest.mark.parametrize(
    "text, match",
    [
        ("-" * 3000, "cannot parse '-----"),  # the audit's: a RecursionError, or a 3,000-character echo
        ("-" * 3000 + "1", "cannot parse '-----"),  # Python's parser: RecursionError during ast construction
        ("-" * 100 + "1", "nested deeper than 32 levels"),
        ("{[1]: 2}", "a mapping key must be a plain value"),  # was TypeError: unhashable type: 'list'
        ("dict(log_std_init=-'abc')", "a minus sign goes before a number"),  # was TypeError: bad operand type
    ],
)
def test_a_hostile_policy_kwargs_string_is_one_line_naming_the_file_and_the_key(tmp_path, capsys, text, match):
    from agents import cli

    path = tmp_path / "cfg.yml"
    path.write_text(f'RoverSoilDrop-v0:\n  n_timesteps: 1000\n  policy: MlpPolicy\n  policy_kwargs: "{text}"\n')
    code = cli.main(["train", "--algo", "ppo", "--config", str(path), "--out", str(tmp_path / "run"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err[-3000:]
    _one_error_line(err, f"{path}: key 'policy_kwargs'", match)


@pytest.mark.parametrize(
    "module, args",
    [
        ("agents.evaluation.evaluate", ["--controllers", "passive", "--suspension", "damped", "--scenarios", "1"]),
        ("agents.training.train", ["--algo", "ppo", "--config", "ppo_fast", "--timesteps", "64"]),
    ],
)
def test_python_dash_m_of_a_command_module_has_the_same_one_line_errors(tmp_path, module, args):
    """``python -m agents.<module>`` goes through rover-soil's handler: an OSError (here an --out
    inside /proc, where nothing can be created) is one line with exit 2, not a traceback."""
    env = {**os.environ, "ROVER_SOIL_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", module, *args, "--out", "/proc/rover-soil-test/out", "--no-progress"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 2, done.stderr[-3000:]
    _one_error_line(done.stderr, "FileNotFoundError", "/proc/rover-soil-test", "(--debug shows the traceback)")
