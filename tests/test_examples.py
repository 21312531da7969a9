"""Every script in docs/examples/ runs to its end in a fresh interpreter (exit 0, no traceback)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "docs" / "examples").glob("*.py"))


def test_there_are_examples():
    assert EXAMPLES


@pytest.mark.parametrize("script", EXAMPLES, ids=[path.name for path in EXAMPLES])
def test_the_example_runs(script, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(script.parent)}
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, env=env,
                          timeout=900)
    assert done.returncode == 0, f"{script.name} failed:\n{done.stderr[-4000:]}"
    assert "Traceback" not in done.stderr
