r"""``np.random.default_rng(entropy).standard_normal(n)`` without building a generator per draw.

A per-pulse noise stream seeded by ``[seed, stream, pulse]`` builds numpy's
:class:`~numpy.random.SeedSequence`, a :class:`~numpy.random.PCG64` and a
:class:`~numpy.random.Generator` for five numbers: about 14 us, most of it the two seeding passes.
:class:`SeededNormals` computes the same PCG64 state and draws from one kept generator:

1. :func:`~lasersim.seed_sequence_kernel.pcg64_seed_words`, compiled (numba, imported on the first
   draw): the SeedSequence's entropy pool and ``generate_state(4, uint64)`` as 8 uint32 words;
2. PCG64's seeding (``pcg_setseq_128_srandom_r``): :math:`s_0 = 0`, increment :math:`c = 2i + 1`,
   :math:`s \leftarrow (s\,a + c) \bmod 2^{128}` once, :math:`s \leftarrow s + \text{seed}`, once more
   (``a`` = :data:`PCG_MULTIPLIER`), in Python integers;
3. that state set on the kept bit generator, then ``standard_normal(n)``.

The same floats as numpy's (tested over many entropies). Only entropy words below :math:`2^{32}`
(each a single uint32 word, as numpy coerces them) and a pool-sized entropy take this path; any other
goes through ``np.random.default_rng``.
"""

from __future__ import annotations

import numpy as np

from lasersim.lazy_import import lazy_module

PCG_MULTIPLIER = 0x2360ED051FC65DA44385DF649FCCF645
"""PCG64's 128-bit LCG multiplier."""
POOL_SIZE = 4
"""numpy's SeedSequence pool size (words): longer entropies take ``default_rng``."""
_MASK32, _MASK128 = 0xFFFFFFFF, (1 << 128) - 1


class SeededNormals:
    """Standard normal draws of the stream ``np.random.default_rng(entropy)`` (module docstring)."""

    def __init__(self) -> None:
        self._bits = np.random.PCG64(0)
        self._generator = np.random.Generator(self._bits)

    def draw(self, entropy: list[int], n: int) -> np.ndarray:
        """``np.random.default_rng(entropy).standard_normal(n)``, (n,) float64.

        Args:
            entropy: Non-negative integers (numpy's rules for anything else: via ``default_rng``).
            n: Number of draws.
        """
        if not (len(entropy) <= POOL_SIZE and all(type(value) is int and 0 <= value <= _MASK32 for value in entropy)):
            return np.random.default_rng(entropy).standard_normal(n)
        w = lazy_module("lasersim.seed_sequence_kernel").pcg64_seed_words(np.array(entropy, dtype=np.int64)).tolist()
        seed = (w[1] << 96) | (w[0] << 64) | (w[3] << 32) | w[2]  # uint64 words (low 32 bits first), high word first
        increment = ((((w[5] << 96) | (w[4] << 64) | (w[7] << 32) | w[6]) << 1) | 1) & _MASK128
        state = increment  # s = 0 stepped once: 0 a + c
        state = ((state + seed) * PCG_MULTIPLIER + increment) & _MASK128
        self._bits.state = {"bit_generator": "PCG64", "state": {"state": state, "inc": increment}, "has_uint32": 0,
                            "uinteger": 0}
        return self._generator.standard_normal(n)


__all__ = ["SeededNormals"]
