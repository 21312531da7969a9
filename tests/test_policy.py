"""Tests of lasersim.policy: the pulse command a policy returns, validated and read-only."""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.errors import NonFiniteError, ParameterError, ShapeError
from lasersim.perpendicular_policy import PerpendicularPolicy
from lasersim.policy import Policy, PulseCommand, SurgeryView
from lasersim.random_policy import RandomPolicy


def test_a_command_is_float64_read_only_and_a_copy():
    theta = np.array([0.1, -0.2, 0.0], dtype=np.float32)
    command = PulseCommand(theta, amplitude=1e-3, center=[0.001, -0.002])
    theta[0] = 5.0
    assert command.theta.dtype == np.float64 and command.theta[0] == np.float32(0.1)
    assert command.amplitude == 1e-3 and command.center.tolist() == [0.001, -0.002]
    with pytest.raises(ValueError):
        command.theta[0] = 0.0
    with pytest.raises(ValueError):
        command.center[0] = 0.0


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"theta": [0.0, 0.0]}, ShapeError, "theta"),
        ({"theta": [0.0, np.nan, 0.0]}, NonFiniteError, "theta"),
        ({"theta": [0.1j, 0.0, 0.0]}, ParameterError, "theta must be real"),
        ({"theta": "up"}, ShapeError, "theta"),
        ({"theta": np.zeros(3), "amplitude": 0.0}, ParameterError, "amplitude"),
        ({"theta": np.zeros(3), "amplitude": True}, ParameterError, "amplitude"),
        ({"theta": np.zeros(3), "amplitude": "1e-3"}, ParameterError, "amplitude"),
        ({"theta": np.zeros(3), "center": [0.0, 0.0, 0.0]}, ShapeError, "center"),
        ({"theta": np.zeros(3), "center": [1j, 0.0]}, ParameterError, "center must be real"),
    ],
)
def test_a_bad_command_is_a_named_error(kwargs, error, message):
    with pytest.raises(error, match=message):
        PulseCommand(**kwargs)


def test_the_core_policies_follow_the_protocol():
    for policy in (PerpendicularPolicy(), RandomPolicy()):
        assert isinstance(policy, Policy)
    assert not isinstance(object(), Policy)
    assert not isinstance(object(), SurgeryView)
