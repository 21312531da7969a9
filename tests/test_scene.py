"""Tests of lasersim.envs.scene: the work cell built around the real UR5 and Panda URDFs."""

import mujoco
import numpy as np
import pytest

from lasersim.envs.robots import PANDA, UR5
from lasersim.envs.scene import PROXY_GROUP, TISSUE_GROUP, SceneConfig, build_scene, scene_from_dict
from lasersim.errors import ConfigError, ParameterError


def test_model_holds_the_ur5_tool_tissue_and_cameras(scene):
    model = scene.model
    assert model.njnt == 6 and model.nq == 6 and model.nu == 6
    assert [model.joint(j).name for j in scene.joint_ids] == list(UR5.joints)
    assert model.nmesh == 7  # the seven collision STLs
    assert all(model.mesh_vertnum[i] > 100 for i in range(model.nmesh))
    assert model.site(scene.laser_site_id).name == "laser"
    assert model.body(model.site_bodyid[scene.laser_site_id]).name == "laser_tool"
    assert {model.camera(i).name for i in range(model.ncam)} == {"wide", "closeup"}
    assert model.geom_group[scene.tissue_geom_id] == TISSUE_GROUP
    assert model.geom_group[model.geom("tissue_proxy").id] == PROXY_GROUP
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    # UR5 link lengths of the URDF: upper arm 0.425 m, forearm 0.39225 m.
    assert model.body("forearm_link").pos[2] == pytest.approx(0.425)
    assert model.body("wrist_1_link").pos[2] == pytest.approx(0.39225)


def test_panda_scene_holds_the_arm_without_its_hand(panda):
    model = panda.model
    assert panda.robot is PANDA
    assert model.njnt == 7 and model.nq == 7 and model.nu == 7  # the finger joints went with the hand
    assert [model.joint(j).name for j in panda.joint_ids] == list(PANDA.joints)
    assert [model.actuator(a).name for a in panda.actuator_ids] == list(PANDA.joints)
    assert model.nmesh == 8  # the collision STLs of links 0-7; no hand, no fingers
    assert all(model.mesh_vertnum[i] > 100 for i in range(model.nmesh))
    bodies = {model.body(b).name for b in range(model.nbody)}
    assert not bodies & {"panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_hand_tcp"}
    tool = model.body("laser_tool").id
    assert model.body(model.body_parentid[tool]).name == "panda_link8"
    # the flange frame: 0.107 m past joint 7 along link 7's z (the URDF's panda_joint8)
    np.testing.assert_allclose(model.body("panda_link8").pos, [0.0, 0.0, 0.107])
    # the base stands at the spec's mount on the table top
    base = model.body("panda_link0").id
    np.testing.assert_allclose(panda.data.xpos[base], [*PANDA.mount, panda.config.table_height])
    assert panda.config.mount == PANDA.mount
    # gravity compensation on every moving body, so the servos settle on their targets
    assert all(model.body_gravcomp[b] == 1.0 for b in range(model.nbody) if model.body_dofnum[b] or b == tool)
    np.testing.assert_array_equal(model.dof_armature, PANDA.armature)


def test_heightfield_grid_geometry(scene):
    config = scene.config
    nrow, ncol = config.hfield_shape
    model, hfield = scene.model, scene.hfield_id
    assert (model.hfield_nrow[hfield], model.hfield_ncol[hfield]) == (nrow, ncol)
    assert scene.grid_x.shape == (ncol,) and scene.grid_y.shape == (nrow,)
    np.testing.assert_allclose(np.diff(scene.grid_x), config.spacing[0], rtol=1e-9)
    np.testing.assert_allclose(np.diff(scene.grid_y), config.spacing[1], rtol=1e-9)
    assert config.spacing[0] <= 1e-4 + 1e-12  # 0.1 mm or finer
    assert scene.grid_x.mean() == pytest.approx(config.tissue_center[0])
    assert scene.grid_y.mean() == pytest.approx(config.tissue_center[1])
    np.testing.assert_array_equal(scene.pristine_heights, config.tissue_center[2])


def test_home_pose_aims_a_perpendicular_beam_at_the_tissue_centre(arm):
    scene = arm
    scene.reset()
    data = scene.data
    expected = np.asarray(scene.config.tissue_center) + [0.0, 0.0, scene.config.standoff]
    np.testing.assert_allclose(data.site_xpos[scene.laser_site_id], expected, atol=1e-6)
    axis = data.site_xmat[scene.laser_site_id].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(axis, [0.0, 0.0, -1.0], atol=1e-5)
    np.testing.assert_array_equal(data.qpos, scene.home_qpos)


def test_gravity_compensated_servos_hold_the_pose_without_sag(arm):
    scene = arm
    scene.reset()
    for _ in range(300):
        mujoco.mj_step(scene.model, scene.data)
    np.testing.assert_allclose(scene.data.qpos, scene.home_qpos, atol=1e-9)
    assert scene.data.ncon == 0


