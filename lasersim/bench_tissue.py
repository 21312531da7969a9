r"""``lasersim bench tissue``: the compiled carving kernel against the numpy reference, in one run.

A seeded growing cavity on the default tissue grid (301 x 301 nodes at 0.1 mm): :data:`N_PULSES`
pulses of the default beam, peak depth scaled by 0.5-1.5, within 2 mm of the centre, tilted up to
:data:`MAX_TILT` in any azimuth, so that later pulses graze crater walls (the lit floor rises above
the surface: ``shadowed_pulses``) and fold their image (the winding re-sampling's case). The
sequence is carved by two :class:`~lasersim.tissue.TissueState`\ s, ``kernel="numpy"`` (the
reference) and ``kernel="numba"``, back to back in each of :data:`REPEATS` rounds; each figure is
the best round's mean per pulse: ``carve_ms`` (:meth:`TissueState.carve`, the geometry) and
``pulse_ms`` (:meth:`TissueState.apply_pulse`: the carve plus the volume bookkeeping, which both
kernels share). Also reported: the largest height difference between the two over every pulse
(``max_abs_diff_m``; ``bit_identical``), the same for a super-Gaussian and a radial profile
(depths by the profile's own numpy method), and ``kernel_first_call_s``: the first tilted carve
of the process with the kernel (numba's import, then compiling, or loading the compiled code
from numba's on-disk cache: ``kernel_compiled``). The machine's 1-minute load average is printed
(at the start and the end): on a shared machine quote the ratios.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Iterator

import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.bench_model import comparison_profiles
from lasersim.benchmarking import print_report
from lasersim.parameters import default_beam
from lasersim.tissue import TargetEverywhere, TissueState
from lasersim.units import M_PER_MM

GRID_NODES = 301
GRID_PITCH = 0.1 * M_PER_MM
N_PULSES = 60
PROFILE_PULSES = 20
"""Pulses of the sequence carved with each non-Gaussian profile."""
MAX_TILT = 0.7
"""Largest angle of a pulse off the vertical, rad (40 deg)."""
REPEATS = 3


def pulse_sequence(n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Return ``n`` seeded pulses: ablation centre xy (2,) m, unit direction v (3,) into the tissue, amplitude scale."""
    rng = np.random.default_rng(seed)
    pulses = []
    for _ in range(n):
        xy = rng.uniform(-2.0, 2.0, 2) * M_PER_MM
        tilt, azimuth = rng.uniform(0.0, MAX_TILT), rng.uniform(0.0, 2.0 * np.pi)
        v = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])
        pulses.append((xy, v, float(rng.uniform(0.5, 1.5))))
    return pulses


