"""Tests of lasersim.envs.episode_config: the shipped default file is itself a valid config, and says what is true."""

from __future__ import annotations

import json
from importlib import resources

import pytest

from lasersim.envs.episode_config import COMMENT_KEY, EpisodeConfig, episode_config
from lasersim.errors import ConfigError
from lasersim.parameters import laser_parameters
from lasersim.planners.projected_gradient import DEFAULT_STEP
from lasersim.super_gaussian import SuperGaussianBeam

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


def test_the_tissue_profile_is_a_laser_row_or_a_profile_and_defaults_to_the_nominal_beam():
    assert EpisodeConfig().tissue_profile is None and EpisodeConfig().tissue_beam() == EpisodeConfig().beam()
    scaled = EpisodeConfig.from_dict({"amplitude": 1e-3})
    assert scaled.tissue_beam() == scaled.beam() == laser_parameters("co2_paper").beam.with_amplitude(1e-3)
    assert EpisodeConfig.from_dict({"tissue_profile": "co2_paper", "amplitude": 1e-3}).tissue_beam() == scaled.beam()
    spec = {"kind": "super_gaussian", "amplitude_mm": 1.5, "sigma_mm": 0.7, "shape_exponent": 1.8}
    config = EpisodeConfig.from_dict({"tissue_profile": spec})
    assert config.tissue_beam() == SuperGaussianBeam(1.5e-3, 0.7e-3, 1.8)
    half = EpisodeConfig.from_dict({"tissue_profile": spec, "amplitude": 0.5 * config.beam().amplitude})
    assert half.tissue_beam().amplitude == pytest.approx(0.75e-3, rel=1e-12)  # the setting halves the true peak too
    assert EpisodeConfig.from_dict(config.to_dict()) == config
    for bad, match in (
        ("no_such_row", "unknown laser 'no_such_row'"),
        ({"kind": "cosine"}, "tissue_profile .*: unknown beam profile 'cosine'"),
        ({**spec, "shape_exponent": -1.0}, "tissue_profile .*: shape_exponent must be > 0"),
        ({"amplitude_mm": 1.0}, "tissue_profile .*a profile spec is"),
        (3.0, "tissue_profile .*a profile spec is"),
    ):
        with pytest.raises(ConfigError, match=match):
            EpisodeConfig.from_dict({"tissue_profile": bad})


def test_the_ik_solver_is_gauss_newton_unless_the_qp_is_asked():
    assert EpisodeConfig().ik_solver == "gauss_newton"
    assert EpisodeConfig.from_dict({"ik_solver": "qp"}).ik_solver == "qp"
    with pytest.raises(ConfigError, match="ik_solver"):
        EpisodeConfig.from_dict({"ik_solver": "newton"})
