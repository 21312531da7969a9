"""An arm as data: :class:`RobotSpec`, what the work cell and the beam IK need to know of it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lasersim.errors import ConfigError


@dataclass(frozen=True)
class RobotSpec:
    """A serial arm read from a URDF, the laser tool replacing its end effector.

    The work cell (:func:`lasersim.envs.build_scene`) mounts link ``base`` on the table at
    ``mount`` (or ``SceneConfig.robot_base`` when given), attaches the laser tool to ``flange`` (the tool's +z along
    the flange's +z), drives every joint of ``joints`` by a critically damped position
    servo and solves the home pose from ``seed``; the beam IK
    (:class:`lasersim.planners.BeamIK`) keeps the geoms of ``collision_links`` and of the
    tool clear of the tissue block and the table, and its posture task pulls towards the
    home pose (for an arm with more than six joints it fixes the null space).

    Attributes:
        name: Registry key, the ``"robot"`` of scene and episode configs.
        urdf: The URDF: a path inside the installed distribution ``package`` (the end of
            the path is matched against the distribution's file list), or a file path when
            ``package`` is None. Its ``package://NAME/...`` mesh URIs are resolved against
            the nearest ancestor folder named ``NAME`` (or holding a folder ``NAME``); only
            the collision meshes (STL or OBJ) are loaded, visuals are dropped.
        base: Root link of the arm (mounted on the table).
        flange: Link the laser tool is attached to.
        joints: The actuated joints, base to flange (also the actuator names).
        seed: Joint angles the home pose is solved from, rad, one per joint: a posture
            with the flange pointing down near the tissue, on the branch the arm should keep.
        armature: Reflected rotor inertia per joint, kg m^2 (stabilises the stiff servos).
        collision_links: Links whose collision geoms the IK keeps clear of the tissue block
            and the table (the links near the base, which never come close, may be left out).
        drop_links: Links removed with their subtrees (e.g. a gripper the laser replaces).
        mount: World (x, y) of the base on the table, m, where the default tissue block
            (centre (0.45, 0.10) m) is in comfortable reach.
        package: Distribution shipping ``urdf``, or None for a file path.
    """

    name: str
    urdf: str
    base: str
    flange: str
    joints: tuple[str, ...]
    seed: tuple[float, ...]
    armature: tuple[float, ...]
    collision_links: tuple[str, ...]
    drop_links: tuple[str, ...] = ()
    mount: tuple[float, float] = (0.0, 0.0)
    package: str | None = "example-robot-data"

    def __post_init__(self) -> None:
        for key in ("name", "urdf", "base", "flange"):
            if not isinstance(getattr(self, key), str) or not getattr(self, key):
                raise ConfigError(f"robot {key} must be a non-empty string, got {getattr(self, key)!r}")
        for key in ("joints", "collision_links", "drop_links"):
            names = getattr(self, key)
            if not isinstance(names, (list, tuple)) or not all(isinstance(name, str) and name for name in names):
                raise ConfigError(f"robot {key} must be a sequence of link or joint names, got {names!r}")
            object.__setattr__(self, key, tuple(names))
        if not self.joints or len(set(self.joints)) != len(self.joints):
            raise ConfigError(f"robot joints must be distinct names, at least one, got {self.joints!r}")
        per_joint = (len(self.joints), "one per joint")
        for key, (size, what) in (("seed", per_joint), ("armature", per_joint), ("mount", (2, "x and y"))):
            value = getattr(self, key)
            try:
                values = np.asarray(value, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"robot {key} must be numbers, got {value!r}") from exc
            if values.shape != (size,) or not np.isfinite(values).all():
                raise ConfigError(f"robot {key} must hold {size} finite numbers ({what}), got {value!r}")
            object.__setattr__(self, key, tuple(float(v) for v in values))
        if min(self.armature) < 0:
            raise ConfigError(f"robot armature must be >= 0 kg m^2, got {self.armature}")
        if self.package is not None and (not isinstance(self.package, str) or not self.package):
            raise ConfigError(f"robot package must be a distribution name or None, got {self.package!r}")
