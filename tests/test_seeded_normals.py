"""SeededNormals: numpy's default_rng(entropy).standard_normal(n), bit for bit, without a generator per draw."""

import numpy as np
import pytest

from lasersim.seeded_normals import SeededNormals


def test_the_seed_words_are_numpys_seed_sequence_state():
    from lasersim.seed_sequence_kernel import pcg64_seed_words

    rng = np.random.default_rng(0)
    for length in (1, 2, 3, 4):
        for _ in range(50):
            entropy = rng.integers(0, 2**32, length).tolist()
            expected = np.random.SeedSequence(entropy).generate_state(8, np.uint32)
            assert pcg64_seed_words(np.array(entropy, dtype=np.int64)).tolist() == expected.tolist()


@pytest.mark.parametrize("n", [1, 5, 17])
def test_draws_are_default_rngs_for_the_task_streams_and_edge_words(n):
    normals, rng = SeededNormals(), np.random.default_rng(1)
    streams = [[int(rng.integers(0, 2**31 - 1)), 2, int(rng.integers(0, 5000))] for _ in range(300)]
    streams += [[0], [0, 0, 0, 0], [2**32 - 1] * 4, [2**32 - 1, 0], [1, 2]]
    for entropy in streams:
        assert np.array_equal(normals.draw(entropy, n), np.random.default_rng(entropy).standard_normal(n))


def test_entropies_outside_the_fast_path_still_give_numpys_draws():
    """Words of 2^32 and more (several uint32 words each), more words than the pool, numpy integers."""
    normals = SeededNormals()
    for entropy in ([2**32], [2**40 + 3, 2, 7], [1, 2, 3, 4, 5], [np.int64(9), 2, 3]):
        assert np.array_equal(normals.draw(entropy, 5), np.random.default_rng(entropy).standard_normal(5))
