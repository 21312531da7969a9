"""The Franka Emika Panda of ``example-robot-data``: seven joints, flange ``panda_link8``.

The hand and its fingers are dropped: the laser tool takes their place on the flange.
The base stands 0.7 m behind the default tissue centre, in line with it: closer, the folded
elbow and the wrist (joints 4 and 6) reach their limits on beams tilted 40 degrees away
from the base.
The arm is redundant (seven joints for a five-dimensional beam pose); the beam IK's
posture task keeps it near the home pose solved from :data:`PANDA`'s seed.
"""

from lasersim.envs.robots.spec import RobotSpec

PANDA = RobotSpec(
    name="panda",
    urdf="panda_description/urdf/panda.urdf",
    base="panda_link0",
    flange="panda_link8",
    joints=tuple(f"panda_joint{i}" for i in range(1, 8)),
    seed=(0.0, 0.3, 0.0, -2.2, 0.0, 2.5, 0.785),  # elbow up, flange down, in front of the base
    armature=(0.1,) * 7,
    collision_links=tuple(f"panda_link{i}" for i in range(3, 8)),
    drop_links=("panda_hand",),
    mount=(-0.25, 0.10),  # 0.7 m behind the tissue centre: the elbow works mid-range
)
"""The second arm (``"robot": "panda"``)."""