def test_reset_arm_puts_the_arm_home_and_leaves_the_heightfield(scene):
    scene.reset()
    fresh = scene.data.qpos.copy(), scene.data.site_xmat.copy(), scene.data.ctrl.copy()
    scene.model.hfield_data[:5] = 0.25
    cut = scene.model.hfield_data.copy()
    scene.data.qpos[:] += 0.1
    scene.data.qvel[:] = 0.3
    scene.data.time = 2.0
    mujoco.mj_forward(scene.model, scene.data)
    scene.reset_arm()
    np.testing.assert_array_equal(scene.model.hfield_data, cut)
    for now, then in zip((scene.data.qpos, scene.data.site_xmat, scene.data.ctrl), fresh):
        np.testing.assert_array_equal(now, then)
    assert not scene.data.qvel.any() and scene.data.time == 0.0
    scene.reset()


def test_reset_restores_heightfield_and_arm(scene):
    start = scene.model.hfield_data.copy()
    scene.model.hfield_data[:] = 0.25
    scene.data.qpos[:] += 0.1
    scene.reset()
    np.testing.assert_array_equal(scene.model.hfield_data, start)
    np.testing.assert_array_equal(scene.data.qpos, scene.home_qpos)


@pytest.mark.parametrize(
    "changes",
    [
        {"tissue_center": (0.45, 0.1, 0.76)},  # block would sink into the table
        {"max_depth": 0.03},  # deeper than the block
        {"visual_shape": (100, 101)},  # not a subsampling of 301
        {"hfield_shape": (1, 301)},
        {"tissue_center": (0.9, 0.1, 0.8)},  # off the table
        {"standoff": -0.05},
    ],
)
def test_bad_config_is_rejected(changes):
    with pytest.raises(ConfigError if "standoff" not in changes else ParameterError):
        SceneConfig(**changes)


def test_the_arm_is_chosen_by_name():
    assert SceneConfig().robot == "ur5" and SceneConfig().mount == UR5.mount
    with pytest.raises(ConfigError, match=r"robot: unknown robot 'kuka'; known: panda, ur5"):
        SceneConfig(robot="kuka")
    with pytest.raises(ConfigError, match="robot: unknown robot"):
        scene_from_dict({"robot": ["ur5"]})
    # an explicit robot_base overrides the arm's own mount
    assert SceneConfig(robot="panda", robot_base=(-0.2, 0.1)).mount == (-0.2, 0.1)


def test_unreachable_tissue_is_a_config_error():
    with pytest.raises(ConfigError, match="cannot aim"):
        build_scene(SceneConfig(tissue_center=(0.1, 0.0, 1.70), thickness=0.95, table_size=(1.2, 0.8)))


def test_scene_from_dict():
    config = scene_from_dict({"tissue_center": [0.4, 0.0, 0.8], "standoff": 0.06})
    assert config.tissue_center == (0.4, 0.0, 0.8) and config.standoff == 0.06
    with pytest.raises(ConfigError, match="unknown scene key"):
        scene_from_dict({"colour": "red"})


def test_the_work_box_snaps_outward_to_twin_nodes_and_off_block_boxes_are_refused():
    config = SceneConfig(visual_shape=(31, 31), work_box=(-0.0025, 0.006, -0.006, 0.0))
    assert config.work_nodes() == (slice(90, 151), slice(120, 211))  # rows: y, columns: x; 1 mm twin nodes
    assert SceneConfig().work_nodes() is None
    clipped = SceneConfig(work_box=(0.01, 0.02, -0.02, 0.0)).work_nodes()  # clipped to the 3 cm block
    assert clipped == (slice(0, 151), slice(249, 301))
    with pytest.raises(ConfigError, match="work_box"):
        SceneConfig(work_box=(0.02, 0.03, 0.0, 0.001))
    with pytest.raises(ConfigError, match="work_box"):
        SceneConfig(work_box=(0.001, -0.001, 0.0, 0.001))


def test_the_world_geoms_are_drawn_front_to_back_and_the_tissue_textures_start_tissue_coloured():
    """MuJoCo draws opaque geoms in id order: the work patch, then the twin under it, then what lies below."""
    from lasersim.envs.episode_config import EpisodeConfig
    from lasersim.envs.scene import TISSUE_RGB

    model = build_scene(EpisodeConfig.default().scene_config()).model
    order = [model.geom(name).id for name in ("tissue_work", "tissue_visual", "pedestal", "table", "floor")]
    assert order == sorted(order)
    assert model.geom_bodyid[order[-1]] == 0 and model.geom_type[order[-1]] == mujoco.mjtGeom.mjGEOM_PLANE
    for name in ("tissue_damage", "tissue_work_colour"):
        texture = model.texture(name).id
        assert model.tex_nchannel[texture] == 4
        start, size = int(model.tex_adr[texture]), 4 * int(model.tex_width[texture] * model.tex_height[texture])
        texels = model.tex_data[start : start + size].reshape(-1, 4)
        np.testing.assert_array_equal(texels, np.tile([*np.round(np.multiply(TISSUE_RGB, 255)), 255], (size // 4, 1)))
