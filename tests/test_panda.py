"""Tests of lasersim.envs.robots.panda: the Franka Panda runs an episode within the accuracy bounds.

The scene and the IK on the Panda are tested in test_scene and test_beam_ik beside the UR5's.
"""

import json

import numpy as np
import pytest

from lasersim.cli import main

# 3 x 3 pulses over the thin side of the default tilted-plane margin, where perpendicular
# pulses break through into healthy tissue and the planner tilts them up to its 40 deg box.
_SHORT = {"robot": "panda", "raster_size": [0.0024, 0.0024], "raster_center": [-0.0018, 0.0]}


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    folder = tmp_path_factory.mktemp("panda")
    config = folder / "panda.json"
    config.write_text(json.dumps(_SHORT))
    assert main(["episode", "--config", str(config), "--out", str(folder / "run"), "--compare"]) == 0
    return json.loads((folder / "run" / "comparison.json").read_text())


@pytest.mark.parametrize("policy", ["planner", "perpendicular"])
def test_panda_episode_delivers_every_pulse_within_the_bounds(comparison, policy):
    metrics = comparison[policy]
    assert metrics["n_pulses"] == 9
    assert metrics["ik_failures"] == 0
    assert metrics["beam_angle_error_deg_median"] <= 0.1
    assert metrics["center_error_mm_median"] <= 0.1


def test_panda_planner_cuts_at_most_a_tenth_of_the_perpendicular_overcut(comparison):
    perpendicular = comparison["perpendicular"]["overcut_mm3"]
    assert perpendicular > 1.0  # the raster does break through: the comparison means something
    assert comparison["planner"]["overcut_mm3"] <= 0.1 * perpendicular
    assert comparison["planner"]["tilt_deg_median"] > 10.0


def test_the_rl_envs_take_the_panda_from_the_episode_config():
    import gymnasium as gym

    from lasersim.envs import ENV_ID, make_dm_env

    config = {"robot": "panda", "raster_size": [0.0012, 0.0]}
    env = gym.make(ENV_ID, config=config, arm="kinematic")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.2, -0.3]))
    assert info["ik_converged"] and info["beam_angle_error_deg"] < 0.1 and info["center_error_mm"] < 0.1
    assert env.unwrapped.surgery.model.nu == 7
    env.close()
    dm = make_dm_env(config, arm="kinematic")
    dm.reset()
    assert dm.physics.model.nu == 7 and dm.physics.model.joint(0).name == "panda_joint1"
    assert np.isfinite(dm.step(np.array([0.0, 0.0])).reward)
