r"""``resect`` (closed loop) and ``resect_open`` (its plan executed blind): issue 12's resection policies.

Both drive a :class:`~lasersim.planners.resection_planner.ResectionPlanner` (where and how deep
by deconvolution, the safe amplitude, when to stop): perpendicular pulses first
(:math:`\theta = 0`: the pulses superpose column by column, the model the plan inverts; a
vertical beam onto a heightfield always reaches its centre first), then the clean-up pass's
pulses, tilted towards steep walls under the line-of-sight constraint
(:mod:`~lasersim.planners.tilt_pass`).

- ``resect`` re-plans before every pulse on the surface the view shows, and learns the delivered
  gain and width from the craters it observes.
- ``resect_open`` runs the same planner once, at the first pulse, on a simulated copy of the
  surface carved by the nominal model (without adaptation: the simulation follows the model), and
  then fires that sequence whatever the tissue does: the open-loop plan.

When the planner is finished the policies fire a no-op pulse (:data:`IDLE_AMPLITUDE`: the protocol
has no "stop"; the env ends the episode at its completeness threshold or budget) and set
``finished``, which ``lasersim resect`` reads to stop early.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lasersim.errors import ParameterError
from lasersim.planners.resection_planner import ResectionPlanner, ResectSettings
from lasersim.planners.tilt_pass import Pulse, carve_window
from lasersim.policy import PulseCommand, SurgeryView
from lasersim.rotation import angles_from_direction
from lasersim.units import M_PER_MM

IDLE_AMPLITUDE = 1e-9
"""Amplitude of the no-op pulse fired once the planner is finished, m (cuts nothing measurable)."""


def _with_margin(margin_mm: str | None, settings: dict) -> dict:
    """``settings`` with ``margin`` from a text in mm (None: unchanged)."""
    if margin_mm is None:
        return settings
    try:
        margin = float(margin_mm) * M_PER_MM
    except ValueError:
        raise ParameterError(f"margin_mm must be a number of mm, got {margin_mm!r}") from None
    return {**settings, "margin": margin}


def _setup(planner: ResectionPlanner, view: SurgeryView) -> None:
    planner.setup(view.heights, view.grid_x, view.grid_y, view.field, getattr(view, "critical", None), view.beam)


class ResectPolicy:
    """The closed-loop resection policy (module docstring).

    Args:
        margin_mm: The safety margin in mm as text (the registry's ``resect:MARGIN_MM``), or None.
        **settings: :class:`~lasersim.planners.resection_planner.ResectSettings` fields (SI units).

    Raises:
        ParameterError: a margin that is not a number, or a bad setting.
    """

    name = "resect"

    def __init__(self, margin_mm: str | None = None, **settings) -> None:
        self.settings = ResectSettings(**_with_margin(margin_mm, settings))
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Forget the episode (deterministic: nothing to seed)."""
        self.planner = ResectionPlanner(self.settings)
        self._started = False

    @property
    def finished(self) -> bool:
        """No safe pulse with a planned amplitude is left."""
        return self._started and self.planner.finished

    def act(self, view: SurgeryView) -> PulseCommand:
        planner = self.planner
        if not self._started:
            _setup(planner, view)
            self._started = True
        pulse = None if planner.finished else planner.next_pulse(view.heights[planner.window])
        return _command(planner, view, pulse)


def _command(planner: ResectionPlanner, view: SurgeryView, pulse) -> PulseCommand:
    if pulse is None:
        center = planner.idle_center() if hasattr(planner, "floor") else np.asarray(view.next_center)[:2]
        return PulseCommand(np.zeros(3), IDLE_AMPLITUDE, center)
    return PulseCommand(angles_from_direction(pulse.direction), float(pulse.amplitude), pulse.center)


def carve_pulse(heights, x, y, beam, pulse: Pulse) -> None:
    """Lower ``heights`` (ny, nx) on axes ``x``, ``y`` in place by ``pulse`` of ``beam`` (the crater model), m."""
    if pulse.direction[0] == 0.0 and pulse.direction[1] == 0.0:
        s_sq = (x[None, :] - pulse.center[0]) ** 2 + (y[:, None] - pulse.center[1]) ** 2
        heights -= beam.with_amplitude(pulse.amplitude).radial_depth(s_sq)
    else:
        heights[...] = carve_window(heights, x, y, beam, pulse.center, pulse.amplitude, pulse.direction)


class ResectOpenPolicy:
    """The open-loop plan: ``resect``'s planner run once on the nominal model, then executed blind.

    Args:
        margin_mm: As :class:`ResectPolicy`'s.
        **settings: :class:`~lasersim.planners.resection_planner.ResectSettings` fields (``adapt`` is off).
    """

    name = "resect_open"

    def __init__(self, margin_mm: str | None = None, **settings) -> None:
        self.settings = replace(ResectSettings(**_with_margin(margin_mm, settings)), adapt=False)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Forget the plan (deterministic: nothing to seed)."""
        self.planner = ResectionPlanner(self.settings)
        self.sequence: list | None = None
        self._next = 0

    @property
    def finished(self) -> bool:
        """The planned sequence has been fired."""
        return self.sequence is not None and self._next >= len(self.sequence)

    def act(self, view: SurgeryView) -> PulseCommand:
        planner = self.planner
        if self.sequence is None:
            _setup(planner, view)
            self.sequence = []
            if not planner.finished:
                simulated = np.array(view.heights[planner.window])
                while len(self.sequence) < view.n_pulses:
                    pulse = planner.next_pulse(simulated)
                    if pulse is None:
                        break
                    self.sequence.append(pulse)
                    carve_pulse(simulated, planner.x, planner.y, view.beam, pulse)
        pulse = self.sequence[self._next] if self._next < len(self.sequence) else None
        self._next += 1
        return _command(planner, view, pulse)


__all__ = ["IDLE_AMPLITUDE", "ResectOpenPolicy", "ResectPolicy", "carve_pulse"]
