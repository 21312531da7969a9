r"""The policy protocol: a policy reads a view of the surgery and returns the next pulse's command.

Every command that fires pulses (``lasersim episode``, ``lasersim evaluate``, the gym and
dm_env envs) runs the same loop: ``policy.reset(seed)`` at the start of an episode, then
per pulse ``command = policy.act(view)`` and the pulse fired as commanded. The view is
read-only: the current surface, the signed target field (the pre-operative scan), the
next raster centre, the beam profile, the planner's box and the pulse budget. The
command holds the incidence angle :math:`\theta` and, optionally, the amplitude and the
centre, so that a policy that also chooses where and how deep to fire (a closed-loop
resection planner) fits the same protocol as one that only tilts the beam (the paper's
planner) or one that maps the env's observation to an action (PPO, through
:meth:`SurgeryView.observation` and :meth:`SurgeryView.decode_action` of the envs' view).

Policies are found by name in :mod:`lasersim.policy_registry`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from numbers import Real
from typing import Any, Protocol, runtime_checkable

import numpy as np

from lasersim.errors import ParameterError
from lasersim.validation import as_array, as_positive


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=np.float64)
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class PulseCommand:
    """What to fire next (SI units, world frame).

    Attributes:
        theta: (3,) incidence angle, rad: the beam is :math:`v = R_x R_y R_z (0, 0, -1)`.
        amplitude: Pulse depth amplitude L, m; None: the beam's own.
        center: (2,) (x, y) of the ablation centre, m, on the current surface; None: the
            raster's next centre.

    Raises:
        ShapeError: theta not (3,) or center not (2,), or not numeric.
        NonFiniteError: NaN or infinity.
        ParameterError: an amplitude that is not a number > 0.
    """

    theta: np.ndarray
    amplitude: float | None = None
    center: np.ndarray | None = None

    def __post_init__(self) -> None:
        theta = as_array(_real(self.theta, "theta"), "theta", (3,))
        object.__setattr__(self, "theta", _frozen(theta))
        if self.amplitude is not None:
            if isinstance(self.amplitude, (bool, np.bool_)) or not isinstance(self.amplitude, Real):
                raise ParameterError(f"amplitude must be a real number or None, got {self.amplitude!r}")
            object.__setattr__(self, "amplitude", as_positive(self.amplitude, "amplitude"))
        if self.center is not None:
            object.__setattr__(self, "center", _frozen(as_array(_real(self.center, "center"), "center", (2,))))


def _real(value, name: str):
    """``value`` unless it holds complex numbers (``np.asarray(..., float)`` would drop the imaginary part)."""
    if np.iscomplexobj(value) or isinstance(value, complex):
        raise ParameterError(f"{name} must be real, got a complex value")
    return value


@runtime_checkable
class SurgeryView(Protocol):
    """A read-only view of a surgery between two pulses (SI units, world frame).

    Attributes:
        heights: (nrow, ncol) current surface heights on the tissue grid, m (read-only).
        grid_x: (ncol,) x of the grid columns, m.
        grid_y: (nrow,) y of the grid rows, m.
        field: The signed target field :math:`\\phi` (> 0 target, < 0 healthy), ``value(points)``.
        beam: The nominal beam profile (depth amplitude and width).
        next_center: (3,) the raster's next centre on the current surface, m.
        theta_lower: (3,) lower corner of the planner's box, rad.
        theta_upper: (3,) upper corner, rad.
        pulse_index: Pulses fired so far in the episode.
        n_pulses: The episode's pulse budget.
        planner_options: Options of the episode's orientation planner (``lasersim.planners.plan``).
    """

    heights: np.ndarray
    grid_x: np.ndarray
    grid_y: np.ndarray
    field: Any
    beam: Any
    next_center: np.ndarray
    theta_lower: np.ndarray
    theta_upper: np.ndarray
    pulse_index: int
    n_pulses: int
    planner_options: Mapping[str, Any]

    def contour_points(self, center=None) -> np.ndarray:
        """Current surface points around the next centre (or ``center`` (x, y)), the planner's point robots, (N, 3) m."""

    def objective(self, center=None):
        """The paper's contour objective of the next pulse, at ``center`` (x, y) m if given
        (:class:`lasersim.objective.ContourObjective`)."""


@runtime_checkable
class Policy(Protocol):
    """A policy: ``reset(seed)`` at the start of an episode, then ``act(view)`` once per pulse."""

    name: str

    def reset(self, seed: int | None = None) -> None:
        """Start an episode; all of the policy's randomness comes from ``seed``."""

    def act(self, view: SurgeryView) -> PulseCommand:
        """Return the command of the next pulse."""
