"""Register your own arm and fire a pulse with it.

An arm is a :class:`lasersim.envs.robots.RobotSpec`: where its URDF is, the base and flange
links, the actuated joints, a seed posture, armature, the links the IK keeps clear of the
tissue and the table, and where it stands. Here the UR10 that example-robot-data ships beside
the UR5 (same joint and link names, 1.3 m of reach), mounted 0.3 m further back than the UR5.
Once registered, ``"robot": "ur10"`` selects it in the episode configs of this process
(:class:`~lasersim.envs.LaserSurgery`, the gymnasium and dm_env envs).

Run: ``python docs/examples/custom_robot.py`` (a few seconds).
"""

import dataclasses

import numpy as np

from lasersim.envs import LaserSurgery
from lasersim.envs.robots import UR5, register_robot

UR10 = register_robot(
    dataclasses.replace(
        UR5,
        name="ur10",
        urdf="ur_description/urdf/ur10_robot.urdf",
        armature=(0.5, 0.5, 0.2, 0.1, 0.1, 0.1),  # heavier links, bigger rotors
        mount=(-0.3, 0.1),
    )
)

surgery = LaserSurgery({"robot": "ur10", "raster_size": [0.0, 0.0]})  # a single pulse at the centre
print(f"{UR10.name}: {len(UR10.joints)} joints, home {np.round(surgery.scene.home_qpos, 3).tolist()} rad")
theta = np.array([0.0, -0.3, 0.0])  # tilted 17 degrees about y
record = surgery.fire(theta)
print(
    f"pulse fired: IK converged {record.ik.converged} in {record.ik.iterations} iterations, "
    f"arm settled in {record.settle_steps} steps; delivered beam {np.degrees(record.beam_angle_error_rad):.1e} deg "
    f"and {record.center_error_m * 1e3:.1e} mm off the plan"
)
assert record.ik.converged and record.settled
