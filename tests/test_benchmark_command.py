"""Tests of ``lasersim benchmark`` (lasersim.envs.benchmark_command): a failing episode, and bad input."""

from __future__ import annotations

import json

import pytest

from lasersim.cli import main
from lasersim.envs.benchmark_command import OUTPUTS

FAILING_POLICY = '''
from lasersim.perpendicular_policy import PerpendicularPolicy


class FailsOnSecondPulse(PerpendicularPolicy):
    name = "fails_on_second_pulse"

    def reset(self, seed=None):
        self.pulses = 0

    def act(self, view):
        self.pulses += 1
        if self.pulses == 2:
            raise RuntimeError("refusing the second pulse")
        return super().act(view)
'''
QUICK = ["--split", "train", "--lesions", "train_1", "--seeds", "2", "--budget-factor", "0.15"]


def test_a_failing_policy_is_reported_and_loses_no_other_episode(tmp_path, monkeypatch, capsys):
    (tmp_path / "failing_policy.py").write_text(FAILING_POLICY)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))  # the spawned workers import it by name too
    out = tmp_path / "run"
    code = main(["benchmark", *QUICK, "--policy", "raster_perpendicular", "--policy",
                 "failing_policy:FailsOnSecondPulse", "--workers", "2", "--out", str(out), "--json"])
    assert code == 1  # an episode failed; everything else is written
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUTS)
    results = json.loads((out / "results.json").read_text())
    episodes = results["episodes"]
    assert [(e["policy"], e["seed"]) for e in episodes] == [
        (p, k) for p in ("raster_perpendicular", "failing_policy:FailsOnSecondPulse") for k in (0, 1)]
    good, bad = episodes[:2], episodes[2:]
    assert all(e["status"] == "ok" and e["n_pulses"] >= 2 for e in good)
    assert all(e["error"] == {"type": "RuntimeError", "message": "refusing the second pulse"} for e in bad)
    summary = results["summary"]
    assert summary["failing_policy:FailsOnSecondPulse"]["failed"] == 2
    completeness = sorted(e["completeness"] for e in good)
    assert summary["raster_perpendicular"]["metrics"]["completeness"]["median"] == pytest.approx(
        sum(completeness) / 2)
    printed = json.loads(capsys.readouterr().out)
    assert printed["failed"] == 2 and printed["summary"] == summary
    table = (out / "table.md").read_text()
    assert "| `failing_policy:FailsOnSecondPulse` | - |" in table and "| 2 / 2 |" in table


@pytest.mark.parametrize("change, message", [
    ({"--policy": "no_such_policy"}, "unknown policy"),
    ({"--lesions": "blob_0"}, "not a lesion of the train split"),
    ({"--backend": "slurm"}, "--backend"),
    ({"--workers": "0"}, "--workers"),
    ({"--seeds": "0"}, "--seeds"),
    ({"--seeds": "1000000000"}, "--seeds"),
    ({"--budget-factor": "inf"}, "--budget-factor"),
    ({"--ray-address": "auto"}, "--ray-address"),
    ({"--split": "validation"}, "--split"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, change, message):
    options = {"--split": "train", "--lesions": "train_1", "--seeds": "1", "--policy": "raster_perpendicular",
               "--backend": "local", "--workers": "1", **change}
    argv = ["benchmark"] + [item for key, value in options.items() for item in (key, value)]
    out = tmp_path / "run"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_out_exits_2_and_writes_nothing(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["benchmark", *QUICK, "--policy", "raster_perpendicular", "--out", str(blocker / "run")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
