"""Names of a package (PEP 562 module ``__getattr__``) and modules imported on first use: imports stay light."""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_getattr(namespace: dict[str, Any], targets: Mapping[str, str]) -> Callable[[str], Any]:
    """Return a module ``__getattr__`` that imports ``targets[name]`` (a module path) when ``name`` is first read.

    The value is cached in ``namespace`` (the package's ``globals()``), so the hook runs once per name.
    """

    def __getattr__(name: str) -> Any:
        if name not in targets:
            raise AttributeError(f"module {namespace['__name__']!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(targets[name]), name)
        namespace[name] = value
        return value

    return __getattr__


@functools.cache
def lazy_module(path: str):
    """The module ``path`` (e.g. ``"lasersim.field_kernel"``), imported on the first call; later calls are a cache hit.

    For the compiled kernels, whose import loads numba: callers that run per pulse keep it off ``import lasersim``.
    """
    return importlib.import_module(path)
