"""JSON Lines logs (one JSON object a line), appended a row at a time, each row whole or not at all.

A long measurement (``docs/superposition_bounds.py``'s programme per lesion, ``docs/resect_measurements.py``'s
episodes) logs each row as it is done, so that an interrupted run keeps the rows it finished.
:func:`append_json_line` appends the row's line in one ``write`` to the log opened with ``O_APPEND``,
under an exclusive ``flock`` (runs that share a log keep all their rows, each checking a whole last
line before it writes), and syncs it: a line is on disk whole or (a short write, cut back off) not at
all, whenever the run is stopped. The log is never read whole to append, so its length is not bounded.
:func:`read_json_lines` reads a log back, each line at most :data:`~lasersim.json_file.MAX_BYTES`
bytes and under the rules of :func:`~lasersim.json_file.parse_json`, each field of the schema checked.
"""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from lasersim.errors import ConfigError, DataFormatError
from lasersim.json_file import MAX_BYTES, parse_json
from lasersim.signals import raise_if_interrupted
from lasersim.validation import is_finite_number

KINDS = {
    "number": ("a finite number", lambda value: not isinstance(value, bool) and is_finite_number(value)),
    "string": ("a string", lambda value: isinstance(value, str)),
    "bool": ("true or false", lambda value: isinstance(value, bool)),
    "any": ("present", lambda value: True),
}
"""The field kinds of a :func:`read_json_lines` schema: name -> (what it must be, its test on the parsed value)."""


def _check_whole(fd: int, path: Path, what: str) -> int:
    """The size of the open log ``fd``, checked to end with a whole line (an empty log does)."""
    size = os.fstat(fd).st_size
    if size and os.pread(fd, 1, size - 1) != b"\n":
        raise DataFormatError(f"{what} {path} does not end with a whole line; not appending to it")
    return size


def check_log(path: str | os.PathLike, what: str = "log") -> None:
    """Raise now what :func:`append_json_line` would raise for the log ``path`` as it is (before a long run).

    Raises:
        ConfigError: the log cannot be opened to append, or its folder is missing or not writable.
        DataFormatError: the log's last line is not whole.
    """
    path = Path(path)
    folder = path.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError(f"cannot write {what} {path}: its folder {folder} is missing or not writable")
    if path.exists():
        try:
            fd = os.open(path, os.O_RDWR | os.O_APPEND)
        except OSError as exc:
            raise ConfigError(f"cannot write {what} {path}: {exc.strerror}") from None
        try:
            _check_whole(fd, path, what)
        finally:
            os.close(fd)


def append_json_line(path: str | os.PathLike, row: Mapping[str, Any], what: str = "log") -> None:
    """Append ``row`` to the JSON Lines log ``path`` (created if missing) as one line, whole or not at all.

    Args:
        path: The log (a new one gets an ordinary file's permissions; an existing one keeps its own).
        row: A JSON object: str keys; numbers, strings, lists, objects, booleans, None (no NaN or infinity).
        what: Names the log in errors.

    Raises:
        ConfigError: the log cannot be opened or written (the log as it was); ``row`` is not JSON
            (NaN included).
        DataFormatError: the log's last line is not whole (no final newline): a log not written here.
    """
    path = Path(path)
    try:
        data = (json.dumps(dict(row), allow_nan=False) + "\n").encode("utf-8")
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"a row of {what} {path} is not JSON: {exc}") from None
    try:
        fd = os.open(path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o666)
    except OSError as exc:
        raise ConfigError(f"cannot write {what} {path}: {exc.strerror}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # runs sharing the log: one checks and writes at a time
        size = _check_whole(fd, path, what)
        raise_if_interrupted()  # a signal whose exception was lost: append nothing
        try:
            written = os.write(fd, data)
            if written != len(data):  # a short write (a full disk): cut the partial line back off
                os.ftruncate(fd, size)
                raise ConfigError(f"cannot write {what} {path}: only {written} of {len(data)} bytes written")
            os.fsync(fd)
        except OSError as exc:
            raise ConfigError(f"cannot write {what} {path}: {exc.strerror}") from None
    finally:
        os.close(fd)


def read_json_lines(path: str | os.PathLike, what: str = "log",
                    schema: Mapping[str, str] | None = None) -> list[dict[str, Any]]:
    """The rows of the JSON Lines log ``path``, each a JSON object whose fields follow ``schema``.

    Args:
        path: The log.
        what: Names the log in errors.
        schema: Field name -> kind (a key of :data:`KINDS`): every row must hold each field, of its kind.

    Raises:
        ConfigError: the log cannot be read (missing included), a line is longer than
            :data:`~lasersim.json_file.MAX_BYTES` or not valid JSON.
        DataFormatError: the log is empty, a line is not UTF-8 or not a JSON object, or a field is
            missing or not of its kind.
    """
    path = Path(path)
    schema = {} if schema is None else dict(schema)
    unknown = [kind for kind in schema.values() if kind not in KINDS]
    if unknown:
        raise ValueError(f"unknown field kind {unknown[0]!r} (one of {', '.join(KINDS)})")
    if not path.is_file():
        raise ConfigError(f"{what} {path} does not exist")
    rows = []
    try:
        with open(path, "rb") as handle:
            for number, data in enumerate(iter(lambda: handle.readline(MAX_BYTES + 1), b""), start=1):
                source = f"{what} {path} line {number}"
                if len(data) > MAX_BYTES:
                    raise ConfigError(f"{source} is longer than {MAX_BYTES} bytes")
                try:
                    row = parse_json(data.decode("utf-8"), source)
                except UnicodeDecodeError as exc:
                    raise DataFormatError(f"{source} is not UTF-8 text (byte {exc.start})") from None
                if not isinstance(row, dict):
                    raise DataFormatError(f"{source} is not a JSON object")
                for key, kind in schema.items():
                    wanted, test = KINDS[kind]
                    if key not in row:
                        raise DataFormatError(f"{source} has no {key!r}")
                    if not test(row[key]):
                        raise DataFormatError(f"{source}: {key!r} must be {wanted}, got {row[key]!r:.40}")
                rows.append(row)
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {path}: {exc.strerror}") from None
    if not rows:
        raise DataFormatError(f"{what} {path} holds no rows")
    return rows


__all__ = ["KINDS", "append_json_line", "check_log", "read_json_lines"]
