"""Shared pytest set-up: headless rendering and the default work cell.

MuJoCo picks its OpenGL backend once, when it is first imported, so ``MUJOCO_GL``
must be set before any test module imports mujoco.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402  (after MUJOCO_GL, see above)

from lasersim.envs.scene import build_scene  # noqa: E402


@pytest.fixture(scope="module")
def scene():
    """The default work cell, built once per test module."""
    return build_scene()


@pytest.fixture
def fresh(scene):
    """The module's work cell, reset to pristine before and after the test."""
    scene.reset()
    yield scene
    scene.reset()
