"""JSON Lines logs: rows appended whole or not at all, read back strictly, every failure a named error."""

import json
import os
import subprocess
import sys

import pytest

from lasersim.errors import ConfigError, DataFormatError
from lasersim.json_file import MAX_BYTES
from lasersim.json_lines import KINDS, append_json_line, check_log, read_json_lines


def test_rows_round_trip_one_whole_line_each(tmp_path):
    log = tmp_path / "log.jsonl"
    rows = [{"lesion": "bowl_0", "completeness": [0.5, 1.0]}, {"lesion": "train_7", "n": 3, "ok": None}, {}]
    for row in rows:
        append_json_line(log, row)
    text = log.read_text(encoding="utf-8")
    assert text.endswith("\n") and [json.loads(line) for line in text.splitlines()] == rows
    assert read_json_lines(log) == rows
    assert os.listdir(tmp_path) == ["log.jsonl"]  # no staging file left behind


def test_a_new_log_gets_ordinary_permissions_and_an_old_one_keeps_its_own(tmp_path):
    log = tmp_path / "log.jsonl"
    append_json_line(log, {"a": 1})
    umask = os.umask(0)
    os.umask(umask)
    assert log.stat().st_mode & 0o777 == 0o666 & ~umask
    log.chmod(0o600)
    append_json_line(log, {"a": 2})
    assert log.stat().st_mode & 0o777 == 0o600


def test_a_log_with_a_torn_last_line_is_neither_appended_to_nor_passed_as_appendable(tmp_path):
    log = tmp_path / "log.jsonl"
    log.write_text('{"a": 1}\n{"a": ', encoding="utf-8")
    with pytest.raises(DataFormatError, match="whole line"):
        check_log(log)
    with pytest.raises(DataFormatError, match="whole line"):
        append_json_line(log, {"a": 2})
    assert log.read_text(encoding="utf-8") == '{"a": 1}\n{"a": '


@pytest.mark.parametrize("row, needle", [({"x": float("nan")}, "not JSON"), ({"x": object()}, "not JSON"),
                                         ({"x": float("inf")}, "not JSON")])
def test_a_row_that_is_not_json_leaves_the_log_as_it_was(tmp_path, row, needle):
    log = tmp_path / "log.jsonl"
    append_json_line(log, {"a": 1})
    with pytest.raises(ConfigError, match=needle):
        append_json_line(log, row)
    assert log.read_text(encoding="utf-8") == '{"a": 1}\n'


