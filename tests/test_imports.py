"""Imports without side effects, each in a fresh interpreter: what a module loads, MUJOCO_GL, the env registration."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("gymnasium", "dm_control", "mink", "mujoco")
ROOT = Path(__file__).resolve().parents[1]


def _run(code: str, **env: str) -> dict:
    """Run ``code`` in a fresh interpreter; it prints one JSON object, returned here."""
    environment = {key: value for key, value in os.environ.items() if key != "MUJOCO_GL"}
    environment.update(env)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environment,
                          timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


LOADED = f"import json, os, sys; print(json.dumps({{'loaded': [m for m in {HEAVY!r} if m in sys.modules], " \
         "'gl': os.environ.get('MUJOCO_GL')}))"


def test_the_core_and_the_planners_load_no_simulator():
    for module in ("lasersim", "lasersim.planners", "lasersim.policy_registry"):
        assert _run(f"import {module}\n{LOADED}") == {"loaded": [], "gl": None}


def test_beam_ik_is_imported_on_first_use_with_headless_gl():
    result = _run(f"import lasersim.planners\nlasersim.planners.BeamIK\n{LOADED}")
    assert {"mink", "mujoco"} <= set(result["loaded"]) and result["gl"] == "egl"
    assert "dm_control" not in result["loaded"] and "gymnasium" not in result["loaded"]


def test_a_chosen_gl_backend_is_kept():
    assert _run(f"import lasersim.planners.beam_ik\n{LOADED}", MUJOCO_GL="osmesa")["gl"] == "osmesa"


def test_the_scene_loads_no_dm_control():
    result = _run(f"import lasersim.envs.scene\n{LOADED}")
    assert "dm_control" not in result["loaded"] and "mujoco" in result["loaded"] and result["gl"] == "egl"


def test_the_dm_env_is_imported_on_first_use():
    result = _run(f"import lasersim.envs\nlasersim.envs.make_dm_env\n{LOADED}")
    assert "dm_control" in result["loaded"]


@pytest.mark.parametrize("env_id", ["lasersim/LaserAblation-v0", "lasersim.envs:lasersim/LaserAblation-v0"])
def test_the_registration_works_as_documented(env_id):
    prefix = "import lasersim.envs\n" if env_id.startswith("lasersim/") else ""
    code = (f"{prefix}import gymnasium, json\nenv = gymnasium.make({env_id!r}, arm='kinematic')\n"
            "print(json.dumps({'pulses': env.unwrapped.n_pulses, 'limit': env.spec.max_episode_steps}))")
    assert _run(code) == {"pulses": 36, "limit": 1000}


def test_mujoco_gl_is_set_in_exactly_one_place():
    setters = [path.relative_to(ROOT).as_posix() for folder in ("lasersim", "envs", "planners")
               for path in sorted((ROOT / folder).rglob("*.py")) if '"MUJOCO_GL", ' in path.read_text()]
    assert setters == ["lasersim/headless.py"]
