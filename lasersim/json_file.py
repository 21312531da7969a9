"""One reader for every JSON configuration file: bounded, strict, and every failure a :class:`ConfigError`.

:func:`load_json` reads a file of at most :data:`MAX_BYTES` bytes, decodes it as UTF-8 and
parses it with Python's ``json`` module, refusing what that module would accept or fail on
with another exception:

* text that is not UTF-8 (``UnicodeDecodeError``);
* nesting deeper than :data:`MAX_DEPTH` arrays or objects (``RecursionError`` at ~100000);
* integers longer than :data:`MAX_INT_DIGITS` digits (Python's 4300-digit ``ValueError``, and
  sizes far beyond any memory), numbers that overflow to infinity (``1e400``), and the
  non-standard literals ``NaN``, ``Infinity`` and ``-Infinity``.
"""

from __future__ import annotations

import json
import os
from typing import Any

from lasersim.errors import ConfigError

MAX_BYTES = 1 << 20
"""Largest configuration file read, bytes (1 MiB)."""

MAX_DEPTH = 32
"""Deepest nesting of JSON arrays and objects accepted."""

MAX_INT_DIGITS = 18
"""Longest JSON integer accepted, digits (every integer below 10^18)."""


def _parse_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise ConfigError(f"an integer with {digits} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def _parse_float(text: str) -> float:
    value = float(text)
    if value in (float("inf"), float("-inf")):
        raise ConfigError(f"the number {text[:40]} overflows a float")
    return value


def _parse_constant(text: str) -> float:
    raise ConfigError(f"{text} is not a JSON number")


def _depth(value: Any) -> int:
    """Nesting depth of arrays and objects (iterative: never recurses)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, level = stack.pop()
        children = item.values() if isinstance(item, dict) else item if isinstance(item, list) else None
        if children is not None:
            deepest = max(deepest, level)
            stack.extend((child, level + 1) for child in children)
    return deepest


def parse_json(text: str, source: str) -> Any:
    """Parse JSON ``text`` (named ``source`` in errors) under the rules of the module docstring.

    Raises:
        ConfigError: invalid JSON, too deep, an oversized integer, an overflowing number or NaN.
    """
    try:
        value = json.loads(text, parse_int=_parse_int, parse_float=_parse_float, parse_constant=_parse_constant)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{source} is nested deeper than {MAX_DEPTH} levels") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{source} is not valid JSON: {exc}") from None
    if _depth(value) > MAX_DEPTH:
        raise ConfigError(f"{source} is nested deeper than {MAX_DEPTH} levels")
    return value


def load_json(path: str | os.PathLike, what: str = "config") -> Any:
    """Read and parse the JSON file ``path``; ``what`` names it in errors (``"episode config"``).

    Raises:
        ConfigError: the file cannot be read, is larger than :data:`MAX_BYTES`, is not UTF-8,
            or breaks a rule of :func:`parse_json`.
    """
    source = f"{what} {path}"
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read {source}: {exc.strerror}") from None
    if len(data) > MAX_BYTES:
        raise ConfigError(f"{source} is larger than {MAX_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{source} is not UTF-8 text (byte {exc.start})") from None
    return parse_json(text, source)
