"""Shared pytest set-up: headless rendering.

MuJoCo picks its OpenGL backend once, when it is first imported, so ``MUJOCO_GL``
must be set before any test module imports mujoco.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
