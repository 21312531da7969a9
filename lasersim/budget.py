"""The memory budget: every size a user controls is checked against it before anything is allocated.

A config key or argument that sets an array's size (a grid pitch, a lattice size, a shape) is
turned into the element count and bytes of the largest array it implies, and compared with
:data:`ARRAY_BUDGET_BYTES` *before* the array exists; :func:`check_budget` raises a
:class:`~lasersim.errors.ConfigError` naming the key, its value, the implied size and the limit.
Counts are computed in floating point, so a pitch of 1e-300 gives a finite refusal, not an
overflow. The limit leaves room for the few arrays of that size a computation forms at once
on a machine of a few GB.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from lasersim.errors import ConfigError

ARRAY_BUDGET_BYTES = 256 * 2**20
"""Largest array a user-controlled size may imply, bytes (256 MiB)."""


def implied_count(counts: Iterable[float]) -> float:
    """Product of per-axis element counts, as a float (inf when any is not finite)."""
    total = 1.0
    for count in counts:
        count = float(count)
        if not math.isfinite(count):
            return math.inf
        total *= max(count, 0.0)
    return total


def check_budget(key: str, value, counts: Iterable[float], item_bytes: int = 8) -> int:
    """Raise unless an array of ``prod(counts)`` elements of ``item_bytes`` fits :data:`ARRAY_BUDGET_BYTES`.

    Args:
        key: The config key or argument that sets the size (named in the error).
        value: Its value (shown in the error).
        counts: Element counts along each axis of the implied array (floats allowed).
        item_bytes: Bytes per element (8 for float64, 24 for a 3-vector of them, ...).

    Returns:
        The element count, as an int.

    Raises:
        ConfigError: the array would exceed the budget.
    """
    count = implied_count(counts)
    size = count * item_bytes
    if not size <= ARRAY_BUDGET_BYTES:
        raise ConfigError(
            f"{key} = {value!r} implies an array of {count:.3g} elements ({size / 2**20:.3g} MiB), over the "
            f"limit of {ARRAY_BUDGET_BYTES // 2**20} MiB per array (lasersim.budget.ARRAY_BUDGET_BYTES)"
        )
    return int(count)
