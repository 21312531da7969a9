"""A crater profile of your own: one class, then a pulse on the tissue and a planned pulse with it.

Run: python docs/examples/custom_profile.py  (a few seconds, no MuJoCo).

The profile is a cosine bump, d(s) = L (1 + cos(pi s / R)) / 2 inside s < R and 0 outside:
a crater with a rounded floor and a definite rim. A profile gives the depth d(s^2), its
derivative dd/d(s^2), the radius beyond which the cut is shallower than a depth, amplitude
scaling, its integral over the plane normal to the beam and its parameters (mm);
BeamProfile supplies the kinematic model (ablate, Jacobian, vector-Jacobian product) that the
tissue and the planner use. To name it in the parameter table, register it
(lasersim.register_profile("cosine_bump", CosineBump)) or write "my_module:CosineBump" in the
``model`` column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from lasersim import BeamProfile, ContourObjective, GaussianBowl, TissueState, incident_vector
from lasersim.beam_profile import take_parameters
from lasersim.planners import plan


@dataclass(frozen=True)
class CosineBump(BeamProfile):
    """d(s) = L (1 + cos(pi s / R)) / 2 for s < R, 0 beyond; ``amplitude`` L and ``radius`` R in metres."""

    amplitude: float
    radius: float

    def radial_depth(self, s_sq):
        s = np.minimum(np.sqrt(s_sq), self.radius)
        return 0.5 * self.amplitude * (1.0 + np.cos(np.pi * s / self.radius))

    def radial_slope(self, s_sq):
        # dd/d(s^2) = d'(s) / (2 s) = -L pi sin(pi s / R) / (4 R s); -L pi^2 / (4 R^2) on the axis.
        s = np.minimum(np.sqrt(s_sq), self.radius)
        k = np.pi / self.radius
        return np.divide(-0.25 * self.amplitude * k * np.sin(k * s), s,
                         out=np.full_like(s, -0.25 * self.amplitude * k * k), where=s > 0.0)

    def support_radius(self, depth):
        return 0.0 if depth >= self.amplitude else self.radius / np.pi * math.acos(2.0 * depth / self.amplitude - 1.0)

    def with_amplitude(self, amplitude):
        return replace(self, amplitude=amplitude)

    def plane_integral(self):
        return self.amplitude * self.radius**2 * (np.pi / 2.0 - 2.0 / np.pi)

    def parameters_mm(self):
        return {"amplitude_mm": self.amplitude * 1e3, "radius_mm": self.radius * 1e3}

    @classmethod
    def from_parameters_mm(cls, parameters):
        amplitude, radius = take_parameters(cls.__name__, parameters, ("amplitude_mm", "radius_mm"))
        return cls(amplitude * 1e-3, radius * 1e-3)


def main() -> None:
    beam = CosineBump(amplitude=1.4e-3, radius=1.5e-3)

    # One pulse on a flat tissue patch (0.05 mm grid), all of it target: the removed volume is the plane integral.
    axis = np.linspace(-4e-3, 4e-3, 161)

    class Everywhere:  # a signed field: > 0 in the target
        def value(self, points):
            return np.ones(len(points))

    tissue = TissueState(axis, axis, np.zeros((axis.size, axis.size)), Everywhere())
    volumes = tissue.apply_pulse(np.zeros(3), incident_vector([0.3, 0.0, 0.0]), beam).volumes
    print(f"pulse: removed {volumes.removed_mm3:.3f} mm^3 (plane integral {beam.plane_integral() * 1e9:.3f} mm^3), "
          f"deepest {-tissue.heights.min() * 1e3:.3f} mm")

    # A planned pulse: tilt the beam away from a bowl-shaped boundary of healthy tissue.
    bowl = GaussianBowl(depth=2e-3, width=1.2e-3, center_xy=(0.6e-3, 0.0))
    field = bowl.field(np.array([-3e-3, -3e-3, -3e-3]), np.array([3e-3, 3e-3, 0.4e-3]), 0.1e-3)
    grid = np.linspace(-1e-3, 1e-3, 7)
    points = np.stack(np.meshgrid(grid, grid, [0.0], indexing="ij"), axis=-1).reshape(-1, 3)
    objective = ContourObjective(beam, field, points, np.zeros(3), eps=0.6e-3)
    result = plan(objective, np.zeros(3), method="multistart")
    print(f"planned pulse: theta = {np.round(np.degrees(result.theta[:2]), 2).tolist()} deg, "
          f"contour cost {result.initial_cost * 1e3:.4f} -> {result.cost * 1e3:.4f} mm")
    assert result.cost < result.initial_cost
    assert abs(volumes.removed - beam.plane_integral()) < 0.01 * beam.plane_integral()


if __name__ == "__main__":
    main()
