"""The reaper of an embedded Ray instance's processes (agents.studies.ray_reaper)."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from conftest import _kill_all, _still_running, _tree

pytest.importorskip("stable_baselines3")
pytest.importorskip("rliable")


def test_reaper_stops_the_tree_it_watches_and_nothing_else():
    """agents.studies.ray_reaper.reap: SIGTERM, then SIGKILL for what ignores it (as Ray's agents do),
    to the watched process and its descendants only; a PID whose start time differs (reused) and
    a process outside the tree are left alone."""
    if os.name != "posix":
        pytest.skip("the reaper is POSIX only")
    from agents.studies import ray_reaper

    assert ray_reaper.start(ray_reaper.children_of_self()) is None  # no new child: nothing to watch
    tree = subprocess.Popen(["sh", "-c", "sleep 300 & (trap '' TERM; sleep 300; :) & wait"])
    bystander = subprocess.Popen(["sleep", "300"])
    procs: list = []
    try:
        deadline = time.monotonic() + 30
        while len(procs := _tree(tree.pid)) < 3:  # sleep, the subshell and its sleep
            assert time.monotonic() < deadline, procs
            time.sleep(0.05)
        table = ray_reaper._table()
        watched = {tree.pid: table[tree.pid][1], bystander.pid: table[bystander.pid][1] + 60.0}
        signalled, killed = ray_reaper.reap(watched, grace=1.0)
        # independent: the tree built above (sh, its sleep, the subshell ignoring SIGTERM and its sleep)
        assert signalled == 4 and killed == 2, (signalled, killed)  # the subshell and its sleep
        assert tree.wait(timeout=10) == -signal.SIGTERM
        assert not _still_running(procs, 10)
        assert bystander.poll() is None  # "reused PID": not signalled
    finally:
        _kill_all(procs)
        for p in (tree, bystander):
            p.kill()
            p.wait()
