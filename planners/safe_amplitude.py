r"""How deep: the largest amplitude whose predicted cavity keeps above the floor.

A perpendicular pulse of amplitude :math:`a` at centre :math:`c` lowers the column at
:math:`x` by :math:`d_a(|x - c|^2)` (the profile with peak :math:`a`,
``beam.with_amplitude(a).radial_depth``). With the room :math:`\rho(x) = h(x) - F(x)` above
the floor (the boundary plus the safety margin, or a critical structure plus its larger margin)
and a factor :math:`g > 0` for the depth the tissue delivers per commanded depth (above 1: a safety factor),
the safe amplitude is

.. math::

    a^* = \max\{a \in [0, a_{max}] : g\,d_a(s^2) \le \max(\rho + \tau, 0) + \epsilon \ \forall x\},

found by bisection on :math:`a` (the predicted depth grows with the amplitude at every
:math:`s`, for any profile); :math:`\tau` is the depth the cavity may reach below the floor
in total (the crater's tails never vanish), :math:`\epsilon` a depth that cuts nothing
measurable, per pulse. With a core fraction :math:`\eta > 0` only the columns where the
crater's shape exceeds :math:`\eta` of its peak are checked. For a profile linear in its amplitude (the Gaussian) it is the closed
form :math:`\min_x ((\rho + \tau)_+ + \epsilon) / (g\,k(s^2))` clipped to :math:`a_{max}`.
"""

from __future__ import annotations

import numpy as np

from lasersim.errors import ParameterError

DEPTH_TOLERANCE = 5e-6
r""":math:`\tau`, m: the cavity may reach this far below the floor (5 um: the crater's tails)."""
NEGLIGIBLE_DEPTH = 1e-9
r""":math:`\epsilon`, m: a pulse's depth that cuts nothing measurable (1 nm)."""


def safe_amplitude(beam, s_sq, room, upper: float, *, gain: float = 1.0, steps: int = 40,
                   tolerance: float = DEPTH_TOLERANCE, core: float = 0.0) -> float:
    r"""The largest amplitude in [0, upper] whose cavity keeps within ``room`` (module docstring), m.

    Args:
        beam: The nominal profile.
        s_sq: (N,) squared horizontal distances of the columns from the centre, m^2.
        room: (N,) height of each column above its floor, m (negative: already below it).
        upper: a_max, m, > 0.
        gain: g > 0 (delivered / commanded depth; above 1 for a safety factor).
        steps: Bisection steps (the result is within upper / 2**steps below a*).
        tolerance: tau, m, >= 0.
        core: eta in [0, 1): only the columns where the crater is deeper than eta of its peak,
            :math:`d(s^2) \ge \eta\, d(0)`, are checked (its core; the tails are the plan's).

    Raises:
        ParameterError: upper <= 0, gain <= 0 or core outside [0, 1).
    """
    if not upper > 0.0 or not gain > 0.0:
        raise ParameterError(f"need upper > 0 and gain > 0, got upper={upper}, gain={gain}")
    if not 0.0 <= core < 1.0:
        raise ParameterError(f"core must be in [0, 1), got {core}")
    s_sq = np.asarray(s_sq, dtype=np.float64)
    room = np.maximum(np.asarray(room, dtype=np.float64) + tolerance, 0.0) + NEGLIGIBLE_DEPTH
    inner = beam.radial_depth(s_sq) >= core * float(beam.radial_depth(np.zeros(1))[0])
    s_sq, room = s_sq[inner], room[inner]

    def safe(a: float) -> bool:
        return bool(np.all(gain * beam.with_amplitude(a).radial_depth(s_sq) <= room))

    if safe(upper):
        return float(upper)
    low, high = 0.0, float(upper)
    for _ in range(int(steps)):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if safe(middle) else (low, middle)
    return low


__all__ = ["DEPTH_TOLERANCE", "NEGLIGIBLE_DEPTH", "safe_amplitude"]
