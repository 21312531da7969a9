r"""numpy's SeedSequence state for PCG64 compiled with numba (:mod:`lasersim.seeded_normals`).

:func:`pcg64_seed_words` is ``np.random.SeedSequence(entropy).generate_state(8, np.uint32)``: the
entropy pool of numpy's ``mix_entropy`` (each word hashed with the multiplier walk from
:data:`INIT_A`, then every pool word mixed with every other) and ``generate_state`` (the pool cycled
through the walk from :data:`INIT_B`), in 32-bit arithmetic modulo :math:`2^{32}` (int64 values masked).
No ``fastmath``, cached on disk.
"""

from __future__ import annotations

import numba
import numpy as np

from lasersim.seeded_normals import POOL_SIZE

INIT_A, MULT_A = 0x43B0D7E5, 0x931E8875
"""The entropy hash's initial constant and multiplier."""
INIT_B, MULT_B = 0x8B51F9DD, 0x58F38DED
"""The state output hash's initial constant and multiplier."""
MIX_MULT_L, MIX_MULT_R = 0xCA01F9DD, 0x4973F715
"""The pool mixing multipliers."""
_MASK32 = 0xFFFFFFFF


@numba.njit(cache=True)
def pcg64_seed_words(entropy: np.ndarray) -> np.ndarray:
    """``SeedSequence(entropy).generate_state(8, np.uint32)`` of (k,) int64 ``entropy`` (uint32 values, k <= 4)."""
    pool = np.empty(POOL_SIZE, np.int64)
    hash_const = INIT_A
    for i in range(POOL_SIZE):
        pool[i], hash_const = _hashmix(entropy[i] if i < len(entropy) else 0, hash_const, MULT_A)
    for src in range(POOL_SIZE):
        for dst in range(POOL_SIZE):
            if src != dst:
                hashed, hash_const = _hashmix(pool[src], hash_const, MULT_A)
                result = (MIX_MULT_L * pool[dst] - MIX_MULT_R * hashed) & _MASK32
                pool[dst] = result ^ (result >> 16)
    words = np.empty(2 * POOL_SIZE, np.int64)
    hash_const = INIT_B
    for i in range(len(words)):
        words[i], hash_const = _hashmix(pool[i % POOL_SIZE], hash_const, MULT_B)
    return words


@numba.njit(cache=True)
def _hashmix(value: int, hash_const: int, multiplier: int) -> tuple[int, int]:
    """numpy's ``hashmix`` in 32 bits: the hashed value and the next hash constant."""
    value ^= hash_const
    hash_const = (hash_const * multiplier) & _MASK32
    value = (value * hash_const) & _MASK32
    return value ^ (value >> 16), hash_const


__all__ = ["INIT_A", "INIT_B", "MIX_MULT_L", "MIX_MULT_R", "MULT_A", "MULT_B", "pcg64_seed_words"]
