"""Tests of lasersim.envs.task_config: one validated set of task options, built from a mapping or keywords."""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.envs.task_config import PATCH_SIZE_MAX, AblationTaskConfig, task_config
from lasersim.errors import ConfigError, ParameterError


def test_defaults_mappings_and_keywords_give_one_config():
    default = task_config()
    assert default == AblationTaskConfig() and default.to_dict()["patch_size"] == 9
    assert task_config({"overcut_weight": 2}) == task_config(overcut_weight=2.0) == AblationTaskConfig(2.0)
    assert task_config(default, patch_size=np.int64(5)).patch_size == 5
    assert type(task_config(patch_size=np.int64(5)).patch_size) is int
    assert task_config(control_amplitude=np.bool_(True)).control_amplitude is True
    assert task_config(patch_size=PATCH_SIZE_MAX).patch_size == PATCH_SIZE_MAX


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"overcut_weight": None}, "overcut_weight"),
        ({"overcut_weight": -0.1}, "overcut_weight"),
        ({"overcut_weight": 1 + 2j}, "overcut_weight"),
        ({"overcut_weight": np.nan}, "overcut_weight"),
        ({"control_amplitude": "no"}, "control_amplitude"),
        ({"control_amplitude": 1}, "control_amplitude"),
        ({"amplitude_min_fraction": 0.0}, "amplitude_min_fraction"),
        ({"amplitude_min_fraction": 1.5}, "amplitude_min_fraction"),
        ({"patch_size": np.nan}, "patch_size"),
        ({"patch_size": 1}, "patch_size"),
        ({"patch_size": PATCH_SIZE_MAX + 1}, "patch_size"),
        ({"patch_size": "9"}, "patch_size"),
        ({"patch_radius": 0.0}, "patch_radius"),
        ({"patch_radius": [2e-3]}, "patch_radius"),
    ],
)
def test_bad_values_name_the_option(options, name):
    with pytest.raises(ParameterError, match=name):
        task_config(**options)


def test_unknown_options_and_types_are_config_errors():
    with pytest.raises(ConfigError, match="unknown task option"):
        task_config(patch=3)
    with pytest.raises(ConfigError, match="AblationTaskConfig or a mapping"):
        task_config([("patch_size", 3)])
