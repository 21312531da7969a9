r"""Standard normals of numpy's seeded streams ``default_rng([seed, stream, i])`` for a block of i, bit for bit.

A resection pulse's noise is ``np.random.default_rng([seed, 2, pulse]).standard_normal(5)``: a stream per
pulse, so that a pulse's noise does not depend on what was drawn before it. Building each stream costs
numpy a ``SeedSequence`` (the entropy hashed into a 4-word pool), its 256-bit state and a ``PCG64``,
several times the normals themselves. :func:`stream_normals` gives the same floats for a block of
streams at once, with less of that work per stream:

1. compiled: each stream's ``SeedSequence([seed, stream, i])`` pool and ``generate_state(4, uint64)``
   (numpy's ``mix_entropy`` and ``generate_state``: the 32-bit ``hashmix``/``mix`` rounds with numpy's
   constants, :func:`_pcg64_seeds`);
2. in Python's integers: PCG64's seeding ``pcg64_set_seed``: :math:`\mathit{inc} = 2 s_{inc} + 1`, the
   state :math:`((\mathit{inc} + s_{state})\,a + \mathit{inc}) \bmod 2^{128}` (:data:`PCG64_MULTIPLIER` a);
3. numpy: the state set into one ``PCG64`` and its ``Generator``'s ``standard_normal`` (numpy's own
   ziggurat). This rests on ``SeedSequence``'s hashing, stable since numpy 1.17, and the ``PCG64.state``
   dict.

``tests/test_stream_normals.py`` checks the states and the normals against numpy's own streams.
Streams whose words do not each fit 32 bits (a seed of 2^32 or more) are drawn by numpy itself.
"""

from __future__ import annotations

import operator

import numba
import numpy as np

# numpy's SeedSequence constants (numpy/random/bit_generator.pyx)
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_MULT_L, _MIX_MULT_R = 0xCA01F9DD, 0x4973F715
_POOL_SIZE = 4
PCG64_MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341
"""PCG64's 128-bit LCG multiplier (``PCG_DEFAULT_MULTIPLIER_128``)."""
_MASK_128 = (1 << 128) - 1
_WORD = 2**32


@numba.njit(cache=True, inline="always")
def _hashmix(value: np.uint32, hash_const: np.ndarray) -> np.uint32:
    """numpy's ``hashmix`` (uint32 arithmetic; ``hash_const`` a (1,) uint32 updated in place)."""
    value = np.uint32(value ^ hash_const[0])
    hash_const[0] = np.uint32(hash_const[0] * np.uint32(_MULT_A))
    value = np.uint32(value * hash_const[0])
    return np.uint32(value ^ (value >> np.uint32(16)))


@numba.njit(cache=True, inline="always")
def _mix(x: np.uint32, y: np.uint32) -> np.uint32:
    """numpy's ``mix`` (uint32 arithmetic)."""
    result = np.uint32(np.uint32(np.uint32(_MIX_MULT_L) * x) - np.uint32(np.uint32(_MIX_MULT_R) * y))
    return np.uint32(result ^ (result >> np.uint32(16)))


@numba.njit(cache=True)
def _pcg64_seeds(words: np.ndarray) -> np.ndarray:
    """``SeedSequence(words[k]).generate_state(4, np.uint64)`` of each row of ``words`` (k, w) uint32, (k, 4) uint64.

    The pool: the first four words hashed (zeros hashed where fewer), every pair of pool words mixed, the
    remaining words mixed into each; the state: eight 32-bit words hashed from the pool in turn, paired
    little-endian (low word first) into four 64-bit words.
    """
    count, width = words.shape
    seeds = np.empty((count, 4), dtype=np.uint64)
    pool = np.empty(_POOL_SIZE, dtype=np.uint32)
    state = np.empty(8, dtype=np.uint32)
    hash_const = np.empty(1, dtype=np.uint32)
    for k in range(count):
        hash_const[0] = np.uint32(_INIT_A)
        for i in range(_POOL_SIZE):
            pool[i] = _hashmix(words[k, i] if i < width else np.uint32(0), hash_const)
        for source in range(_POOL_SIZE):
            for target in range(_POOL_SIZE):
                if source != target:
                    pool[target] = _mix(pool[target], _hashmix(pool[source], hash_const))
        for source in range(_POOL_SIZE, width):
            for target in range(_POOL_SIZE):
                pool[target] = _mix(pool[target], _hashmix(words[k, source], hash_const))
        constant = np.uint32(_INIT_B)
        for i in range(8):
            value = np.uint32(pool[i % _POOL_SIZE] ^ constant)
            constant = np.uint32(constant * np.uint32(_MULT_B))
            value = np.uint32(value * constant)
            state[i] = np.uint32(value ^ (value >> np.uint32(16)))
        for i in range(4):
            seeds[k, i] = np.uint64(state[2 * i]) | (np.uint64(state[2 * i + 1]) << np.uint64(32))
    return seeds


def pcg64_state(seed_words: list[int]) -> dict:
    """The ``PCG64.state`` that ``PCG64`` seeded with ``generate_state(4, uint64) == seed_words`` starts in."""
    s0, s1, i0, i1 = seed_words
    increment = (((i0 << 64) | i1) << 1 | 1) & _MASK_128
    state = (((increment + ((s0 << 64) | s1)) & _MASK_128) * PCG64_MULTIPLIER + increment) & _MASK_128
    return {"bit_generator": "PCG64", "state": {"state": state, "inc": increment}, "has_uint32": 0, "uinteger": 0}


def stream_normals(seed: int, stream: int, first: int, count: int, size: int) -> list[np.ndarray]:
    """``np.random.default_rng([seed, stream, i]).standard_normal(size)`` for i = first ... first + count - 1.

    Args:
        seed, stream, first: Non-negative integers (the streams' words).
        count: Streams (>= 0); ``size``: normals per stream (>= 0).

    Raises:
        TypeError: an argument that is not an integer (``operator.index``; numpy refuses a float seed too).
        ValueError: a negative word, count or size (numpy's ``SeedSequence`` refuses negative entropy).
    """
    seed, stream, first, count, size = (operator.index(value) for value in (seed, stream, first, count, size))
    if min(seed, stream, first, count, size) < 0:
        raise ValueError(f"stream_normals needs non-negative integers, got seed={seed}, stream={stream}, "
                         f"first={first}, count={count}, size={size}")
    if max(seed, stream, first + count - 1) >= _WORD:  # a word that does not fit 32 bits: numpy's own streams
        return [np.random.default_rng([seed, stream, i]).standard_normal(size) for i in range(first, first + count)]
    words = np.empty((count, 3), dtype=np.uint32)
    words[:, 0], words[:, 1], words[:, 2] = seed, stream, np.arange(first, first + count)
    bit_generator = np.random.PCG64(0)
    generator = np.random.Generator(bit_generator)
    normals = []
    for seed_words in _pcg64_seeds(words).tolist():
        bit_generator.state = pcg64_state(seed_words)
        normals.append(generator.standard_normal(size))
    return normals


__all__ = ["PCG64_MULTIPLIER", "pcg64_state", "stream_normals"]
