"""Tests of lasersim.envs.robots.registry: arms by name, and the "robot" key of the configs."""

import dataclasses

import pytest

import lasersim.envs.robots.registry as registry
from lasersim.envs import EpisodeConfig
from lasersim.envs.robots import PANDA, UR5, register_robot, robot_names, robot_spec
from lasersim.envs.scene import SceneConfig
from lasersim.errors import ConfigError


@pytest.fixture
def clean_registry(monkeypatch):
    """The registry as shipped, restored after the test."""
    monkeypatch.setattr(registry, "_ROBOTS", dict(registry._ROBOTS))


def test_builtin_arms():
    assert robot_spec("ur5") is UR5 and robot_spec("panda") is PANDA
    assert {"panda", "ur5"} <= set(robot_names()) and robot_names() == sorted(robot_names())


@pytest.mark.parametrize("name", ["kuka", "UR5", "", None, 5, ["ur5"]])
def test_unknown_names_are_config_errors_naming_the_key(name):
    with pytest.raises(ConfigError, match=r"^robot: unknown robot .*; known: panda, ur5"):
        robot_spec(name)


def test_register_replace_and_refuse(clean_registry):
    mine = dataclasses.replace(UR5, name="ur5_back", mount=(-0.1, 0.0))
    assert register_robot(mine) is mine and robot_spec("ur5_back") is mine
    assert "ur5_back" in robot_names()
    with pytest.raises(ConfigError, match="'ur5_back' is already registered"):
        register_robot(dataclasses.replace(mine, armature=(0.1,) * 6))
    other = register_robot(dataclasses.replace(mine, armature=(0.1,) * 6), replace=True)
    assert robot_spec("ur5_back") is other
    with pytest.raises(ConfigError, match="register a RobotSpec"):
        register_robot({"name": "dict"})
    assert SceneConfig(robot="ur5_back").mount == (-0.1, 0.0)


def test_episode_config_takes_the_robot_and_passes_it_to_the_scene():
    assert EpisodeConfig().robot == "ur5" and EpisodeConfig().scene_config().robot == "ur5"
    config = EpisodeConfig.from_dict({"robot": "panda", "scene": {"standoff": 0.06}})
    scene = config.scene_config()
    assert scene.robot == "panda" and scene.standoff == 0.06 and scene.mount == PANDA.mount
    assert EpisodeConfig.from_dict(config.to_dict()) == config  # round trip through JSON data
    with pytest.raises(ConfigError, match="robot: unknown robot 'kuka'"):
        EpisodeConfig.from_dict({"robot": "kuka"})
    with pytest.raises(ConfigError, match="top-level key 'robot'"):
        EpisodeConfig.from_dict({"scene": {"robot": "panda"}})
