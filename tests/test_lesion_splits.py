"""Lesion splits: the committed test manifest loads and covers every generator; train draws by seed."""

import json

import numpy as np
import pytest

from lasersim.errors import ConfigError, ParameterError
from lasersim.lesion import lesion_from_config
from lasersim.lesion_generators import sample_config
from lasersim.lesion_splits import (
    SPLIT_GENERATORS,
    TEST_MANIFEST,
    _train_draw,
    draw_manifest,
    main,
    read_manifest,
    split_lesions,
    train_config,
    train_generator,
)


def test_manifest_has_24_named_lesions_covering_every_generator():
    entries = read_manifest()
    assert len(entries) == 24 and len({e["name"] for e in entries}) == 24
    assert {e["generator"] for e in entries} == set(SPLIT_GENERATORS)
    for entry in entries:
        lesion_from_config(entry["lesion"])  # loads (values not used: the test split tunes nothing)


def test_manifest_is_the_documented_draw():
    # The committed file is the draw of the documented stream; a generator change shows up here,
    # and the fix is a deliberate redraw, never a silent one.
    assert json.loads(TEST_MANIFEST.read_text()) == json.loads(json.dumps(draw_manifest()))


def test_writer_refuses_an_existing_file(tmp_path):
    path = tmp_path / "m.json"
    assert main(["--write", str(path)]) == 0
    with pytest.raises(SystemExit, match="fixed"):
        main(["--write", str(path)])


def test_train_split_is_seeded_and_disjoint_from_test():
    assert train_config(3) == train_config(3)
    train = [json.dumps(train_config(s)) for s in range(30)]
    assert len(set(train)) == 30
    assert not set(train) & {json.dumps(e["lesion"]) for e in read_manifest()}
    assert {json.loads(t)["kind"] for t in train} >= {"gaussian_bowl", "near_critical", "blob"}
    names = [name for name, _ in split_lesions("train", 2, seed=5)]
    assert names == ["train_5", "train_6"]


def test_a_train_lesions_generator_is_the_one_its_config_comes_from():
    """train_generator(s) draws configs of train_config(s)'s kind; the first 30 cover every generator."""
    kinds = {name: sample_config(name, np.random.default_rng(0))["kind"] for name in SPLIT_GENERATORS}
    assert len(set(kinds.values())) == len(kinds)  # a kind names its generator
    generators = [train_generator(s) for s in range(30)]
    assert [kinds[g] for g in generators] == [train_config(s)["kind"] for s in range(30)]
    assert set(generators) == set(SPLIT_GENERATORS)


def test_bad_split_and_manifest_are_named_errors(tmp_path):
    with pytest.raises(ConfigError, match="split"):
        split_lesions("validation")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"lesions": [{"name": "x"}]}))
    with pytest.raises(ConfigError, match="name, generator, lesion"):
        read_manifest(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        read_manifest(tmp_path / "missing.json")


@pytest.mark.parametrize("seed", [1.5, True, "3", -1])
def test_a_train_seed_must_be_an_integer_at_least_zero(seed):
    for draw in (train_generator, train_config):
        with pytest.raises(ParameterError, match="train lesion seed must be an integer >= 0"):
            draw(seed)


def test_train_config_returns_a_fresh_copy_of_the_same_draw():
    first = train_config(11)
    first["kind"] = "changed"  # a caller's edit does not reach the kept draw
    again = train_config(11)
    assert again["kind"] != "changed"
    assert json.dumps(again) == json.dumps(sample_config(*_train_draw(11)))  # the draw itself, bit for bit
    with pytest.raises(ParameterError, match="train lesion seed"):
        train_config(11.0)  # a float equal to a kept seed is still refused
