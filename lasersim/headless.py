"""Headless rendering by default: ``MUJOCO_GL=egl`` (Mesa's EGL) unless the user chose a backend.

MuJoCo and dm_control read ``MUJOCO_GL`` once, when they are first imported, so this is the
one place lasersim sets it, and the two ways into MuJoCo import it first:
:mod:`lasersim.envs` (its ``__init__``) and :mod:`lasersim.planners.beam_ik` (mink). A value
already in the environment is kept (``setdefault``).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
