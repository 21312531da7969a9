"""``lasersim lesions`` writes one PNG per lesion, a gallery and a summary, whole or not at all."""

import json
import subprocess
import sys

import numpy as np


def run(*args):
    return subprocess.run([sys.executable, "-m", "lasersim.cli", "lesions", *args], capture_output=True, text=True,
                          timeout=600)


def test_lesions_command_writes_the_files(tmp_path):
    out = tmp_path / "lesions"
    result = run("--split", "train", "--count", "2", "--seed", "4", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["gallery.png", "lesions.json", "train_4.png", "train_5.png"]
    summary = json.loads((out / "lesions.json").read_text())
    assert [s["name"] for s in summary] == ["train_4", "train_5"]
    assert all(np.isfinite(s["target_mm3"]) and s["target_mm3"] > 0 for s in summary)
    assert (out / "gallery.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_out_that_is_a_file_fails_in_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "file"
    out.write_text("x")
    result = run("--split", "train", "--count", "1", "--out", str(out))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert out.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) == ["file"]
