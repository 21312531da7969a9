"""Lesion registry: kinds, the classes' own fields as config keys, named errors, user classes."""

import sys
from dataclasses import dataclass

import numpy as np
import pytest

from lasersim import ConfigError, GaussianBowl, ParameterError, SlopedMargin
from lasersim.lesion import LESIONS, Lesion, lesion_class, lesion_from_config, register_lesion
from lasersim.scan import ScanLesion


@dataclass(frozen=True)
class _Slab(Lesion):
    """Target above z = -depth."""

    depth: float
    tilt: float = 0.0

    def signed_distance(self, points):
        return np.asarray(points)[:, 2] + self.depth


def test_built_in_kinds_are_registered():
    assert LESIONS["gaussian_bowl"] is GaussianBowl
    assert LESIONS["tilted_plane"] is SlopedMargin
    assert LESIONS["scan"] is ScanLesion


def test_config_keys_are_the_class_fields():
    bowl = lesion_from_config({"kind": "gaussian_bowl", "depth": 2e-3, "width": 1e-3, "center_xy": [1e-4, 0.0]})
    assert bowl == GaussianBowl(2e-3, 1e-3, (1e-4, 0.0))
    margin = lesion_from_config({"kind": "tilted_plane", "slope": 0.5})
    assert margin == SlopedMargin(0.5)


@pytest.mark.parametrize(
    "config, match",
    [
        ({"kind": "gaussian_bowl", "depth": 2e-3}, r"missing \['width'\]"),
        ({"kind": "gaussian_bowl", "depth": 2e-3, "width": 1e-3, "center": [0, 0]}, r"unknown \['center'\]"),
        ({"kind": "gaussian_bowl", "depth": 2e-3, "width": -1e-3}, "gaussian_bowl.*width must be > 0"),
        ({"kind": "tilted_plane", "slope": "steep"}, "tilted_plane"),
        ({"kind": "cube"}, "boundary kind must be one of"),
        ({"kind": ["gaussian_bowl"]}, "boundary kind must be one of"),
        ({"depth": 1.0}, "with a 'kind'"),
        ({"kind": "no_such_module_xyz:Blob"}, "cannot import"),
        ({"kind": "numpy:ndarray"}, "not a lasersim.lesion.Lesion subclass"),
    ],
)
def test_bad_configs_are_config_errors_naming_the_key(config, match):
    with pytest.raises(ConfigError, match=match):
        lesion_from_config(config)


def test_a_user_class_registers_by_name_or_is_imported_by_module_path(tmp_path, monkeypatch):
    register_lesion("test_slab")(_Slab)
    try:
        slab = lesion_from_config({"kind": "test_slab", "depth": 1e-3})
        assert slab == _Slab(1e-3)
        with pytest.raises(ParameterError, match="already registered"):
            register_lesion("test_slab")(GaussianBowl)
    finally:
        del LESIONS["test_slab"]
    with pytest.raises(ParameterError, match="Lesion subclass"):
        register_lesion("not_a_lesion")(dict)
    (tmp_path / "user_lesion_mod.py").write_text(
        "from dataclasses import dataclass\nfrom lasersim.lesion import Lesion\n\n"
        "@dataclass(frozen=True)\nclass Pit(Lesion):\n    radius: float\n\n"
        "    def signed_distance(self, points):\n        import numpy as np\n"
        "        return self.radius - np.linalg.norm(points, axis=1)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        pit = lesion_from_config({"kind": "user_lesion_mod:Pit", "radius": 1e-3})
        assert lesion_class("user_lesion_mod:Pit") is type(pit)
        assert pit.signed_distance([[0.0, 0.0, -4e-4]])[0] == pytest.approx(6e-4)
    finally:
        sys.modules.pop("user_lesion_mod", None)


def test_field_samples_the_signed_distance_with_the_frame_offset():
    slab = _Slab(1e-3)
    offset = np.array([0.01, -0.02, 0.3])
    field = slab.field(offset - 2e-3, offset + 2e-3, 2.5e-4, offset=offset)
    points = offset + np.random.default_rng(0).uniform(-2e-3, 2e-3, (200, 3))
    np.testing.assert_allclose(field.value(points), points[:, 2] - offset[2] + 1e-3, rtol=0, atol=1e-15)
    # no offset: the tissue frame itself
    own = slab.field(np.full(3, -2e-3), np.full(3, 2e-3), 5e-4)
    np.testing.assert_allclose(own.values[0, 0], np.arange(9) * 5e-4 - 1e-3, rtol=0, atol=1e-15)
