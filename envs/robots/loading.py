r"""Loading a :class:`RobotSpec` into a work cell: URDF to :class:`mujoco.MjSpec`, mount, servos.

* :func:`load_robot`: the URDF with its visuals dropped (MuJoCo cannot read the ``.dae``
  files example-robot-data ships) and its collision meshes as absolute paths; static
  links are kept as bodies (the flange is usually one), ``drop_links`` removed, every
  geom named (mink's collision pairs are by name).
* :func:`mount_robot`: the arm attached to the work cell at a point, the laser tool on
  its flange, ``gravcomp=1`` on every body it moves and one position actuator per joint.
* :func:`tune_servos`: critically damped servo gains at a configuration, after compiling.
"""

from __future__ import annotations

import importlib.metadata
import os
import re
from pathlib import Path

import mujoco
import numpy as np

from lasersim.envs.arm import arm_addresses, set_kinematic
from lasersim.envs.robots.spec import RobotSpec
from lasersim.errors import ConfigError

SERVO_FREQUENCY = 100.0
"""Natural frequency of every joint's position servo at the home pose, rad/s (see :func:`tune_servos`)."""

_PREFIX = "attached/"
_MESH_URI = re.compile(r'(<mesh\b[^>]*?\bfilename=")([^"]+)(")')


def urdf_path(spec: RobotSpec) -> Path:
    """Path of the arm's URDF (inside the installed ``spec.package``, or ``spec.urdf`` itself).

    Raises:
        ConfigError: The package or the file is missing.
    """
    if spec.package is None:
        path = Path(spec.urdf)
        if not path.is_file():
            raise ConfigError(f"robot {spec.name!r}: no URDF file {path}")
        return path
    try:
        distribution = importlib.metadata.distribution(spec.package)
    except importlib.metadata.PackageNotFoundError as exc:
        raise ConfigError(f"robot {spec.name!r} needs the package {spec.package!r} (pip install it)") from exc
    for file in distribution.files or ():
        if f"/{file}".endswith(f"/{spec.urdf}"):
            path = Path(distribution.locate_file(file))
            if path.is_file():
                return path
    raise ConfigError(f"robot {spec.name!r}: {spec.package} {distribution.version} has no {spec.urdf}")


def _mesh_path(uri: str, urdf: Path) -> Path:
    """A URDF mesh URI as a file: ``package://NAME/rest`` under the ancestor folder ``NAME``."""
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://") :].partition("/")
        for folder in urdf.parents:
            if folder.name == package:
                return folder / rest
            if (folder / package).is_dir():
                return folder / package / rest
        return Path(uri)  # unresolved: reported as missing
    path = Path(uri.removeprefix("file://"))
    return path if path.is_absolute() else Path(os.path.normpath(urdf.parent / path))


def load_robot(spec: RobotSpec) -> mujoco.MjSpec:
    """The arm's URDF as an MjSpec: collision geometry only, static links kept, ``drop_links`` removed.

    Raises:
        ConfigError: Missing URDF or mesh; a base, flange, joint or drop link the URDF lacks;
            a movable joint that is neither in ``spec.joints`` nor dropped; joints listed
            in another order than the URDF's (base to flange).
    """
    path = urdf_path(spec)
    text = re.sub(r"<visual\b.*?</visual>", "", path.read_text(encoding="utf-8"), flags=re.DOTALL)

    def absolute(match: re.Match) -> str:
        mesh = _mesh_path(match.group(2), path)
        if not mesh.is_file():
            raise ConfigError(f"robot {spec.name!r}: mesh {match.group(2)} not found (looked for {mesh})")
        return f"{match.group(1)}{mesh}{match.group(3)}"

    text = _MESH_URI.sub(absolute, text)
    compiler = r'\1<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>'
    text = re.sub(r"(<robot\b[^>]*>)", compiler, text, count=1)
    try:
        robot = mujoco.MjSpec.from_string(text)
    except ValueError as exc:
        raise ConfigError(f"robot {spec.name!r}: MuJoCo cannot read {path}: {exc}") from exc
    for link in spec.drop_links:
        if robot.body(link) is None:
            raise ConfigError(f"robot {spec.name!r}: drop_links: the URDF has no link {link!r}")
        robot.delete(robot.body(link))
    used = {geom.meshname for geom in robot.geoms}
    for mesh in [mesh for mesh in robot.meshes if mesh.name not in used]:  # the dropped links' meshes
        robot.delete(mesh)
    for key, links in (("base", [spec.base]), ("flange", [spec.flange]), ("collision_links", spec.collision_links)):
        for link in links:
            if robot.body(link) is None:
                raise ConfigError(f"robot {spec.name!r}: {key}: no link {link!r} (in the URDF, not dropped)")
    movable = [joint.name for joint in robot.joints]
    missing = sorted(set(spec.joints) - set(movable))
    extra = sorted(set(movable) - set(spec.joints))
    if missing or extra:
        raise ConfigError(
            f"robot {spec.name!r}: joints must be the URDF's movable joints; not in the URDF {missing}, "
            f"not in joints (add them or drop their links) {extra}"
        )
    if list(spec.joints) != movable:  # qpos, the seed and the actuators share one order
        raise ConfigError(f"robot {spec.name!r}: list joints base to flange, as the URDF does: {movable}")
    for index, geom in enumerate(robot.geoms):  # URDF geoms are unnamed; mink needs names.
        if not geom.name:
            geom.name = f"{geom.parent.name}_collision_{index}"
    return robot


