"""Tests of the procedure-time estimate (lasersim.envs.procedure_time)."""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.envs.procedure_time import FIRING_S, joint_speed_limits, procedure_time_s
from lasersim.envs.robots import robot_spec
from lasersim.errors import ConfigError


def test_procedure_time_by_hand():
    limits = np.array([3.0, 1.0])
    path = [[0.0, 0.0], [0.3, 0.05], [0.3, -0.15], [0.3, -0.15]]
    # moves: max(0.1, 0.05) + max(0, 0.2) + 0 = 0.3 s; four pulses fired
    assert procedure_time_s(path, limits, 4, firing_s=0.5) == pytest.approx(0.3 + 2.0, abs=1e-15)
    assert procedure_time_s(path[:1], limits, 0) == 0.0


def test_speed_limits_come_from_the_urdf_joints_not_their_transmissions():
    # example-robot-data's UR5 URDF: <limit velocity="3.15"> on the first three joints, 3.2 on the wrist;
    # its <transmission> elements name the same joints without a limit
    assert joint_speed_limits(robot_spec("ur5")).tolist() == [3.15, 3.15, 3.15, 3.2, 3.2, 3.2]
    assert joint_speed_limits(robot_spec("panda")).tolist() == [2.175] * 4 + [2.61] * 3


def test_a_joint_missing_from_the_urdf_is_named(tmp_path):
    spec = robot_spec("ur5")
    urdf = tmp_path / "arm.urdf"
    urdf.write_text('<robot name="a"><joint name="shoulder_pan_joint" type="revolute"/></robot>')
    from dataclasses import replace

    with pytest.raises(ConfigError, match="shoulder_pan_joint"):
        joint_speed_limits(replace(spec, urdf=str(urdf), package=None))


def test_a_kinematic_resection_reports_its_moves_from_the_fired_poses():
    from lasersim.envs.resect_command import run_resection
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.policy_registry import make_policy

    surgery = LaserSurgery(arm="kinematic")
    task = ResectionTask(surgery, {"randomize": False}, split="test")
    summary, records = run_resection(task, make_policy("raster_perpendicular"), 0, "bowl_2")
    assert len(records) == summary["n_pulses"] > 3  # every pulse carved: one pose per pulse
    model, spec = surgery.model, surgery.scene.robot
    address = [model.jnt_qposadr[model.joint(name).id] for name in spec.joints]
    task.reset(0, "bowl_2")
    poses = [surgery.data.qpos[address]] + [r.ik.q[address] for r in records]
    limits = joint_speed_limits(spec)
    moves = sum(max(abs(b - a) / limits) for a, b in zip(poses, poses[1:]))
    assert moves > 0.0
    assert summary["procedure_s"] == pytest.approx(moves + FIRING_S * len(records), rel=1e-12)
