"""Registry of crater profiles (:class:`~lasersim.beam_profile.BeamProfile` subclasses), keyed by name.

The parameter table ``assets/lasers.csv`` and the fit command name a profile by its key:
``gaussian`` (the paper's), ``super_gaussian`` and ``radial``. A user's own profile is one
file: a subclass of :class:`BeamProfile`, named either after :func:`register_profile` or as
``"module.path:ClassName"`` (the module importable from the working directory or PYTHONPATH).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping

from lasersim.beam import GaussianBeam
from lasersim.beam_profile import BeamProfile
from lasersim.errors import ParameterError
from lasersim.radial_beam import RadialBeam
from lasersim.super_gaussian import SuperGaussianBeam

PROFILES: dict[str, type[BeamProfile]] = {
    "gaussian": GaussianBeam,
    "super_gaussian": SuperGaussianBeam,
    "radial": RadialBeam,
}
"""The built-in profiles and those added by :func:`register_profile`."""


def register_profile(name: str, profile: type[BeamProfile]) -> None:
    """Add ``profile`` to :data:`PROFILES` under ``name`` (a taken name is a ParameterError)."""
    if not (isinstance(profile, type) and issubclass(profile, BeamProfile)):
        raise ParameterError(f"profile {name!r} must be a BeamProfile subclass, got {profile!r}")
    if name in PROFILES:
        raise ParameterError(f"profile name {name!r} is taken by {PROFILES[name].__name__}")
    PROFILES[name] = profile


def profile_class(name: str) -> type[BeamProfile]:
    """Return the profile class named ``name``: a key of :data:`PROFILES` or ``"module:ClassName"``."""
    if name in PROFILES:
        return PROFILES[name]
    if not isinstance(name, str) or ":" not in name:
        raise ParameterError(f"unknown beam profile {name!r}; known: {', '.join(sorted(PROFILES))} or module:ClassName")
    module, _, attribute = name.partition(":")
    try:
        profile = getattr(importlib.import_module(module), attribute)
    except (ImportError, AttributeError) as exc:
        raise ParameterError(f"cannot load beam profile {name!r}: {exc}") from None
    if not (isinstance(profile, type) and issubclass(profile, BeamProfile)):
        raise ParameterError(f"beam profile {name!r} is not a BeamProfile subclass")
    return profile


def profile_name(profile: BeamProfile) -> str:
    """Return the registry key of ``profile``'s class, or ``"module:ClassName"`` for an unregistered one."""
    for name, cls in PROFILES.items():
        if type(profile) is cls:
            return name
    return f"{type(profile).__module__}:{type(profile).__qualname__}"


def make_profile(name: str, parameters_mm: dict) -> BeamProfile:
    """Return the profile ``name`` built from its parameters in mm (:meth:`BeamProfile.parameters_mm`'s keys)."""
    return profile_class(name).from_parameters_mm(parameters_mm)


def profile_from_spec(spec: Mapping) -> BeamProfile:
    """Return the profile a spec ``{"kind": name, **its parameters in mm}`` describes (as in an episode config).

    Raises:
        ParameterError: not a mapping with a string ``kind``, an unknown kind or bad parameters.
    """
    if not isinstance(spec, Mapping) or not isinstance(spec.get("kind"), str):
        raise ParameterError(f"a profile spec is {{'kind': profile name, **parameters in mm}}, got {spec!r}")
    return make_profile(spec["kind"], {key: value for key, value in spec.items() if key != "kind"})
