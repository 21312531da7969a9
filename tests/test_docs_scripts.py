"""The docs/*.py measurement scripts' command lines: bad arguments one line and exit 2, logs whole lines.

docs/resect_diagnosis.py, docs/resect_measurements.py and docs/superposition_bounds.py are scripts,
not modules of the package: each is imported from its file here and its ``main(argv)`` called; one
case each also runs as ``python docs/NAME.py`` to see the exit code and stderr a shell sees.
"""

from __future__ import annotations

import importlib.util
import json
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import lasersim.planners.superposition_optimum as superposition_optimum
from lasersim.signals import Interrupted

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(f"docs_{name}", DOCS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def diagnosis():
    return _script("resect_diagnosis")


@pytest.fixture(scope="module")
def measurements():
    return _script("resect_measurements")


@pytest.fixture(scope="module")
def bounds():
    return _script("superposition_bounds")


def _fails(script, argv, capsys, needle: str) -> None:
    """``argv`` ends in exit code 2 with one line on stderr naming ``needle`` (argparse's usage line aside)."""
    try:
        code = script.main(argv)
    except SystemExit as exc:  # argparse's own error: the usage, then one line
        code = exc.code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line and not line.startswith(("usage:", " "))]
    assert code == 2 and len(lines) == 1 and needle in lines[0] and "Traceback" not in err, err


@pytest.mark.parametrize("argv, needle", [
    (["{", "train_1"], "SETTINGS_JSON is not valid JSON"),
    (["[]", "train_1"], "object of field names"),
    (['{"pich": 2e-4}', "train_1"], "unknown resect setting 'pich'"),
    (['{"pitch": "0.2"}', "train_1"], "pitch must be a finite number"),
    (['{"iterations": 2.5}', "train_1"], "iterations must be an int"),
    (["{}", "train_1", "nosuch"], "lesion 'nosuch'"),
    (["--sigma-scale", "x", "{}", "train_1"], "invalid float value: 'x'"),
    (["--sigma-scale", "nan", "{}", "train_1"], "--sigma-scale must be finite"),
    (["--sigma-scale", "-1", "{}", "train_1"], "--sigma-scale must be > 0"),
    (["--sigma-scale", "1e300", "{}", "train_1"], "--sigma-scale must be at most 10, got 1e+300"),
    (["{}"], "required: LESION"),
])
def test_resect_diagnosis_refuses_bad_arguments_before_any_episode(diagnosis, capsys, monkeypatch, argv, needle):
    monkeypatch.setattr(diagnosis, "diagnose", lambda *args: pytest.fail("an episode ran"))
    _fails(diagnosis, argv, capsys, needle)


@pytest.mark.parametrize("variable", ["RANDOMISED", "SIGMA_SCALE"])
def test_resect_diagnosis_refuses_its_old_environment_variables(diagnosis, capsys, monkeypatch, variable):
    monkeypatch.setattr(diagnosis, "diagnose", lambda *args: pytest.fail("an episode ran"))
    monkeypatch.setenv(variable, "1")
    _fails(diagnosis, ["{}", "train_1"], capsys, f"{variable} is no longer read")


