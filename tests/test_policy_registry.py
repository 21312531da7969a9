"""Tests of lasersim.policy_registry: names, NAME:ARG, module.path:ClassName and objects, one registry."""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.errors import ConfigError
from lasersim.perpendicular_policy import PerpendicularPolicy
from lasersim.policy import PulseCommand
from lasersim.policy_registry import _REGISTRY, make_policy, policy_names, register_policy

USER_MODULE = """
import numpy as np
from lasersim.policy import PulseCommand


class Tilt:
    def reset(self, seed=None):
        pass

    def act(self, view):
        return PulseCommand(np.array([0.1, 0.0, 0.0]))


class NotAPolicy:
    pass


class NeedsArgument:
    def __init__(self, value):
        pass
"""


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    (tmp_path / "user_policies_for_test.py").write_text(USER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    return "user_policies_for_test"


def test_the_built_in_names():
    assert {"perpendicular", "planner", "random", "ppo"} <= set(policy_names())
    assert list(policy_names()) == sorted(policy_names())


def test_a_user_class_by_module_path(user_module):
    policy = make_policy(f"{user_module}:Tilt")
    assert policy.name == f"{user_module}:Tilt"  # a class without a name is named by its spec
    np.testing.assert_array_equal(policy.act(None).theta, [0.1, 0.0, 0.0])


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("greedy", "unknown policy 'greedy'"),
        ("no_such_module_for_lasersim:Policy", "cannot import policy module"),
        ("{module}:Missing", "has no 'Missing'"),
        ("{module}:NotAPolicy", "needs act"),
        ("{module}:NeedsArgument", "without arguments"),
        ("{module}:", "module.path:ClassName"),
        ("ppo", "ppo:ARG"),
    ],
)
def test_bad_specs_are_config_errors(user_module, spec, message):
    with pytest.raises(ConfigError, match=message):
        make_policy(spec.format(module=user_module))


def test_an_object_is_returned_as_is_and_checked():
    policy = PerpendicularPolicy()
    assert make_policy(policy) is policy
    with pytest.raises(ConfigError, match="needs act"):
        make_policy(object())


def test_register_policy(monkeypatch):
    monkeypatch.setattr("lasersim.policy_registry._REGISTRY", dict(_REGISTRY))

    class Fixed:
        name = "fixed"

        def __init__(self, angle: str = "0.2") -> None:
            self.angle = float(angle)

        def reset(self, seed=None):
            pass

        def act(self, view):
            return PulseCommand(np.array([self.angle, 0.0, 0.0]))

    register_policy("fixed", Fixed)
    assert "fixed" in policy_names()
    assert make_policy("fixed").angle == 0.2 and make_policy("fixed:0.3").angle == 0.3
    with pytest.raises(ConfigError, match="already registered"):
        register_policy("fixed", Fixed)
    with pytest.raises(ConfigError, match="without ':'"):
        register_policy("a:b", Fixed)
