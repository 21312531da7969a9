r"""The Gaussian bowl's signed distance compiled with numba, around numpy's ``exp``.

:meth:`lasersim.boundaries.GaussianBowl.signed_distance` samples the meridian profile
:math:`\beta(\rho) = z_s - D e^{c \rho^2}` (:math:`c = -1/(2w^2)`) at 24 points of two brackets per
query point and refines the best of each with 12 steps of safeguarded Newton; in numpy every step
is a score of point-sized temporaries. Here each stage is one compiled pass per point, and every
exponential is numpy's, taken over the whole stage's arguments in one call between the passes
(numba's ``exp`` differs from numpy's SIMD one in the last bit for a few per cent of arguments, and
numpy's gives each element the float it gives it alone): :func:`sample_arguments` (the samples and
their exponents), :func:`best_samples` (each bracket's nearest sample), :func:`newton_step` (one step
of every point), :func:`nearest_distance` (the signed distance). The passes repeat the numpy
reference's floating-point operations in its order, with numpy's ``maximum``/``minimum`` (the first
NaN wins), ``argmin`` (the first least value, or the first NaN) and ``hypot`` (the C library's):
the same floats bit for bit (``tests/test_boundaries.py``; ``lasersim bench env`` times both).
No ``fastmath``, single-threaded, cached on disk; :mod:`lasersim.boundaries` imports this module
(and numba) on the first distance.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lasersim.numpy_minmax import maximum, minimum


@numba.njit(cache=True)
def sample_arguments(rho0: np.ndarray, vertical: np.ndarray, ramp: np.ndarray, curve_step: float, scale: float,
                     samples: np.ndarray, arguments: np.ndarray) -> None:
    r"""Each point's samples of its two brackets into ``samples`` (N, 2S) and their exponents :math:`c \rho^2`.

    The wide bracket :math:`[\max(\rho_0 - |v|, 0), \rho_0 + |v|]` (``vertical`` :math:`v = z_0 - \beta(\rho_0)`)
    at ``ramp`` (S,) fractions, then the curved part ``curve_step * ramp`` (:math:`4 w k / (S - 1)`) clipped into it.
    """
    count = ramp.size
    for i in range(rho0.size):
        reach = abs(vertical[i])
        low, high = maximum(rho0[i] - reach, 0.0), rho0[i] + reach
        width = high - low
        for k in range(count):
            wide = low + width * ramp[k]
            curved = minimum(maximum(curve_step * ramp[k], low), high)  # np.clip's floats
            samples[i, k], samples[i, count + k] = wide, curved
            arguments[i, k], arguments[i, count + k] = scale * (wide * wide), scale * (curved * curved)


@numba.njit(cache=True)
def best_samples(rho0: np.ndarray, z0: np.ndarray, vertical: np.ndarray, samples: np.ndarray, exps: np.ndarray,
                 surface_z: float, depth: float, spread_curved: float, scale: float, rho: np.ndarray, lo: np.ndarray,
                 hi: np.ndarray, arguments: np.ndarray) -> None:
    r"""Each bracket's sample nearest the point (``np.argmin`` of :math:`(\rho - \rho_0)^2 + (\beta - z_0)^2`) and its
    Newton bracket :math:`[\max(\rho - s, 0), \rho + s]`: the wide one's into row i of ``rho``, ``lo``, ``hi`` (2N,),
    the curved one's into row N + i (spread ``s``: the wide bracket's width / (S - 1), ``spread_curved``), and the
    exponents :math:`c \rho^2` of the starts into ``arguments`` (2N,)."""
    n, count = rho0.size, samples.shape[1] // 2
    for i in range(n):
        for half in range(2):
            best, best_gap = 0, np.inf
            for k in range(count):
                column = half * count + k
                sample = samples[i, column]
                a = sample - rho0[i]
                b = (surface_z - depth * exps[i, column]) - z0[i]
                gap = a * a + b * b
                if gap != gap:  # argmin: the first NaN
                    best = k
                    break
                if k == 0 or gap < best_gap:
                    best, best_gap = k, gap
            start = samples[i, half * count + best]
            if half == 0:
                reach = abs(vertical[i])
                spread = (rho0[i] + reach - maximum(rho0[i] - reach, 0.0)) / (count - 1)
            else:
                spread = spread_curved
            row = i + half * n
            rho[row], lo[row], hi[row] = start, maximum(start - spread, 0.0), start + spread
            arguments[row] = scale * (start * start)


@numba.njit(cache=True)
def newton_step(rho: np.ndarray, rho0: np.ndarray, z0: np.ndarray, lo: np.ndarray, hi: np.ndarray, exps: np.ndarray,
                surface_z: float, depth: float, inv_w2: float, scale: float) -> None:
    r"""One safeguarded Newton step on :math:`g'(\rho) = (\rho - \rho_0) + (\beta - z_0)\beta'` of every point, in
    place.

    ``exps`` holds :math:`e^{c \rho^2}` of the current ``rho`` (the caller's numpy call) and gets the new rho's
    exponents :math:`c \rho^2`. The bracket ``[lo, hi]`` shrinks to the side of the root; a step that leaves it, or
    a non-positive second derivative, bisects it instead.
    """
    for i in range(rho.size):
        r = rho[i]
        dip = depth * exps[i]
        beta, slope, curve = surface_z - dip, dip * r * inv_w2, dip * inv_w2 * (1.0 - inv_w2 * (r * r))
        first = (r - rho0[i]) + (beta - z0[i]) * slope
        second = 1.0 + slope * slope + (beta - z0[i]) * curve
        low = r if first < 0.0 else lo[i]
        high = r if first > 0.0 else hi[i]
        newton = r - first / (second if second > 0.0 else np.inf)
        r = newton if (second > 0.0 and newton > low and newton < high) else 0.5 * (low + high)
        rho[i], lo[i], hi[i], exps[i] = r, low, high, scale * (r * r)


@numba.njit(cache=True)
def nearest_distance(rho: np.ndarray, rho0: np.ndarray, z0: np.ndarray, exps: np.ndarray, vertical: np.ndarray,
                     surface_z: float, depth: float, out: np.ndarray) -> None:
    """The signed distance of point i into ``out[i]``: the nearer refined start, at most ``|vertical[i]|``, signed
    as ``vertical[i]`` (>= 0: above the bowl)."""
    n = out.size
    for i in range(n):
        near = math.hypot(rho[i] - rho0[i], (surface_z - depth * exps[i]) - z0[i])
        far = math.hypot(rho[n + i] - rho0[i], (surface_z - depth * exps[n + i]) - z0[i])
        distance = minimum(minimum(near, far), abs(vertical[i]))
        out[i] = distance if vertical[i] >= 0.0 else -distance
