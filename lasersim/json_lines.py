"""JSON Lines logs (one JSON object a line), appended a row at a time, each row whole or not at all.

A long measurement (``docs/superposition_bounds.py``'s programme per lesion, ``docs/resect_measurements.py``'s
episodes) logs each row as it is done, so that an interrupted run keeps the rows it finished.
:func:`append_json_line` writes the log anew beside itself, its old rows and then the new one, and renames it
over the old (:func:`~lasersim.output_folder.staged_file`): the log never holds a partial line, whenever the
run is stopped. :func:`read_json_lines` reads a log back, each line under the rules of
:func:`~lasersim.json_file.parse_json`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from lasersim.errors import ConfigError, DataFormatError
from lasersim.json_file import MAX_BYTES, parse_json
from lasersim.output_folder import staged_file


def _text(path: Path, what: str) -> str:
    """The log's text ('' if it does not exist yet), at most :data:`~lasersim.json_file.MAX_BYTES` bytes."""
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_BYTES + 1)
    except FileNotFoundError:
        return ""
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {path}: {exc.strerror}") from None
    if len(data) > MAX_BYTES:
        raise ConfigError(f"{what} {path} is larger than {MAX_BYTES} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataFormatError(f"{what} {path} is not UTF-8 text (byte {exc.start})") from None


def _appendable(path: Path, what: str) -> str:
    """The log's text, checked to end with a whole line."""
    text = _text(path, what)
    if text and not text.endswith("\n"):
        raise DataFormatError(f"{what} {path} does not end with a whole line; not appending to it")
    return text


def check_log(path: str | os.PathLike, what: str = "log") -> None:
    """Raise now what :func:`append_json_line` would raise for the log ``path`` as it is (before a long run).

    Raises:
        ConfigError: the log cannot be read, is larger than :data:`~lasersim.json_file.MAX_BYTES`, or its
            folder is missing or not writable.
        DataFormatError: the log's last line is not whole.
    """
    path = Path(path)
    _appendable(path, what)
    folder = path.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError(f"cannot write {what} {path}: its folder {folder} is missing or not writable")


def append_json_line(path: str | os.PathLike, row: Mapping[str, Any], what: str = "log") -> None:
    """Append ``row`` to the JSON Lines log ``path`` (created if missing) as one line, whole or not at all.

    Args:
        path: The log.
        row: A JSON object: str keys; numbers, strings, lists, objects, booleans, None (no NaN or infinity).
        what: Names the log in errors.

    Raises:
        ConfigError: the log cannot be read or written, or is larger than
            :data:`~lasersim.json_file.MAX_BYTES`; ``row`` is not JSON (NaN included).
        DataFormatError: the log's last line is not whole (no final newline): a log not written here.
    """
    path = Path(path)
    text = _appendable(path, what)
    try:
        line = json.dumps(dict(row), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"a row of {what} {path} is not JSON: {exc}") from None
    mode = path.stat().st_mode & 0o777 if text else None
    try:
        with staged_file(path, mode=mode) as handle:
            handle.write(text + line + "\n")
    except OSError as exc:
        raise ConfigError(f"cannot write {what} {path}: {exc.strerror}") from None


def read_json_lines(path: str | os.PathLike, what: str = "log", keys: Collection[str] = ()) -> list[dict[str, Any]]:
    """The rows of the JSON Lines log ``path``, each a JSON object holding every name in ``keys``.

    Raises:
        ConfigError: the log cannot be read (missing included), is larger than
            :data:`~lasersim.json_file.MAX_BYTES`, or a line is not valid JSON.
        DataFormatError: the log is empty, a line is not a JSON object or lacks one of ``keys``.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} {path} does not exist")
    rows = []
    for number, line in enumerate(_text(path, what).splitlines(), start=1):
        row = parse_json(line, f"{what} {path} line {number}")
        if not isinstance(row, dict):
            raise DataFormatError(f"{what} {path} line {number} is not a JSON object")
        missing = [key for key in keys if key not in row]
        if missing:
            raise DataFormatError(f"{what} {path} line {number} has no {missing[0]!r}")
        rows.append(row)
    if not rows:
        raise DataFormatError(f"{what} {path} holds no rows")
    return rows


__all__ = ["append_json_line", "check_log", "read_json_lines"]
