"""Tests of lasersim.envs.robots.loading: URDF to MjSpec, mounting, servo gains, collision geoms."""

import dataclasses
import struct

import mujoco
import numpy as np
import pytest

from lasersim.envs.robots import (
    PANDA,
    UR5,
    RobotSpec,
    collision_geoms,
    load_robot,
    mount_robot,
    tune_servos,
    urdf_path,
)
from lasersim.errors import ConfigError

_INERTIAL = '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'


def _mesh(uri: str) -> str:
    return f'<geometry><mesh filename="{uri}"/></geometry>'


_TOY = f"""<?xml version="1.0"?>
<robot name="toy">
  <link name="base">
    <visual>{_mesh("package://toy_description/meshes/visual/base.dae")}</visual>
    <collision>{_mesh("package://toy_description/meshes/collision/box.stl")}</collision>
    {_INERTIAL}
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="l1"><collision><geometry><box size="0.05 0.05 0.2"/></geometry></collision>{_INERTIAL}</link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="1"/></joint>
  <link name="l2">
    <visual>{_mesh("../meshes/visual/arm.dae")}</visual>
    <collision>{_mesh("../meshes/collision/box.stl")}</collision>{_INERTIAL}
  </link>
  <joint name="to_flange" type="fixed"><parent link="l2"/><child link="flange"/><origin xyz="0 0 0.2"/></joint>
  <link name="flange"/>
  <joint name="grip" type="prismatic"><parent link="flange"/><child link="finger"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
  <link name="finger">
    <collision>{_mesh("package://toy_description/meshes/collision/finger.stl")}</collision>{_INERTIAL}
  </link>
</robot>
"""


def _write_box_stl(path, half: float) -> None:
    """A binary STL of a cube (MuJoCo reads binary STL)."""
    corners = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]  # fmt: skip
    data = bytearray(80) + struct.pack("<I", len(faces))
    for face in faces:
        data += struct.pack("<3f", 0.0, 0.0, 0.0)
        for index in face:
            data += struct.pack("<3f", *corners[index])
        data += b"\0\0"
    path.write_bytes(bytes(data))


@pytest.fixture
def toy(tmp_path):
    """A three-link toy arm in a ROS-style package folder; its visual .dae files do not exist."""
    root = tmp_path / "toy_description"
    (root / "urdf").mkdir(parents=True)
    (root / "meshes" / "collision").mkdir(parents=True)
    _write_box_stl(root / "meshes" / "collision" / "box.stl", 0.03)
    _write_box_stl(root / "meshes" / "collision" / "finger.stl", 0.01)
    (root / "urdf" / "toy.urdf").write_text(_TOY)
    return RobotSpec(
        name="toy",
        urdf=str(root / "urdf" / "toy.urdf"),
        package=None,
        base="base",
        flange="flange",
        joints=("j1", "j2"),
        seed=(0.0, 0.5),
        armature=(0.01, 0.02),
        collision_links=("l2",),
        drop_links=("finger",),
    )


def test_urdfs_come_from_the_installed_package():
    for spec, mesh in ((UR5, "ur5/collision/base.stl"), (PANDA, "collision/link0.stl")):
        path = urdf_path(spec)
        assert path.is_file() and path.as_posix().endswith(spec.urdf)
        assert "example-robot-data" in str(path) or "example_robot_data" in str(path)
        assert (path.parents[1] / "meshes" / mesh).is_file()


def test_load_keeps_collision_geometry_and_resolves_package_and_relative_uris(toy, tmp_path):
    robot = load_robot(toy)
    assert [joint.name for joint in robot.joints] == ["j1", "j2"]  # grip went with the finger
    assert robot.body("flange") is not None and robot.body("finger") is None  # static link kept
    box = (tmp_path / "toy_description" / "meshes" / "collision" / "box.stl").as_posix()
    # both URIs name the same file (one mesh asset); no visuals; the finger's mesh went with it
    assert [mesh.file for mesh in robot.meshes] == [box]
    assert all(geom.name for geom in robot.geoms)
    model = robot.compile()
    assert model.ngeom == 3 and model.nmesh == 1  # base mesh, l1 box, l2 mesh


