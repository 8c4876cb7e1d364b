"""Fate sharing for the embedded Ray instance of ``rover-soil sweep`` (POSIX only).

    python -m agents.studies.ray_reaper PID:START [PID:START ...]   (started by :func:`start`)

Why: ``ray.init()`` without an address starts a local Ray node (gcs_server, raylet, dashboard,
monitor, log_monitor; the raylet starts the workers and two agents). When the driver dies
without running its ``atexit`` shutdown (SIGKILL, the OOM killer), most of them notice and
exit, but with Ray 2.61 ``ray::DashboardAgent`` and ``ray::RuntimeEnvAgent`` stay alive for
ever, reparented to PID 1: their fate-sharing watcher (``ray/_private/process_watcher.py``)
sees the raylet die ("Raylet is dead! Exiting Runtime Env Agent", "_check_parent_via_pipe: The
parent is dead.") and then hangs reporting the raylet's death to the dead GCS
(``report_raylet_error_logs``) before its ``sys.exit``. Upstream: ray-project/ray#2005
(processes started by ``ray.init()`` are not cleaned up when the driver dies unexpectedly) and
ray-project/ray#39092 (the runtime env agent leaked when the raylet dies; its fix reused the
dashboard agent's watcher, the one that hangs here). Ray's own reaper
(``ray/_private/ray_process_reaper.py``) does not help: it runs only where the kernel cannot
fate-share, not on Linux, where Ray's direct children get ``PR_SET_PDEATHSIG`` instead and the
raylet's agents, as seen, nothing.

How: :func:`start` (called by the driver right after ``ray.init``) passes the processes that
``ray.init`` started (the driver's new children, each with its start time) to this module, run
as a child in a session of its own (Ctrl-C in the terminal and a kill of the driver's process
group do not reach it), with a pipe on its standard input whose write end only the driver
holds and never writes. End of file on that pipe means the driver is gone, however it died.
Until then the reaper records every descendant of those processes, every ``POLL_S`` seconds.
Then it stops (SIGSTOP) what it recorded and their live descendants, so nothing forks while it
looks, sends SIGTERM (and SIGCONT), waits up to ``GRACE_S`` seconds and SIGKILLs the rest.

It only signals processes it recorded as descendants of the processes ``ray.init`` started,
each checked by its start time first (a reused PID is left alone): never the driver's other
children, nor anything else on the machine. After a normal exit (Ray's ``atexit`` shutdown
has run) the pipe closes too and the reaper finds nothing, or Ray processes in their own
shutdown, to stop: harmless. Limits: a process started by one of them after the last look and
orphaned before the reaper saw it (under ``POLL_S`` seconds), and anything once the reaper
itself is SIGKILLed, are missed, and a child that the driver forks without ``exec`` holds
the pipe open until it exits; ``ray stop --force`` cleans up leftovers (docs/sweeps.md).
POSIX only: on Windows (no SIGSTOP, no ``select`` on a pipe) :func:`start` does nothing.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO
from agents import paths

__all__ = ["GRACE_S", "POLL_S", "children_of_self", "descendants", "reap", "start"]

#: Seconds between two looks at the process tree while the driver lives.
POLL_S = 1.0
#: Seconds the processes get after SIGTERM before SIGKILL.
GRACE_S = 3.0
#: How long :func:`start` waits for the reaper's first look (its "ready" line).
READY_TIMEOUT_S = 30.0
READY = b"ready"
#: A process is identified by its PID and its start time: seconds since boot from /proc on
#: Linux (exact), psutil's ``create_time`` elsewhere (derived from the boot time, which moves
#: when the clock is stepped). A PID reused within a second of the first process's start is
#: impossible in practice, so start times within this many seconds match.
SAME_START_S = 1.0

Procs = dict[int, float]  # PID -> start time
Table = dict[int, tuple[int, float]]  # PID -> (parent PID, start time)

#: The running reaper: the driver holds the write end of its stdin here until it exits.
_reaper: subprocess.Popen[bytes] | None = None

# One look at every process costs ~5 ms through /proc against ~20 ms through psutil's Process
# objects (90 processes): the reaper runs for the whole sweep next to the trials.
_LINUX = sys.platform.startswith("linux") and os.path.exists("/proc/self/stat")
_TICKS = os.sysconf("SC_CLK_TCK") if _LINUX else 100


def _stat(pid: int) -> tuple[int, float] | None:
    """(parent PID, start time) of a live process; None if it is gone or a zombie."""
    if _LINUX:
        try:
            with open(f"/proc/{pid}/stat", "rb") as f:
                data = f.read()
            # "pid (comm) state ppid ... starttime (22nd) ...": comm may hold spaces and ")"
            fields = data[data.rindex(b")") + 2 :].split()
            if fields[0] in (b"Z", b"X"):
                return None
            return int(fields[1]), int(fields[19]) / _TICKS
        except (OSError, ValueError, IndexError):  # gone, or exiting while read
            return None
    import psutil  # macOS, BSD

    try:
        proc = psutil.Process(pid)
        with proc.oneshot():
            if proc.status() == psutil.STATUS_ZOMBIE:
                return None
            return proc.ppid(), proc.create_time()
    except psutil.Error:
        return None


def _table() -> Table:
    """``{pid: (ppid, start time)}`` of every live, non-zombie process."""
    if _LINUX:
        pids = [int(name) for name in os.listdir("/proc") if name.isdigit()]
    else:
        import psutil

        pids = psutil.pids()
    out = {}
    for pid in pids:
        info = _stat(pid)
        if info is not None:
            out[pid] = info
    return out


def _same(start: float, other: float) -> bool:
    return abs(start - other) < SAME_START_S


def _live(procs: Mapping[int, float], table: Table) -> Procs:
    """Those of ``procs`` that still run as the same process (not a reused PID)."""
    return {pid: t for pid, t in procs.items() if pid in table and _same(table[pid][1], t)}


def descendants(procs: Mapping[int, float], table: Table) -> Procs:
    """The live ones of ``procs`` and all their live descendants."""
    children: dict[int, list[int]] = {}
    for pid, (ppid, _) in table.items():
        children.setdefault(ppid, []).append(pid)
    out = _live(procs, table)
    todo = list(out)
    while todo:
        for child in children.get(todo.pop(), ()):
            if child not in out:
                out[child] = table[child][1]
                todo.append(child)
    return out


def _signal(procs: Mapping[int, float], sig: int) -> None:
    """Send ``sig`` to each of ``procs`` that is still the process recorded."""
    for pid, start in procs.items():
        info = _stat(pid)
        if info is not None and _same(info[1], start):
            try:
                os.kill(pid, sig)
            except OSError:
                pass  # gone meanwhile


def reap(procs: Mapping[int, float], grace: float = GRACE_S) -> tuple[int, int]:
    """Stop ``procs`` and their descendants: SIGSTOP, SIGTERM + SIGCONT, and after ``grace``
    seconds SIGKILL. Returns (processes signalled, processes that needed SIGKILL)."""
    frozen: Procs = {}
    for _ in range(20):  # stopped processes cannot fork: repeat until no new descendant shows up
        found = descendants({**procs, **frozen}, _table())
        new = {pid: t for pid, t in found.items() if pid not in frozen}
        if not new:
            break
        _signal(new, signal.SIGSTOP)
        frozen.update(new)
    _signal(frozen, signal.SIGTERM)
    _signal(frozen, signal.SIGCONT)
    deadline = time.monotonic() + grace
    left = _live(frozen, _table())
    while left and time.monotonic() < deadline:
        time.sleep(0.1)
        left = _live(left, _table())
    _signal(left, signal.SIGKILL)
    return len(frozen), len(left)


#: What ``python -m agents.studies.ray_reaper`` takes (it is started by :func:`start`, not by hand).
USAGE = "usage: python -m agents.studies.ray_reaper PID:START [PID:START ...]  (started by rover-soil sweep)"


def _parse(args: Sequence[str]) -> Procs:
    """``PID:START`` arguments as ``{pid: start time}``; ``ValueError`` naming a malformed one."""
    procs = {}
    for arg in args:
        pid, _, start = arg.partition(":")
        try:
            procs[int(pid)] = float(start)
        except ValueError:
            raise ValueError(f"expected PID:START, got {arg!r}") from None
    return procs


def _driver_gone(stdin: IO[bytes], timeout: float) -> bool:
    """Wait up to ``timeout`` seconds for end of file on ``stdin`` (the driver never writes)."""
    readable, _, _ = select.select([stdin], [], [], timeout)
    return bool(readable) and os.read(stdin.fileno(), 4096) == b""


def main(argv: Sequence[str] | None = None) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C meant for the driver
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(USAGE, file=sys.stderr if not args else sys.stdout)
        return 0 if args else 2
    try:
        roots = _parse(args)
    except ValueError as exc:
        print(f"{USAGE}\nerror: {exc}", file=sys.stderr)
        return 2
    watched = descendants(roots, _table())
    sys.stdout.buffer.write(READY + b"\n")
    sys.stdout.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())  # closes the pipe: the driver reads one line only
    os.close(devnull)
    print(f"ray_reaper {os.getpid()}: watching {sorted(watched)}", file=sys.stderr, flush=True)
    while not _driver_gone(sys.stdin.buffer, POLL_S):
        try:  # the dead drop out (and so never match a reused PID), the new are added
            watched = descendants(watched, _table())
        except Exception as exc:  # never die before the driver: keep what was recorded
            print(f"ray_reaper: {exc!r}", file=sys.stderr, flush=True)
    signalled, killed = reap(watched)
    print(f"ray_reaper: driver gone; stopped {signalled} processes, {killed} by SIGKILL", file=sys.stderr, flush=True)
    return 0


# --------------------------------------------------------------------------------------
# driver side
# --------------------------------------------------------------------------------------


def children_of_self() -> Procs:
    """This process's live children: call before ``ray.init`` and pass to :func:`start`."""
    me = os.getpid()
    return {pid: start for pid, (ppid, start) in _table().items() if ppid == me}


