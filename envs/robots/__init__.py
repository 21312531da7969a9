"""lasersim.envs.robots: arms as data (:class:`RobotSpec`), registered by name, loaded into the work cell.

Built in: ``"ur5"`` (:data:`UR5`, the default) and ``"panda"`` (:data:`PANDA`). A new arm is
one :class:`RobotSpec` passed to :func:`register_robot`; ``"robot": name`` in a scene or
episode config then selects it.
"""

from lasersim.envs.robots.loading import collision_geoms, load_robot, mount_robot, tune_servos, urdf_path
from lasersim.envs.robots.panda import PANDA
from lasersim.envs.robots.registry import register_robot, robot_names, robot_spec
from lasersim.envs.robots.spec import RobotSpec
from lasersim.envs.robots.ur5 import UR5

__all__ = [
    "PANDA",
    "UR5",
    "RobotSpec",
    "collision_geoms",
    "load_robot",
    "mount_robot",
    "register_robot",
    "robot_names",
    "robot_spec",
    "tune_servos",
    "urdf_path",
]
