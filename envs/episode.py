r"""The episode loop: fire the whole raster of a surgery with one policy, optionally filming it.

:func:`run_episode` fires the raster of a :class:`~lasersim.envs.surgery.LaserSurgery`
with one policy (:mod:`lasersim.policy`; e.g. ``"planner"``: the paper's orientation
planner on the current surface, ``"perpendicular"``: :math:`\theta = 0`) and returns an
:class:`EpisodeResult`;
:func:`lasersim.envs.metrics.episode_metrics` summarises it, and
:func:`lasersim.envs.commands.episode_command` is ``lasersim episode``.

A pulse whose IK stops short of its tight tolerance (1 um, 1e-5 rad) but within the
delivery tolerance (:data:`DELIVERY_POSITION_TOL`, :data:`DELIVERY_ANGLE_TOL`: 0.1 mm,
0.1 deg) counts as an IK failure; a pulse beyond it is out of reach and ends the episode
with an :class:`~lasersim.errors.UnreachablePoseError`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lasersim.envs.surgery import LaserSurgery, PulseRecord
from lasersim.errors import UnreachablePoseError
from lasersim.policy import Policy
from lasersim.policy_registry import make_policy
from lasersim.units import MM_PER_M

FIRING_FRAMES = 3
"""Video frames with the beam drawn after each pulse (0.1 s at 30 fps)."""

DELIVERY_POSITION_TOL = 1e-4
"""A pulse whose IK leaves the laser farther than this from its pose is out of reach, m (0.1 mm)."""

DELIVERY_ANGLE_TOL = np.radians(0.1)
"""... or whose beam is off by more than this, rad (0.1 deg)."""


@dataclass
class EpisodeResult:
    """A finished episode: its pulses, final surface and cost.

    Attributes:
        policy: The policy's name.
        seed: The reset seed.
        records: One :class:`PulseRecord` per pulse.
        heights: (nrow, ncol) final surface, m.
        pristine: (nrow, ncol) surface before the first pulse, m.
        damaged: (nrow, ncol) cells whose accumulated over-cut exceeds the tissue's damage threshold.
        wall_s: Wall time of the pulses (planning, IK, arm, ablation; and filming), s.
        frames: Video frames written.
    """

    policy: str
    seed: int
    records: list[PulseRecord]
    heights: np.ndarray
    pristine: np.ndarray
    damaged: np.ndarray
    wall_s: float
    frames: int = 0


def run_episode(
    surgery: LaserSurgery,
    policy: str | Policy,
    seed: int = 0,
    *,
    frame: Callable[[bool], None] | None = None,
    progress: bool = False,
) -> EpisodeResult:
    """Reset ``surgery`` and ``policy`` with ``seed`` and fire the whole raster as the policy commands.

    Per pulse the policy acts on the surgery's read-only view
    (:meth:`LaserSurgery.view`); the time it takes is the pulse's ``plan_s``.

    Args:
        surgery: The episode's surgery (reset here).
        policy: A policy, or its spec for :func:`lasersim.policy_registry.make_policy`
            (``"planner"``, ``"perpendicular"``, ``"random"``, ``"module.path:ClassName"``, ...).
        seed: Reset seed of the surgery and the policy.
        frame: Called with ``firing`` (False while the arm moves, True for
            :data:`FIRING_FRAMES` calls after each pulse) to grab a video frame.
        progress: Show a tqdm progress bar on stderr, if stderr is a terminal (in a log
            the bar would share its line with the next message).

    Raises:
        ConfigError: an unknown policy.
        UnreachablePoseError: a pulse the arm cannot deliver within 0.1 mm and 0.1 deg.
    """
    from tqdm import tqdm

    policy = make_policy(policy)
    surgery.reset(seed=seed)
    policy.reset(seed=seed)
    view = surgery.view()
    on_frame = None if frame is None else (lambda data: frame(False))
    records: list[PulseRecord] = []
    start = time.perf_counter()
    with tqdm(total=surgery.n_pulses, desc=f"episode ({policy.name})", unit="pulse", file=sys.stderr,
              disable=not (progress and sys.stderr.isatty()), leave=False) as bar:
        while not surgery.done:
            planning = time.perf_counter()
            command = policy.act(view)
            record = surgery.fire_command(command, plan_s=time.perf_counter() - planning, on_frame=on_frame)
            ik = record.ik
            if not ik.converged and (
                ik.position_error_m > DELIVERY_POSITION_TOL or ik.angle_error_rad > DELIVERY_ANGLE_TOL
            ):
                raise UnreachablePoseError(
                    f"beam pose of pulse {record.index} out of reach: centre "
                    f"{np.round(record.planned_center * MM_PER_M, 3).tolist()} mm, direction "
                    f"{np.round(record.planned_direction, 4).tolist()}; the IK leaves "
                    f"{ik.position_error_mm:.3f} mm and {ik.angle_error_deg:.3f} deg",
                    ik.position_error_m,
                    ik.angle_error_rad,
                )
            records.append(record)
            if frame is not None:
                for _ in range(FIRING_FRAMES):
                    frame(True)
            bar.update()
    tissue = surgery.tissue
    return EpisodeResult(
        policy=policy.name,
        seed=seed,
        records=records,
        heights=tissue.heights.copy(),
        pristine=tissue.pristine.copy(),
        damaged=tissue.damage_mask,
        wall_s=time.perf_counter() - start,
    )