def bench_tissue(kernel: str) -> TissueState:
    """A pristine flat tissue of the bench's grid carved with ``kernel``, target everywhere (the bench times the
    geometry, not the field)."""
    axis = (np.arange(GRID_NODES) - GRID_NODES // 2) * GRID_PITCH
    return TissueState(axis, axis, np.zeros((GRID_NODES, GRID_NODES)), TargetEverywhere(), kernel=kernel)


def carve_sequence(state: TissueState, beam: BeamProfile, pulses) -> Iterator[tuple[float, float, np.ndarray]]:
    """Carve ``pulses`` from the pristine surface; yield each one's carve and pulse seconds and new window heights."""
    state.reset()
    for xy, v, scale in pulses:
        center = np.array([xy[0], xy[1], state.height_at(xy)])
        pulse_beam = beam.with_amplitude(scale * beam.amplitude)
        start = time.perf_counter()
        state.carve(center, v, pulse_beam)
        carved = time.perf_counter()
        result = state.apply_pulse(center, v, pulse_beam)
        yield carved - start, time.perf_counter() - carved, result.heights


def shadowed_pulses(beam: BeamProfile, pulses) -> int:
    """Return how many pulses of the sequence find the lit floor above the surface somewhere in their window."""
    from lasersim.tissue import _lit_heights

    state = bench_tissue("numpy")
    count = 0
    for xy, v, scale in pulses:
        center = np.array([xy[0], xy[1], state.height_at(xy)])
        pulse_beam = beam.with_amplitude(scale * beam.amplitude)
        rows, cols = state._window(center, v, pulse_beam, state._extremes())
        lit = _lit_heights(state.heights, rows, cols, v, GRID_PITCH, GRID_PITCH)
        count += bool((lit > state.heights[rows, cols] + 1e-9).any())
        state.apply_pulse(center, v, pulse_beam)
    return count


def _first_call_seconds() -> tuple[float, bool]:
    """Seconds of the process's first tilted carve with the numba kernel, and whether it compiled (no cache)."""
    state, beam = bench_tissue("numba"), default_beam()
    for _ in range(3):  # a crater (vertical pulses need no kernel), then a pulse grazing its wall: all three steps
        state.apply_pulse([0.0, 0.0, state.height_at([0.0, 0.0])], [0.0, 0.0, -1.0], beam)
    start = time.perf_counter()
    state.carve([1.5e-3, 0.0, 0.0], [-np.sin(MAX_TILT), 0.0, -np.cos(MAX_TILT)], beam)
    seconds = time.perf_counter() - start
    from lasersim import carving_kernel

    functions = (carving_kernel.all_facing, carving_kernel.sweep_crossings, carving_kernel.image_heights)
    return seconds, any(sum(function.stats.cache_misses.values()) for function in functions)


def run(args: argparse.Namespace) -> int:
    """Time both kernels on the sequence, compare their heights and print the figures."""
    load = os.getloadavg()[0]
    preloaded = "numba" in sys.modules
    first_s, compiled = _first_call_seconds()
    beam = default_beam()
    pulses = pulse_sequence(N_PULSES)
    states = {kernel: bench_tissue(kernel) for kernel in ("numpy", "numba")}
    carve_s = {kernel: np.inf for kernel in states}
    pulse_s = dict(carve_s)
    difference = 0.0
    for _ in range(REPEATS):
        heights = {}
        for kernel, state in states.items():
            times = list(carve_sequence(state, beam, pulses))
            carve_s[kernel] = min(carve_s[kernel], sum(t[0] for t in times) / N_PULSES)
            pulse_s[kernel] = min(pulse_s[kernel], sum(t[1] for t in times) / N_PULSES)
            heights[kernel] = [t[2] for t in times]
        difference = max(difference, max(float(np.abs(a - b).max(initial=0.0))
                                         for a, b in zip(heights["numpy"], heights["numba"])))
    profile_difference = {}
    for name, profile in comparison_profiles(beam).items():
        if name == "gaussian":
            continue
        carved = [[t[2] for t in carve_sequence(state, profile, pulses[:PROFILE_PULSES])] for state in states.values()]
        profile_difference[name] = max(float(np.abs(a - b).max(initial=0.0)) for a, b in zip(*carved))
    import numba

    print_report("tissue", {
        "grid_nodes": f"{GRID_NODES} x {GRID_NODES}",
        "pitch_mm": GRID_PITCH / M_PER_MM,
        "n_pulses": N_PULSES,
        "max_tilt_deg": float(np.degrees(MAX_TILT)),
        "shadowed_pulses": shadowed_pulses(beam, pulses),
        "load_average_1min": [round(load, 2), round(os.getloadavg()[0], 2)],
        "numba_version": numba.__version__,
        "numba_preloaded": preloaded,
        "kernel_first_call_s": first_s,
        "kernel_compiled": compiled,
        "carve_ms_numpy": 1e3 * carve_s["numpy"],
        "carve_ms_numba": 1e3 * carve_s["numba"],
        "carve_speedup": carve_s["numpy"] / carve_s["numba"],
        "pulse_ms_numpy": 1e3 * pulse_s["numpy"],
        "pulse_ms_numba": 1e3 * pulse_s["numba"],
        "pulse_speedup": pulse_s["numpy"] / pulse_s["numba"],
        "max_abs_diff_m": difference,
        "bit_identical": difference == 0.0,
        "profile_max_abs_diff_m": profile_difference,
    }, as_json=args.json)
    return 0