def start(before: Mapping[int, float], log: Path | None = None) -> subprocess.Popen[bytes] | None:
    """Start the reaper for the children this process has now but not in ``before`` (what
    ``ray.init`` started) and wait for its first look at them. Returns the reaper, or None when
    there is nothing to watch (``ray.init`` connected to a running instance), on Windows, or
    when the reaper did not start (then a warning is printed). ``log``: the reaper's stderr."""
    global _reaper
    if os.name != "posix":
        return None
    roots = {pid: t for pid, t in children_of_self().items() if not (pid in before and _same(before[pid], t))}
    if not roots:
        return None
    err: IO[bytes] | int = subprocess.DEVNULL
    if log is not None:
        try:
            err = log.open("ab")
        except OSError:
            pass
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "agents.studies.ray_reaper", *(f"{pid}:{t!r}" for pid, t in roots.items())],
            # the folder holding this package: `-m agents...` finds this one, whatever the cwd
            cwd=str(paths.PACKAGE.parent),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=err,
            start_new_session=True,
        )
    finally:
        if not isinstance(err, int):
            err.close()
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], READY_TIMEOUT_S)
    line = proc.stdout.readline() if ready else b""
    proc.stdout.close()
    if line.strip() != READY:
        proc.kill()
        proc.wait()
        print(
            "warning: the Ray reaper did not start: Ray processes may outlive a killed driver "
            "(`ray stop --force` ends them)",
            file=sys.stderr,
            flush=True,
        )
        return None
    if _reaper is not None and _reaper.stdin is not None:
        _reaper.stdin.close()  # an earlier instance's reaper: its processes ended with ray.shutdown
    _reaper = proc
    return proc


if __name__ == "__main__":
    sys.exit(main())