def test_a_failed_or_short_write_leaves_the_log_as_it_was(tmp_path, monkeypatch):
    log = tmp_path / "log.jsonl"
    append_json_line(log, {"a": 1})
    real_write = os.write

    def full(fd, data):
        raise OSError(28, "No space left on device")

    def short(fd, data):  # the disk fills half-way through the line
        return real_write(fd, data[:len(data) // 2])

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(ConfigError, match="cannot write log .*No space left"):
        append_json_line(log, {"a": 2})
    assert log.read_text(encoding="utf-8") == '{"a": 1}\n'
    monkeypatch.setattr(os, "write", short)
    with pytest.raises(ConfigError, match="only 4 of 9 bytes"):
        append_json_line(log, {"a": 2})
    monkeypatch.undo()
    assert log.read_text(encoding="utf-8") == '{"a": 1}\n' and os.listdir(tmp_path) == ["log.jsonl"]
    append_json_line(log, {"a": 3})
    assert read_json_lines(log) == [{"a": 1}, {"a": 3}]


def test_runs_sharing_a_log_keep_every_row(tmp_path):
    log = tmp_path / "log.jsonl"
    script = ("import sys\nfrom lasersim.json_lines import append_json_line\n"
              "for i in range(200):\n    append_json_line(sys.argv[1], {'run': sys.argv[2], 'i': i, 'pad': 'x' * 500})\n")
    runs = [subprocess.Popen([sys.executable, "-c", script, str(log), name]) for name in "ab"]
    assert [run.wait(timeout=120) for run in runs] == [0, 0]
    rows = read_json_lines(log, schema={"run": "string", "i": "number"})
    for name in "ab":
        assert [row["i"] for row in rows if row["run"] == name] == list(range(200))


def test_a_symlinked_log_is_appended_through_its_link(tmp_path):
    target, link = tmp_path / "real.jsonl", tmp_path / "link.jsonl"
    append_json_line(target, {"a": 1})
    link.symlink_to(target)
    append_json_line(link, {"a": 2})
    assert link.is_symlink() and read_json_lines(target) == [{"a": 1}, {"a": 2}]


def test_a_log_in_a_missing_or_read_only_folder_is_refused_before_the_work(tmp_path):
    with pytest.raises(ConfigError, match="missing or not writable"):
        check_log(tmp_path / "nowhere" / "log.jsonl")
    with pytest.raises(ConfigError, match="cannot write"):
        append_json_line(tmp_path / "nowhere" / "log.jsonl", {"a": 1})
    check_log(tmp_path / "log.jsonl")  # a new log in a writable folder
    if os.geteuid() != 0:  # root writes anywhere
        tmp_path.chmod(0o500)
        try:
            with pytest.raises(ConfigError, match="not writable"):
                check_log(tmp_path / "log.jsonl")
        finally:
            tmp_path.chmod(0o700)


@pytest.mark.parametrize("text, error, needle", [
    ('{"a": 1}\n[1, 2]\n', DataFormatError, "line 2 is not a JSON object"),
    ('{"a": 1}\n{"a": NaN}\n', ConfigError, "line 2: NaN"),
    ('{"a": 1}\n\n', ConfigError, "line 2 is not valid JSON"),
    ('{"a": 1}\n{"b": 2}\n', DataFormatError, "line 2 has no 'a'"),
    ('{"a": 1}\n{"a": "1"}\n', DataFormatError, "line 2: 'a' must be a finite number, got '1'"),
    ('{"a": 1}\n{"a": true}\n', DataFormatError, "line 2: 'a' must be a finite number, got True"),
    ('{"a": 1}\n{"a": [1]}\n', DataFormatError, "line 2: 'a' must be a finite number"),
    ("", DataFormatError, "no rows"),
])
def test_malformed_logs_are_named_errors_with_their_line(tmp_path, text, error, needle):
    log = tmp_path / "log.jsonl"
    log.write_text(text, encoding="utf-8")
    with pytest.raises(error, match=needle):
        read_json_lines(log, schema={"a": "number"})


def test_missing_oversized_and_non_utf8_lines_are_named_errors(tmp_path):
    with pytest.raises(ConfigError, match="bounds log .* does not exist"):
        read_json_lines(tmp_path / "missing.jsonl", "bounds log")
    big = tmp_path / "big.jsonl"
    big.write_bytes(b"{}\n" * (MAX_BYTES // 3 + 1))  # a long log of short lines is fine, and takes more
    append_json_line(big, {"a": 1})
    assert len(read_json_lines(big)) == MAX_BYTES // 3 + 2
    long = tmp_path / "long.jsonl"
    long.write_bytes(b'{}\n{"a": "' + b"x" * MAX_BYTES + b'"}\n')
    with pytest.raises(ConfigError, match="line 2 is longer than"):
        read_json_lines(long)
    latin = tmp_path / "latin.jsonl"
    latin.write_bytes('{"a": "caf\xe9"}\n'.encode("latin-1"))
    with pytest.raises(DataFormatError, match="line 1 is not UTF-8"):
        read_json_lines(latin)


def test_a_schema_names_only_known_kinds():
    with pytest.raises(ValueError, match="unknown field kind 'float'"):
        read_json_lines("unused.jsonl", schema={"a": "float"})
    assert set(KINDS) == {"number", "string", "bool", "any"}
