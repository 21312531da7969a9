"""Arms by name: the built-in :class:`RobotSpec` s and the ones a user registers."""

from __future__ import annotations

from lasersim.envs.robots.panda import PANDA
from lasersim.envs.robots.spec import RobotSpec
from lasersim.envs.robots.ur5 import UR5
from lasersim.errors import ConfigError

_ROBOTS: dict[str, RobotSpec] = {spec.name: spec for spec in (UR5, PANDA)}


def register_robot(spec: RobotSpec, *, replace: bool = False) -> RobotSpec:
    """Make ``spec`` selectable as ``"robot": spec.name`` in scene and episode configs.

    Args:
        spec: The arm.
        replace: Allow replacing an arm already registered under that name.

    Returns:
        ``spec``.

    Raises:
        ConfigError: ``spec`` is not a :class:`RobotSpec`, or its name is taken and not ``replace``.
    """
    if not isinstance(spec, RobotSpec):
        raise ConfigError(f"robot: register a RobotSpec, got {type(spec).__name__}")
    if spec.name in _ROBOTS and not replace:
        raise ConfigError(f"robot: {spec.name!r} is already registered (pass replace=True to replace it)")
    _ROBOTS[spec.name] = spec
    return spec


def robot_spec(name: str) -> RobotSpec:
    """The arm registered as ``name``.

    Raises:
        ConfigError: No arm of that name (the message names the config key ``robot``).
    """
    try:
        return _ROBOTS[name]
    except (KeyError, TypeError):
        raise ConfigError(f"robot: unknown robot {name!r}; known: {', '.join(robot_names())}") from None


def robot_names() -> list[str]:
    """Names of the registered arms, sorted."""
    return sorted(_ROBOTS)
