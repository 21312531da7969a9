"""The one registry of policies: a name (or ``module.path:ClassName``) to a :class:`~lasersim.policy.Policy`.

:func:`make_policy` is what ``lasersim episode``, ``lasersim evaluate``, the envs and the
Python API call. A spec is

- a registered name: ``perpendicular``, ``random``, ``raster_perpendicular``, ``planner``, ``resect``,
  ``resect_open``, ``raster_planner``, or one added with
  :func:`register_policy`;
- a registered name with an argument, ``NAME:ARG``, passed to the factory (``ppo:PATH``: a model of
  ``lasersim train ppo``, on the env it was trained on);
- ``module.path:ClassName``: a class imported from a module on ``sys.path`` (the
  working directory is searched too), constructed without arguments;
- a policy object (anything with ``act(view)`` and ``reset(seed)``), returned as is.

The built-in entries name their class as ``"module:Class"`` and are imported when asked
for, so that this core module never imports the planners' or the envs' layers (the same
lazy upward reference as :mod:`lasersim.cli`).
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from typing import Any

from lasersim.errors import ConfigError
from lasersim.policy import Policy

_REGISTRY: dict[str, str | Callable[..., Any]] = {
    "perpendicular": "lasersim.perpendicular_policy:PerpendicularPolicy",
    "random": "lasersim.random_policy:RandomPolicy",
    "raster_perpendicular": "lasersim.raster_policy:RasterPerpendicularPolicy",
    "planner": "lasersim.planners.planner_policy:PlannerPolicy",
    "resect": "lasersim.planners.resect_policy:ResectPolicy",
    "resect_open": "lasersim.planners.resect_policy:ResectOpenPolicy",
    "raster_planner": "lasersim.planners.raster_planner:RasterPlannerPolicy",
    "ppo": "lasersim.envs.policies:PPOPolicy",
}


def register_policy(name: str, factory: str | Callable[..., Any]) -> None:
    """Register ``factory`` (a class or callable, or its ``"module:attribute"``) under ``name``.

    Raises:
        ConfigError: ``name`` is empty, holds ``:`` or is taken.
    """
    if not isinstance(name, str) or not name or ":" in name:
        raise ConfigError(f"a policy name must be a non-empty string without ':', got {name!r}")
    if name in _REGISTRY:
        raise ConfigError(f"policy {name!r} is already registered")
    _REGISTRY[name] = factory


def policy_names() -> tuple[str, ...]:
    """The registered policy names, sorted."""
    return tuple(sorted(_REGISTRY))


def _import(target: str) -> Any:
    """The attribute named by ``"module.path:Name"``, the working directory on the search path."""
    module_name, _, attribute = target.partition(":")
    if not module_name or not attribute.isidentifier():
        raise ConfigError(f"a policy class is given as module.path:ClassName, got {target!r}")
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.append(os.getcwd())
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"cannot import policy module {module_name!r}: {exc}") from exc
    try:
        return getattr(module, attribute)
    except AttributeError as exc:
        raise ConfigError(f"policy module {module_name!r} has no {attribute!r}") from exc


def _check(policy: Any, spec: str) -> Policy:
    if not (callable(getattr(policy, "act", None)) and callable(getattr(policy, "reset", None))):
        raise ConfigError(f"policy {spec!r} is not a policy: it needs act(view) and reset(seed) methods")
    if not isinstance(getattr(policy, "name", None), str):
        try:
            policy.name = spec
        except AttributeError as exc:
            raise ConfigError(f"policy {spec!r} has no str name and takes none") from exc
    return policy


def make_policy(spec: str | Policy) -> Policy:
    """Return the policy ``spec`` names (see the module docstring), or ``spec`` itself if it is a policy.

    Raises:
        ConfigError: an unknown name, a module or class that cannot be imported, a factory
            that rejects its argument, or an object without ``act`` and ``reset``.
    """
    if not isinstance(spec, str):
        return _check(spec, type(spec).__name__)
    name, colon, argument = spec.partition(":")
    if name in _REGISTRY:
        factory = _REGISTRY[name]
        if isinstance(factory, str):
            factory = _import(factory)
        try:
            policy = factory(argument) if colon else factory()
        except TypeError as exc:
            form = f"{name}:ARG" if not colon else name
            raise ConfigError(f"policy {spec!r}: {exc} (try {form})") from exc
        return _check(policy, spec)
    if colon:
        factory = _import(spec)
        try:
            policy = factory()
        except TypeError as exc:
            raise ConfigError(f"policy {spec!r} must be constructible without arguments: {exc}") from exc
        return _check(policy, spec)
    raise ConfigError(f"unknown policy {spec!r}; known: {', '.join(policy_names())}, or module.path:ClassName")
