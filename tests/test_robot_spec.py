"""Tests of lasersim.envs.robots.spec: RobotSpec validation and normalisation."""

import dataclasses

import pytest

from lasersim.envs.robots import PANDA, UR5, RobotSpec
from lasersim.errors import ConfigError


def test_values_are_normalised_to_tuples_of_floats():
    spec = dataclasses.replace(UR5, name="copy", seed=[0, -2, 2, -1.5, -1.5, 0], joints=list(UR5.joints))
    assert spec.seed == (0.0, -2.0, 2.0, -1.5, -1.5, 0.0) and all(type(v) is float for v in spec.seed)
    assert spec.joints == UR5.joints and isinstance(spec.joints, tuple)
    assert hash(spec) == hash(dataclasses.replace(spec))  # frozen and hashable: usable as a key


def test_builtin_specs_have_one_seed_and_armature_per_joint():
    for spec in (UR5, PANDA):
        assert len(spec.seed) == len(spec.armature) == len(spec.joints)
    assert len(UR5.joints) == 6 and len(PANDA.joints) == 7
    assert PANDA.drop_links == ("panda_hand",)


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"name": ""}, "name"),
        ({"flange": None}, "flange"),
        ({"joints": ()}, "joints"),
        ({"joints": ("a", "a", "b", "c", "d", "e")}, "joints"),
        ({"seed": (0.0,) * 5}, "seed"),
        ({"seed": (0.0,) * 5 + (float("nan"),)}, "seed"),
        ({"armature": "heavy"}, "armature"),
        ({"armature": (-0.1,) * 6}, "armature"),
        ({"mount": (0.0, 0.0, 0.0)}, "mount"),
        ({"collision_links": ("shoulder_link", 3)}, "collision_links"),
        ({"drop_links": "gripper"}, "drop_links"),  # a string, not a sequence of names
        ({"package": ""}, "package"),
    ],
)
def test_bad_values_are_config_errors_naming_the_field(changes, key):
    with pytest.raises(ConfigError, match=f"robot {key}"):
        dataclasses.replace(UR5, **changes)


def test_a_spec_needs_its_fields():
    with pytest.raises(TypeError):
        RobotSpec(name="bare", urdf="x.urdf")  # base, flange, joints, ... have no default
