"""Writing files atomically (a reader never sees half a file) and checking them by SHA-256."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

#: The checksum file of a run folder, and the files it covers.
CHECKSUMS = "checksums.json"
CHECKSUMMED = ("model.zip", "vecnormalize.npz", "config.yml")


class UnsafeFileError(ValueError):
    """A file would need unpickling (running code from it) or failed its checksum."""


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_save(path: str | Path, save: Callable[[Path], object]) -> Path:
    """Run ``save(tmp_path)`` (a library's own writer) on a temporary file, then rename it to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        save(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def write_checksums(run: str | Path, names: Iterable[str] = CHECKSUMMED) -> Path:
    """Write ``checksums.json``: SHA-256 of each of ``names`` present in ``run``."""
    run = Path(run)
    sums = {name: _sha256(run / name) for name in names if (run / name).is_file()}
    return atomic_write_text(run / CHECKSUMS, json.dumps(sums, indent=2, sort_keys=True) + "\n")


def verify_checksums(run: str | Path, required: bool = False) -> bool:
    """Check ``checksums.json`` of ``run``; returns False when there is none (an error if ``required``).

    Raises:
        UnsafeFileError: a listed file is missing or its SHA-256 differs.
    """
    run = Path(run)
    path = run / CHECKSUMS
    if not path.is_file():
        if required:
            raise UnsafeFileError(f"{path}: missing; the shipped policies carry SHA-256 checksums")
        return False
    try:
        sums = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise UnsafeFileError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(sums, dict):
        raise UnsafeFileError(f"{path}: expected a mapping of file name to SHA-256")
    for name, expected in sums.items():
        file = run / str(name)
        if not file.is_file():
            raise UnsafeFileError(f"{file}: listed in {CHECKSUMS} but missing")
        got = _sha256(file)
        if got != expected:
            raise UnsafeFileError(f"{file}: SHA-256 {got} differs from {expected} in {CHECKSUMS}; the file was changed")
    return True
