"""Reading files a user hands you: bounded, never executing, never hanging.

Every file the project reads from outside (soil files, training and project configs, a run's
``config.yml``, label files, plate-test CSVs) goes through these readers:

- only **regular files** are opened (a FIFO, a device or a folder is refused before it is
  opened, and the file is opened non-blocking, so a FIFO swapped in afterwards cannot block);
- the **size** is capped before reading (:data:`MAX_FILE_BYTES` unless told otherwise);
- text must be **UTF-8**;
- **YAML** is read with a safe loader that also refuses aliases and anchors (an alias bomb of a
  few hundred bytes expands to gigabytes), duplicate keys (YAML keeps the last one silently) and
  nesting deeper than :data:`MAX_DEPTH`;
- **JSON** refuses duplicate keys and nesting deeper than :data:`MAX_DEPTH` (checked on the text,
  before the parser recurses);
- every message names the file and stays short: echoed values are cut by :func:`short`.

Errors are :class:`FileFormatError`, a ``ValueError``, so the command lines report them in one
line with exit code 2.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

#: Largest file read [bytes]: configs, soil and label files are kilobytes; 64 MiB is generous.
MAX_FILE_BYTES = 64 * 2**20
#: Deepest nesting of lists and mappings in a YAML or JSON file (configs nest 4 or 5 deep).
MAX_DEPTH = 32
#: Longest echo of a value in an error message [characters].
MAX_ECHO = 120


class FileFormatError(ValueError):
    """A file that cannot or must not be read: not regular, too large, not UTF-8, malformed."""


def short(value: object, limit: int = MAX_ECHO) -> str:
    """``repr(value)`` cut to ``limit`` characters (for echoing untrusted values in messages)."""
    text = repr(value) if not isinstance(value, str) else repr(value[: limit + 1])
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _stat_regular(path: Path, what: str, max_bytes: int) -> os.stat_result:
    """``os.stat`` of a regular file of at most ``max_bytes``, else :class:`FileFormatError`."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise FileFormatError(f"{what} {str(path)!r} does not exist") from None
    except OSError as exc:
        raise FileFormatError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file (a FIFO, socket or device)"
        raise FileFormatError(f"{what} {str(path)!r} is {kind}")
    if info.st_size > max_bytes:
        raise FileFormatError(f"{what} {str(path)!r} is {info.st_size:,} bytes; at most {max_bytes:,} are read")
    return info


