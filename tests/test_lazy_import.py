"""Tests of lasersim.lazy_import."""

from __future__ import annotations

import subprocess
import sys

import pytest

from lasersim.lazy_import import lazy_module


def test_lazy_module_is_the_imported_module_and_fails_like_an_import():
    assert lazy_module("lasersim.field_kernel") is sys.modules["lasersim.field_kernel"]
    with pytest.raises(ModuleNotFoundError):
        lazy_module("lasersim.no_such_module")


def test_importing_the_package_and_its_envs_does_not_load_numba():
    code = "import sys, lasersim, lasersim.envs, lasersim.tissue, lasersim.resection_metrics; print('numba' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "False"
