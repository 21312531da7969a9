"""best_of and print_report, the helpers shared by the bench commands."""

import json

import pytest

from lasersim import ParameterError
from lasersim.benchmarking import best_of, format_figure, print_report


def test_best_of_calls_warmup_plus_repeats_and_returns_a_duration():
    calls = []
    seconds = best_of(lambda: calls.append(1), repeats=4, warmup=2)
    assert len(calls) == 6
    assert 0.0 <= seconds < 1.0
    with pytest.raises(ParameterError):
        best_of(lambda: None, repeats=0)
    with pytest.raises(ParameterError):
        best_of(lambda: None, warmup=-1)


def test_report_as_json_and_table(capsys):
    figures = {"n_points": 10, "rate_points_per_s": 12_345_678.9, "wall_ms": 0.123456, "name": "x"}
    print_report("demo", figures, as_json=True)
    assert json.loads(capsys.readouterr().out) == {"benchmark": "demo", **figures}
    print_report("demo", figures)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "lasersim bench demo"
    assert lines[2].split() == ["rate_points_per_s", "12,345,679"]
    assert lines[3].split() == ["wall_ms", "0.1235"]
    assert format_figure(float("nan")) == "nan"
