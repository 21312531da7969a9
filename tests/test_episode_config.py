"""Tests of lasersim.envs.episode_config: the shipped default file is itself a valid config, and says what is true."""

from __future__ import annotations

import json
from importlib import resources

import pytest

from lasersim.envs.episode_config import COMMENT_KEY, EpisodeConfig, episode_config
from lasersim.errors import ConfigError
from lasersim.planners.projected_gradient import DEFAULT_STEP

DEFAULT_FILE = resources.files("lasersim.assets").joinpath("default_episode.json")


def test_the_default_file_loads_as_a_config_comment_and_all():
    assert COMMENT_KEY in json.loads(DEFAULT_FILE.read_text(encoding="utf-8"))
    assert EpisodeConfig.from_json(str(DEFAULT_FILE)) == EpisodeConfig.default() == EpisodeConfig()
    assert episode_config(str(DEFAULT_FILE)) == EpisodeConfig()


def test_the_default_files_comment_quotes_the_planners_default_step():
    comment = " ".join(json.loads(DEFAULT_FILE.read_text(encoding="utf-8"))[COMMENT_KEY])
    assert f"default step of {DEFAULT_STEP:g} " in comment
    assert f"step {EpisodeConfig().planner['step']:g} rad^2/m" in comment


def test_only_the_comment_key_is_ignored():
    assert EpisodeConfig.from_dict({COMMENT_KEY: "mine", "raster_passes": 2}).raster_passes == 2
    with pytest.raises(ConfigError, match="unknown episode config key"):
        EpisodeConfig.from_dict({"_comments": "a typo is still caught"})