def _strip_prefix(workcell: mujoco.MjSpec) -> None:
    """Remove the attachment prefix from attached bodies, joints, geoms and sites.

    Attaching needs a prefix to keep names unique; the work cell has no clashes, and
    the plain names (``laser``, the URDF's joint names) are the public contract.
    """
    for element in (*workcell.bodies, *workcell.joints, *workcell.geoms, *workcell.sites):
        while element.name.startswith(_PREFIX):
            element.name = element.name[len(_PREFIX) :]


def mount_robot(
    workcell: mujoco.MjSpec, spec: RobotSpec, position, tool: mujoco.MjsBody, material: str = "arm"
) -> None:
    """Attach the arm to ``workcell``'s world at ``position`` with ``tool`` on its flange.

    Every arm body below the base and the tool get ``gravcomp=1`` (with contacts off, a
    position servo then settles exactly on its target), every joint its armature and a position actuator
    named after it (unit gains until :func:`tune_servos`; control range the joint's),
    every arm geom the work cell's material ``material``.

    Args:
        workcell: The work cell being assembled (modified).
        spec: The arm.
        position: (3,) world point of the base link's origin, m.
        tool: Body attached to the flange, its frame on the flange's.
        material: Material of the work cell given to the arm's geoms.
    """
    robot = load_robot(spec)
    arm_geoms = {geom.name for geom in robot.geoms}
    robot.body(spec.flange).add_frame().attach_body(tool, _PREFIX, "")
    workcell.worldbody.add_frame(pos=list(position)).attach_body(robot.body(spec.base), _PREFIX, "")
    _strip_prefix(workcell)
    base = workcell.body(spec.base)
    for body in base.find_all(mujoco.mjtObj.mjOBJ_BODY):
        body.gravcomp = 1.0
    for geom in base.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        if geom.name in arm_geoms:
            geom.material = material
    for name, armature in zip(spec.joints, spec.armature):
        workcell.joint(name).armature = armature
        actuator = workcell.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=1.0, kv=0.0, inheritrange=True)  # gains: tune_servos


def tune_servos(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> None:
    r"""Critically damped servos of natural frequency :data:`SERVO_FREQUENCY` at configuration ``q``.

    With :math:`M_{jj}` the diagonal of the joint-space inertia (armature included) at
    ``q``: :math:`k_p = \omega^2 M_{jj}`, :math:`k_v = 2\omega M_{jj}`. Torques stay
    clamped to the URDF effort limits (the joints' ``actfrcrange``), so large moves
    are slower than small ones.
    """
    set_kinematic(model, data, q)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    _, dof_adr = arm_addresses(model)
    diagonal = np.diag(inertia)[dof_adr]
    omega = SERVO_FREQUENCY
    model.actuator_gainprm[:, 0] = omega**2 * diagonal
    model.actuator_biasprm[:, 1] = -(omega**2) * diagonal
    model.actuator_biasprm[:, 2] = -2.0 * omega * diagonal


def collision_geoms(model: mujoco.MjModel, links) -> list[str]:
    """Names of the visible (group 0) geoms on ``links``, in model order: one side of mink's collision pairs."""
    links = set(links)
    return [
        model.geom(geom_id).name
        for geom_id in range(model.ngeom)
        if model.body(model.geom_bodyid[geom_id]).name in links
        and model.geom_group[geom_id] == 0
        and model.geom(geom_id).name
    ]
