"""lasersim.stream_normals against numpy's own seeded streams, bit for bit."""

import numpy as np
import pytest

from lasersim.stream_normals import _pcg64_seeds, pcg64_state, stream_normals


@pytest.mark.parametrize("width", [1, 3, 4, 6])
def test_the_compiled_seeds_are_seed_sequence_states(width):
    rng = np.random.default_rng(width)
    words = rng.integers(0, 2**32, (40, width), dtype=np.uint64).astype(np.uint32)
    words[0], words[1] = 0, 2**32 - 1  # the extreme words
    expected = np.array([np.random.SeedSequence(row).generate_state(4, np.uint64) for row in words])
    np.testing.assert_array_equal(_pcg64_seeds(words), expected)


def test_the_pcg64_state_is_numpys_seeding():
    for words in ([0, 2, 0], [7, 2, 31], [2**32 - 1, 2, 2**32 - 1]):
        sequence = np.random.SeedSequence(np.array(words, dtype=np.uint32))
        assert pcg64_state(sequence.generate_state(4, np.uint64).tolist()) == np.random.PCG64(sequence).state


@pytest.mark.parametrize("seed, first", [(0, 0), (5, 64), (2**32 - 1, 2**32 - 8), (2**40, 3), (2**64 + 1, 0)])
def test_the_normals_are_those_of_default_rng_streams(seed, first):
    count = 8
    normals = stream_normals(seed, 2, first, count, 5)
    assert len(normals) == count
    for i, values in enumerate(normals):  # a seed of 2^32 or more takes numpy's own streams (this checks the dispatch)
        np.testing.assert_array_equal(values, np.random.default_rng([seed, 2, first + i]).standard_normal(5))
    assert stream_normals(seed, 2, first, 0, 5) == []


def test_a_block_crossing_2_to_the_32_is_numpys_too():
    normals = stream_normals(3, 2, 2**32 - 2, 4, 2)
    for i, values in enumerate(normals):
        np.testing.assert_array_equal(values, np.random.default_rng([3, 2, 2**32 - 2 + i]).standard_normal(2))


def test_another_stream_is_numpys_too():
    for i, values in enumerate(stream_normals(11, 7, 30, 3, 4)):
        np.testing.assert_array_equal(values, np.random.default_rng([11, 7, 30 + i]).standard_normal(4))


def test_non_integers_and_negative_words_are_refused_by_name():
    for bad in ((1.5, 2, 0, 2, 5), (5, 2, 1.5, 2, 5), (np.float64(3.0), 2, 0, 2, 5)):
        with pytest.raises(TypeError):  # numpy's default_rng refuses a float seed too
            stream_normals(*bad)
    first = np.int32(2**31 - 1)  # numpy ints are taken as Python ints: no wrap in first + count - 1
    for i, values in enumerate(stream_normals(3, 2, first, 2, 1)):
        np.testing.assert_array_equal(values, np.random.default_rng([3, 2, int(first) + i]).standard_normal(1))
    with pytest.raises(ValueError, match="non-negative.*seed=-1"):
        stream_normals(-1, 2, 0, 4, 5)
    with pytest.raises(ValueError, match="count=-2"):
        stream_normals(0, 2, 0, -2, 5)
