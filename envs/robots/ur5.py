"""The Universal Robots UR5 of ``example-robot-data``: six joints, flange ``tool0``."""

from lasersim.envs.robots.spec import RobotSpec

UR5 = RobotSpec(
    name="ur5",
    urdf="ur_description/urdf/ur5_robot.urdf",
    base="base_link",
    flange="tool0",
    joints=(
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ),
    seed=(0.0, -2.0, 2.0, -1.5708, -1.5708, 0.0),  # elbow up, flange down
    armature=(0.2, 0.2, 0.1, 0.05, 0.05, 0.05),
    collision_links=("upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"),
)
"""The default arm (``"robot": "ur5"``)."""
