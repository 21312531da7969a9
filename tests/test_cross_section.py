"""Tests of lasersim.envs.cross_section: the numpy-drawn section inset."""

import numpy as np
import pytest

from lasersim.envs.cross_section import (
    AIR,
    BOUNDARY_LINE,
    PAD,
    SURFACE_LINE,
    depth_row,
    paste,
    section_inset,
)
from lasersim.envs.tissue_colours import OVERCUT_RGB
from lasersim.errors import ParameterError

H, W = 100, 200


def _is(image, colour):
    return (image == np.asarray(colour, np.uint8)).all(axis=-1)


def test_a_plane_boundary_is_drawn_at_its_row():
    x = np.linspace(-5e-3, 5e-3, 101)
    boundary = np.full_like(x, 1.2e-3)
    image = section_inset(x, np.zeros_like(x), boundary, depth_range_m=3e-3, size=(H, W))
    assert image.shape == (H, W, 3)
    want = PAD + 1.2 / 3 * (H - 1 - PAD)  # closed form of the row of 1.2 mm
    assert depth_row(1.2e-3, H, 3e-3) == pytest.approx(want)
    rows = [np.flatnonzero(_is(image[:, c], BOUNDARY_LINE)) for c in range(W)]
    assert all(r.tolist() == [round(want)] for r in rows)
    assert _is(image[:, 0], SURFACE_LINE)[PAD] and _is(image[: PAD, :], AIR).all()


def test_surface_and_overcut_regions():
    x = np.linspace(0.0, 1e-2, 201)
    surface = 2e-3 * np.exp(-((x - 5e-3) ** 2) / (2 * 1e-3**2))
    boundary = np.full_like(x, 1e-3)
    image = section_inset(x, surface, boundary, depth_range_m=3e-3, size=(H, W), pulse_x_m=5e-3)
    columns = np.linspace(x[0], x[-1], W)
    for c in (20, 100, 150):
        s = depth_row(np.interp(columns[c], x, surface), H, 3e-3)
        assert _is(image[:, c], SURFACE_LINE)[round(s)]
    overcut = _is(image, np.round(np.asarray(OVERCUT_RGB) * 255))
    deep = np.interp(columns, x, surface) > 1.15e-3  # the cut passed the boundary by >= 3 rows here
    assert overcut[:, deep].any(axis=0).all() and not overcut[:, np.interp(columns, x, surface) <= 1e-3].any()
    assert not overcut[: round(depth_row(1e-3, H, 3e-3))].any()  # never above the boundary


def test_a_missing_boundary_draws_no_line_and_bad_inputs_are_named():
    x = np.linspace(0, 1e-2, 11)
    image = section_inset(x, np.zeros(11), np.full(11, np.nan), depth_range_m=3e-3, size=(H, W))
    assert not _is(image, BOUNDARY_LINE).any()
    with pytest.raises(ParameterError):
        section_inset(x[::-1], np.zeros(11), np.zeros(11), depth_range_m=3e-3)
    with pytest.raises(ParameterError):
        section_inset(x, np.zeros(11), np.zeros(11), depth_range_m=0.0)
    frame = np.zeros((50, 60, 3), np.uint8)
    paste(frame, np.full((10, 20, 3), 7, np.uint8), 5, 5)
    assert (frame[5:15, 5:25] == 7).all() and (frame[4, 4:26] == 200).all()
    with pytest.raises(ParameterError, match="does not fit"):
        paste(frame, np.zeros((10, 20, 3), np.uint8), 45, 5)