def read_bytes(path: str | os.PathLike[str], what: str = "file", max_bytes: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``.

    Raises:
        FileFormatError: missing, not a regular file, too large or unreadable; ``what`` and the path named.
    """
    path = Path(path)
    _stat_regular(path, what, max_bytes)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise FileFormatError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):  # swapped between the stat and the open
            raise FileFormatError(f"{what} {str(path)!r} is not a regular file")
        data = fh.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise FileFormatError(f"{what} {str(path)!r} has more than {max_bytes:,} bytes; at most that many are read")
    return data


def read_text(path: str | os.PathLike[str], what: str = "file", max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` (see :func:`read_bytes`)."""
    data = read_bytes(path, what, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileFormatError(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None


def check_zip(
    path: str | os.PathLike[str], what: str = "file", max_bytes: int = MAX_FILE_BYTES, max_entry_bytes: int = 2**30
) -> list[str]:
    """The entry names of a zip archive (``.zip``, ``.npz``) whose size and inflated sizes are bounded.

    The file must be a regular file of at most ``max_bytes``; each entry, as declared in the
    archive's directory (``ZipInfo.file_size``), at most ``max_entry_bytes`` when inflated, so a
    zip bomb is refused before anything is decompressed. (A reader that inflates an entry must
    still stop at the declared size; ``zipfile`` does, raising on a mismatch.)

    Raises:
        FileFormatError: naming ``what``, the path and the entry.
    """
    import zipfile

    path = Path(path)
    _stat_regular(path, what, max_bytes)
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise FileFormatError(f"{what} {str(path)!r} is not a valid zip archive ({exc})") from None
    for info in infos:
        if info.file_size > max_entry_bytes:
            raise FileFormatError(
                f"{what} {str(path)!r}: entry {short(info.filename)} inflates to {info.file_size:,} bytes; "
                f"at most {max_entry_bytes:,} are read"
            )
    return [info.filename for info in infos]


def json_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in a JSON text (strings skipped), in one linear scan."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _unique_pairs(where: str):  # type: ignore[no-untyped-def]
    def hook(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in pairs:
            if key in out:
                raise FileFormatError(f"{where}: duplicate key {short(key)}")
            out[key] = value
        return out

    return hook


def parse_json(text: str, where: str, max_depth: int = MAX_DEPTH) -> Any:
    """JSON ``text`` with no duplicate keys and at most ``max_depth`` levels of nesting.

    Raises:
        FileFormatError: naming ``where`` (the file).
    """
    depth = json_depth(text)
    if depth > max_depth:
        raise FileFormatError(f"{where}: nested {depth} levels deep; at most {max_depth} are read")
    try:
        return json.loads(text, object_pairs_hook=_unique_pairs(where))
    except json.JSONDecodeError as exc:
        raise FileFormatError(f"{where}: not valid JSON: {exc}") from None


def load_json(path: str | os.PathLike[str], what: str = "file", max_bytes: int = MAX_FILE_BYTES) -> Any:
    """A JSON file read with :func:`read_text` and :func:`parse_json`."""
    return parse_json(read_text(path, what, max_bytes), f"{what} {str(Path(path))!r}")


def parse_yaml(text: str, where: str, max_depth: int = MAX_DEPTH) -> Any:
    """YAML ``text`` read safely: plain values only, no aliases or anchors, no duplicate keys, bounded depth.

    Needs PyYAML. Tags such as ``!!python/object`` are refused (as by ``yaml.safe_load``).

    Raises:
        FileFormatError: naming ``where`` (the file) and the line.
    """
    import yaml

    class Loader(yaml.SafeLoader):
        def compose_node(self, parent: Any, index: Any) -> Any:
            if self.check_event(yaml.AliasEvent):
                mark = self.peek_event().start_mark
                raise FileFormatError(f"{where}: line {mark.line + 1}: YAML aliases (*name) are not accepted")
            event = self.peek_event()
            anchor = getattr(event, "anchor", None)
            if anchor is not None:
                raise FileFormatError(
                    f"{where}: line {event.start_mark.line + 1}: YAML anchors (&name) are not accepted"
                )
            self._depth = getattr(self, "_depth", 0) + 1
            try:
                if self._depth > max_depth:
                    raise FileFormatError(
                        f"{where}: line {event.start_mark.line + 1}: nested deeper than {max_depth} levels"
                    )
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

        def construct_mapping(self, node: Any, deep: bool = False) -> Any:
            seen: set[Any] = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: the base class reports it
                    break
                if duplicate:
                    raise FileFormatError(f"{where}: line {key_node.start_mark.line + 1}: duplicate key {short(key)}")
            return super().construct_mapping(node, deep=deep)

    try:
        return yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        text_of = str(exc)
        raise FileFormatError(f"{where}: not valid YAML: {text_of[:400]}") from None
    except RecursionError:
        raise FileFormatError(f"{where}: nested too deep") from None


def load_yaml(path: str | os.PathLike[str], what: str = "file", max_bytes: int = MAX_FILE_BYTES) -> Any:
    """A YAML file read with :func:`read_text` and :func:`parse_yaml`."""
    return parse_yaml(read_text(path, what, max_bytes), f"{what} {str(Path(path))!r}")


def dump_yaml(doc: Any) -> str:
    """``doc`` as YAML that :func:`parse_yaml` reads back: plain values, never an anchor or alias.

    ``yaml.safe_dump`` writes ``&id001``/``*id001`` for an object referenced twice, which the
    readers here refuse; this dumper writes every occurrence out.
    """
    import yaml

    class Dumper(yaml.SafeDumper):
        def ignore_aliases(self, data: Any) -> bool:
            return True

    return yaml.dump(doc, Dumper=Dumper, sort_keys=False)
