"""Shared pytest set-up: headless rendering, the work cells (UR5, Panda) and a vertical ray probe.

MuJoCo picks its OpenGL backend once, when it is first imported, so ``MUJOCO_GL``
must be set before any test module imports mujoco. Under CI (``CI`` set) hypothesis runs
derandomized, so a CI run is reproducible; locally it explores new examples every run.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402  (after MUJOCO_GL, see above)
from hypothesis import settings  # noqa: E402

from lasersim.envs.scene import SceneConfig, build_scene  # noqa: E402

settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(scope="module")
def scene():
    """The default work cell, built once per test module."""
    return build_scene()


@pytest.fixture(scope="module")
def panda():
    """The work cell with the Franka Panda, built once per test module."""
    return build_scene(SceneConfig(robot="panda"))


@pytest.fixture(scope="module", params=["ur5", "panda"])
def arm(request, scene, panda):
    """The work cell with each built-in arm in turn (the UR5's is :func:`scene`)."""
    return scene if request.param == "ur5" else panda


@pytest.fixture
def fresh(scene):
    """The module's work cell, reset to pristine before and after the test."""
    scene.reset()
    yield scene
    scene.reset()


def _ray_down(scene, x: float, y: float) -> float:
    """World z where a vertical ray at (x, y) meets the tissue geom (MuJoCo's collision geometry)."""
    groups = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
    groups[scene.model.geom_group[scene.tissue_geom_id]] = 1
    hit = np.array([-1], dtype=np.int32)
    start = np.array([x, y, scene.config.tissue_center[2] + 0.05])
    distance = mujoco.mj_ray(scene.model, scene.data, start, np.array([0.0, 0.0, -1.0]), groups, 1, -1, hit)
    assert hit[0] == scene.tissue_geom_id
    return float(start[2] - distance)


@pytest.fixture
def ray_down():
    """``ray_down(scene, x, y)``: the tissue height a vertical ray meets, independent of lasersim's readers."""
    return _ray_down