def test_load_errors_name_what_is_wrong(toy, tmp_path):
    with pytest.raises(ConfigError, match=r"not in joints \(add them or drop their links\) \['grip'\]"):
        load_robot(dataclasses.replace(toy, drop_links=()))
    with pytest.raises(ConfigError, match=r"not in the URDF \['j3'\]"):
        load_robot(dataclasses.replace(toy, joints=("j1", "j2", "j3"), seed=(0,) * 3, armature=(0,) * 3))
    with pytest.raises(ConfigError, match=r"list joints base to flange, as the URDF does: \['j1', 'j2'\]"):
        load_robot(dataclasses.replace(toy, joints=("j2", "j1")))
    with pytest.raises(ConfigError, match="flange: no link 'tool0'"):
        load_robot(dataclasses.replace(toy, flange="tool0"))
    with pytest.raises(ConfigError, match="collision_links: no link 'finger'"):
        load_robot(dataclasses.replace(toy, collision_links=("finger",)))  # dropped
    with pytest.raises(ConfigError, match="drop_links: the URDF has no link 'hand'"):
        load_robot(dataclasses.replace(toy, drop_links=("hand",)))
    (tmp_path / "toy_description" / "meshes" / "collision" / "box.stl").unlink()
    with pytest.raises(ConfigError, match="mesh package://toy_description/meshes/collision/box.stl not found"):
        load_robot(toy)
    with pytest.raises(ConfigError, match="no URDF file"):
        load_robot(dataclasses.replace(toy, urdf=str(tmp_path / "missing.urdf")))
    with pytest.raises(ConfigError, match="needs the package 'no-such-robots'"):
        urdf_path(dataclasses.replace(UR5, package="no-such-robots"))
    with pytest.raises(ConfigError, match="has no ur_description/urdf/ur7_robot.urdf"):
        urdf_path(dataclasses.replace(UR5, urdf="ur_description/urdf/ur7_robot.urdf"))


@pytest.fixture
def mounted(toy):
    workcell = mujoco.MjSpec()
    workcell.add_material(name="arm", rgba=[0.1, 0.2, 0.3, 1.0])
    tool = mujoco.MjSpec()
    body = tool.worldbody.add_body(name="tool", mass=0.1, inertia=[1e-4] * 3)
    body.add_geom(name="nozzle", size=[0.01, 0.02, 0.0], type=mujoco.mjtGeom.mjGEOM_CYLINDER)
    mount_robot(workcell, toy, [0.1, -0.2, 0.5], tool.body("tool"))
    model = workcell.compile()
    return model, mujoco.MjData(model)


def test_mount_adds_servos_gravcomp_armature_and_the_tool(toy, mounted):
    model, data = mounted
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.xpos[model.body("base").id], [0.1, -0.2, 0.5])
    assert model.body(model.body_parentid[model.body("tool").id]).name == "flange"
    assert [model.actuator(a).name for a in range(model.nu)] == ["j1", "j2"]
    np.testing.assert_array_equal(model.actuator_ctrlrange, [[-3, 3], [-2, 2]])  # the joints' ranges
    np.testing.assert_array_equal(model.dof_armature, toy.armature)
    # every moving arm body and the tool; the world and the base (welded to it) need none
    np.testing.assert_array_equal(model.body_gravcomp, [0, 0, 1, 1, 1, 1][: model.nbody])
    assert model.nbody == 6
    arm_material = model.material("arm").id
    assert [model.geom_matid[g] == arm_material for g in range(model.ngeom)] == [True, True, True, False]


def test_tuned_servos_are_critically_damped_at_the_configuration(mounted):
    """kp = omega^2 M_jj, kv = 2 omega M_jj with M the joint-space inertia (armature included) at q."""
    model, data = mounted
    q = np.array([0.3, -0.4])
    tune_servos(model, data, q)
    check = mujoco.MjData(model)
    check.qpos[:] = q
    mujoco.mj_forward(model, check)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, check, inertia)
    diagonal = np.diag(inertia)
    kp, kv = model.actuator_gainprm[:, 0], -model.actuator_biasprm[:, 2]
    np.testing.assert_allclose(kp, 100.0**2 * diagonal, rtol=1e-12)
    np.testing.assert_allclose(kv**2, 4 * kp * diagonal, rtol=1e-12)  # critical damping
    np.testing.assert_array_equal(-model.actuator_biasprm[:, 1], kp)
    np.testing.assert_array_equal(data.qpos, q)  # left at q, at rest


def test_collision_geoms_are_the_visible_geoms_of_the_links(mounted):
    model, _ = mounted
    assert collision_geoms(model, ["l2", "tool"]) == [model.geom(g).name for g in (2, 3)]
    assert collision_geoms(model, ["flange"]) == []
    model.geom_group[3] = 3  # a proxy group: not a collision geom of the arm
    assert collision_geoms(model, ["tool"]) == []
