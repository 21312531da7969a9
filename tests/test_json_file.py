"""The strict JSON reader: what Python's json module accepts or crashes on, refused as a ConfigError."""

import json

import pytest

from lasersim.errors import ConfigError
from lasersim.json_file import MAX_BYTES, MAX_DEPTH, load_json, parse_json


def test_ordinary_json_round_trips():
    value = {"a": [1, 2.5, None, True, {"b": "c"}], "n": -123456789012345678}
    assert parse_json(json.dumps(value), "x") == value


@pytest.mark.parametrize("text, needle", [
    ("1" * 5000, "5000 digits"),
    ("[" * 100000 + "]" * 100000, f"deeper than {MAX_DEPTH}"),
    ("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), "deeper"),
    ('{"a": NaN}', "NaN"),
    ('[-Infinity]', "-Infinity"),
    ("1e400", "overflows"),
    ("{", "not valid JSON"),
])
def test_hostile_text_is_a_config_error(text, needle):
    with pytest.raises(ConfigError, match=needle):
        parse_json(text, "source")
    assert parse_json("[" * MAX_DEPTH + "]" * MAX_DEPTH, "ok") is not None  # the limit itself is accepted


def test_files_not_utf8_too_large_or_missing(tmp_path):
    (tmp_path / "latin1.json").write_bytes('{"laser": "caf\xe9"}'.encode("latin-1"))
    with pytest.raises(ConfigError, match=r"latin1.json is not UTF-8 text \(byte 14\)"):
        load_json(tmp_path / "latin1.json", "episode config")
    (tmp_path / "big.json").write_bytes(b" " * MAX_BYTES + b"{}")
    with pytest.raises(ConfigError, match="larger than"):
        load_json(tmp_path / "big.json")
    with pytest.raises(ConfigError, match="cannot read"):
        load_json(tmp_path / "missing.json")
    (tmp_path / "ok.json").write_text('{"eps": 6e-4}')
    assert load_json(tmp_path / "ok.json") == {"eps": 6e-4}