def test_resect_diagnosis_names_the_stall_rule_where_it_ended_a_pass(diagnosis, capsys):
    """Randomised train_5: the stall rule ends the plan (ResectionPlanner.stalled's verdict, not a copy)."""
    assert diagnosis.main(["--randomised", "{}", "train_5"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("== train_5: completeness")
    plan = next(line for line in out.splitlines() if line.strip().startswith("plan "))
    assert "ended: stall rule (pointing" in plan
    assert "fresh plan on the final surface" in out


@pytest.mark.parametrize("argv, needle", [
    (["run", "x.jsonl", "val"], "invalid choice: 'val'"),
    (["run", "x.jsonl", "test", "5"], "FIRST and LAST go together"),
    (["run", "x.jsonl", "test", "5", "3"], "0 <= FIRST < LAST <= 24, got 5..3"),
    (["run", "x.jsonl", "test", "0", "25"], "got 0..25"),
    (["run", "x.jsonl", "train", "0", "1", "abc"], "invalid float value: 'abc'"),
    (["run", "x.jsonl", "train", "0", "1", "inf"], "PITCH_MM must be finite"),
    (["run", "x.jsonl", "train", "0", "1", "0.4", "0"], "STRIDE must be an integer >= 1"),
    (["run", "nowhere/x.jsonl", "train", "0", "1"], "missing or not writable"),
    (["convergence", "x.jsonl", "terraced_4,nosuch", "0.4", "2"], "lesion 'nosuch'"),
    (["convergence", "x.jsonl", "terraced_4", "0.4,y", "2"], "comma-separated list of floats"),
    (["convergence", "x.jsonl", "terraced_4", "-0.4", "2"], "PITCH_MM must be > 0"),
    (["convergence", "x.jsonl", "terraced_4", "0.4", "2.5"], "comma-separated list of ints"),
    (["table", "missing.jsonl", "missing.jsonl"], "bounds log missing.jsonl does not exist"),
    ([], "required: command"),
])
def test_superposition_bounds_refuses_bad_arguments_before_any_programme(bounds, capsys, monkeypatch, tmp_path,
                                                                          argv, needle):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(superposition_optimum, "grid_superposition_bounds", lambda *a, **k: pytest.fail("solved"))
    _fails(bounds, argv, capsys, needle)
    assert not (tmp_path / "x.jsonl").exists()


def _fake_bounds(calls: list, stop_at: int | None = None, error: BaseException | None = None):
    """A stand-in for grid_superposition_bounds: completeness = the call's number / 10 at each budget."""
    def solve(grid, beam, *, budgets, **options):
        calls.append(options)
        if len(calls) == stop_at:
            raise error
        return [SimpleNamespace(completeness=len(calls) / 10, overcut_fraction=b, credit=0.0,
                                amplitudes=np.ones(2), size=(1, 2, 3)) for b in budgets]
    return solve


def test_superposition_bounds_run_appends_a_whole_line_per_lesion(bounds, monkeypatch, tmp_path):
    log, calls = tmp_path / "bounds.jsonl", []
    monkeypatch.setattr(superposition_optimum, "grid_superposition_bounds", _fake_bounds(calls))
    assert bounds.main(["run", str(log), "test", "18", "20", "0.3", "3"]) == 0
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert [r["lesion"] for r in rows] == ["terraced_4", "near_critical_0"]
    assert [r["completeness"][0] for r in rows] == [0.1, 0.2] and all(len(r["budgets"]) == 6 for r in rows)
    assert calls[0] == {"pitch": 0.3e-3, "stride": 3, "min_reach": bounds.MIN_REACH}
    assert rows[0]["target_mm3"] > 0.0 and rows[0]["pitch_mm"] == 0.3 and rows[0]["stride"] == 3


@pytest.mark.parametrize("error, code", [(Interrupted(signal.SIGTERM), 143), (KeyboardInterrupt(), 130)])
def test_an_interrupted_run_keeps_the_lesions_it_finished_whole(bounds, monkeypatch, tmp_path, capsys, error, code):
    log, calls = tmp_path / "bounds.jsonl", []
    monkeypatch.setattr(superposition_optimum, "grid_superposition_bounds", _fake_bounds(calls, 2, error))
    assert bounds.main(["run", str(log), "train", "0", "3"]) == code
    assert "interrupted by" in capsys.readouterr().err
    assert [json.loads(line)["lesion"] for line in log.read_text().splitlines()] == ["train_0"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bounds.jsonl"]


def test_a_log_with_a_torn_line_is_refused_before_the_first_programme(bounds, monkeypatch, tmp_path, capsys):
    log, calls = tmp_path / "bounds.jsonl", []
    log.write_text('{"lesion": "train_0"}\n{"lesi')
    monkeypatch.setattr(superposition_optimum, "grid_superposition_bounds", _fake_bounds(calls))
    _fails(bounds, ["convergence", str(log), "train_0", "0.4", "2"], capsys, "does not end with a whole line")
    assert calls == [] and log.read_text() == '{"lesion": "train_0"}\n{"lesi'


def test_superposition_bounds_table_prints_nothing_from_a_malformed_log(bounds, tmp_path, capsys):
    train = tmp_path / "train.jsonl"
    train.write_text(json.dumps({"lesion": "train_0", "family": "bowl", "completeness": [0.1, 0.2]}) + "\n")
    _fails(bounds, ["table", str(DOCS / "superposition_bounds_test.jsonl"), str(train)], capsys, "2 bounds, wanted 5")
    assert capsys.readouterr().out == ""  # not the test table before the error
    train.write_text(json.dumps({"lesion": "train_0", "family": ["bowl"], "completeness": [0.1] * 5}) + "\n")
    _fails(bounds, ["table", str(DOCS / "superposition_bounds_test.jsonl"), str(train)], capsys,
           "line 1: 'family' must be a string")


def _row(**changes) -> dict:
    row = {"lesion": "bowl_0", "policy": "resect", "spec": "resect", "randomized": True, "completeness": 0.9,
           "overcut_mm3": 0.1, "overcut_fraction": 0.01, "surface_rmse_mm": 0.05, "critical_mm3": 0.0,
           "n_pulses": 12, "plan_ms_median": 3.0}
    return {**row, **changes}


@pytest.mark.parametrize("argv, needle", [
    (["run", "x.jsonl", "nosuch"], "lesion 'nosuch'"),
    (["run", "nowhere/x.jsonl", "train_1"], "missing or not writable"),
    (["train", "x.jsonl", "{}", "3", "1"], "0 <= FIRST < LAST, got 3..1"),
    (["train", "x.jsonl", '{"bogus": 1}', "0", "1"], "unknown resect setting 'bogus'"),
    (["train", "x.jsonl", "{}", "0", "1", "closed"], "got 'closed'"),
    (["train", "x.jsonl", "{}", "a", "1"], "invalid int value: 'a'"),
    (["table", "missing.jsonl"], "log missing.jsonl does not exist"),
    (["figure", "missing.jsonl", "out.png"], "does not exist"),
    (["figure", "x.jsonl", "out.jpg"], "must end with .png"),
])
def test_resect_measurements_refuses_bad_arguments_before_any_episode(measurements, capsys, monkeypatch, tmp_path,
                                                                      argv, needle):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(measurements, "_timed_episode", lambda *args: pytest.fail("an episode ran"))
    _fails(measurements, argv, capsys, needle)
    assert not (tmp_path / "x.jsonl").exists() and not (tmp_path / "out.png").exists()


def test_resect_measurements_table_names_the_malformed_row_and_prints_nothing(measurements, tmp_path, capsys):
    log = tmp_path / "log.jsonl"
    good = _row()
    bad = {key: value for key, value in _row().items() if key != "n_pulses"}
    log.write_text(json.dumps(good) + "\n" + json.dumps(bad) + "\n")
    _fails(measurements, ["table", str(log)], capsys, "line 2 has no 'n_pulses'")
    assert capsys.readouterr().out == ""
    for key, value, needle in (("completeness", "high", "'completeness' must be a finite number"),
                               ("randomized", "no", "'randomized' must be true or false"),
                               ("lesion", ["a"], "'lesion' must be a string")):
        log.write_text(json.dumps(good) + "\n" + json.dumps(_row(**{key: value})) + "\n")
        for argv in (["table", str(log)], ["figure", str(log), str(tmp_path / "out.png")]):
            _fails(measurements, argv, capsys, f"line 2: {needle}")
    assert capsys.readouterr().out == "" and not (tmp_path / "out.png").exists()
    log.write_text(json.dumps(good) + "\n")
    assert measurements.main(["table", str(log)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "| bowl_0 | on | resect | 0.900 | 0.10 | 0.0100 | 0.050 | 0.0000 | 12 | 3.0 |"


def test_resect_measurements_figure_is_written_whole_or_not_at_all(measurements, tmp_path, monkeypatch):
    import matplotlib.figure

    log, png = tmp_path / "log.jsonl", tmp_path / "tradeoff.png"
    log.write_text("".join(json.dumps(_row(spec=spec, overcut_fraction=f)) + "\n"
                           for spec, f in (("resect", 0.01), ("resect:0.1", 0.002), ("resect_open", 0.03))))
    assert measurements.main(["figure", str(log), str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    png.write_bytes(b"the old figure")

    def torn(self, handle, **options):
        handle.write(b"\x89PNG half a figure")
        raise RuntimeError("the renderer died")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", torn)
    with pytest.raises(RuntimeError, match="renderer died"):
        measurements.main(["figure", str(log), str(png)])
    assert png.read_bytes() == b"the old figure" and sorted(p.name for p in tmp_path.iterdir()) == [
        "log.jsonl", "tradeoff.png"]


def test_resect_measurements_train_appends_one_whole_row_per_episode(measurements, tmp_path):
    log = tmp_path / "sweep.jsonl"
    assert measurements.main(["train", str(log), '{"overcut_budget": 0.0}', "5", "6"]) == 0
    (row,) = [json.loads(line) for line in log.read_text().splitlines()]
    assert row["lesion"] == "train_5" and row["spec"] == "resect" and row["settings"] == {"overcut_budget": 0.0}
    assert 0.0 < row["completeness"] <= 1.0 and row["plan_ms_median"] > 0.0


@pytest.mark.parametrize("script, argv, needle", [
    ("resect_diagnosis", ["{", "train_1"], "resect_diagnosis.py: error: SETTINGS_JSON is not valid JSON"),
    ("superposition_bounds", ["run", "x.jsonl", "test", "0", "99"], "superposition_bounds.py run: error: lesions"),
    ("resect_measurements", ["table", "missing.jsonl"], "resect_measurements.py table: error: log missing.jsonl"),
])
def test_as_a_script_a_bad_argument_is_one_line_and_exit_2(tmp_path, script, argv, needle):
    done = subprocess.run([sys.executable, str(DOCS / f"{script}.py"), *argv], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)
    assert done.returncode == 2 and done.stderr.splitlines() == [done.stderr.strip()], done.stderr
    assert done.stderr.startswith(needle) and done.stdout == ""
