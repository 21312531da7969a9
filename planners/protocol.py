r"""The simulation protocol of Tests 1-3 (paper section III): the paper's values where it gives them.

From the paper:

- Beam: the fitted CO2 parameters of the parameter table (:func:`~lasersim.parameters.default_beam`,
  L_G = 1.4376 mm, sigma_G = 0.6486 mm, section III.A).
- Collision threshold :math:`\epsilon` = 0.6 mm; low cost: a point robot's cost :math:`\le` 0.5 mm
  (Tests 2-3 report the share of such robots).
- Six Gaussian-shaped obstacle boundaries, 49 point robots per surface grid, nine random
  initial angles per boundary (54 cases).

This project's choices (the paper gives none of them; names say ``project``):

- The bowls of :func:`~lasersim.boundaries.project_bowls`: depth 2 mm, widths 0.5 to 2.5 mm
  against the beam's 0.65 mm, centred 0.5 mm / 0.3 mm off the ablation centre so that the best
  pulse is tilted, each sampled as a signed distance field on a 0.075 mm grid around the worked
  region.
- The 49 point robots as a 7 x 7 grid 1/3 mm apart (2 mm square) around the ablation centre at
  the origin, tissue surface z = 0.
- The initial angles: seeded, uniform over the default box (+-30 degrees about x and y,
  theta_z = 0), which is also the planners' box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.boundaries import GaussianBowl, project_bowls
from lasersim.errors import ConfigError
from lasersim.objective import ContourObjective
from lasersim.obstacle_cost import PAPER_THRESHOLD
from lasersim.parameters import default_beam
from lasersim.planners.box import DEFAULT_LOWER, DEFAULT_UPPER
from lasersim.profiles import profile_name
from lasersim.sdf import SignedDistanceField

MM = 1e-3
GRID_SIZE = 7
GRID_HALF_WIDTH = 1.0 * MM
INITIAL_ANGLES_PER_BOUNDARY = 9
FIELD_SPACING = 0.075 * MM
FIELD_LOWER = np.array([-2.2, -2.2, -2.8]) * MM
FIELD_UPPER = np.array([2.2, 2.2, 0.4]) * MM
LOW_COST = 0.5 * MM

PAPER_VALUES = ("beam_model", "beam", "eps_mm", "low_cost_mm", "n_boundaries", "n_point_robots",
                "n_initial_angles_per_boundary")
"""Keys of :meth:`Protocol.to_json` whose values the paper gives."""
PROJECT_VALUES = ("bowl_depth_mm", "bowl_width_mm", "bowl_center_xy_mm", "point_grid", "field_spacing_mm",
                  "box_lower_deg", "box_upper_deg", "initial_angles_deg", "seed")
"""Keys of :meth:`Protocol.to_json` whose values are this project's choice."""


@dataclass(frozen=True)
class Protocol:
    """Everything the experiments share; build it with :func:`project_protocol`."""

    beam: BeamProfile
    eps: float
    bowls: tuple[GaussianBowl, ...]
    fields: tuple[SignedDistanceField, ...]
    points: np.ndarray
    center: np.ndarray
    initial_angles: np.ndarray  # (boundaries, angles per boundary, 3), radians
    lower: np.ndarray
    upper: np.ndarray
    seed: int

    def objective(self, boundary: int, points=None) -> ContourObjective:
        """The contour cost of pulsing ``points`` (default: the point grid) against boundary ``boundary``."""
        points = self.points if points is None else points
        return ContourObjective(self.beam, self.fields[boundary], points, self.center, self.eps)

    def to_json(self) -> dict:
        """The protocol's parameters for ``results.json``, in mm and degrees."""
        return {
            "beam_model": profile_name(self.beam),
            "beam": self.beam.parameters_mm(),
            "eps_mm": self.eps / MM,
            "low_cost_mm": LOW_COST / MM,
            "n_boundaries": len(self.bowls),
            "n_point_robots": len(self.points),
            "n_initial_angles_per_boundary": self.initial_angles.shape[1],
            "bowl_depth_mm": [bowl.depth / MM for bowl in self.bowls],
            "bowl_width_mm": [bowl.width / MM for bowl in self.bowls],
            "bowl_center_xy_mm": [list(np.asarray(bowl.center_xy) / MM) for bowl in self.bowls],
            "point_grid": f"{GRID_SIZE} x {GRID_SIZE}, {2 * GRID_HALF_WIDTH / MM:g} mm square",
            "field_spacing_mm": FIELD_SPACING / MM,
            "box_lower_deg": np.degrees(self.lower).tolist(),
            "box_upper_deg": np.degrees(self.upper).tolist(),
            "initial_angles_deg": np.degrees(self.initial_angles).tolist(),
            "seed": self.seed,
            "values_from_the_paper": list(PAPER_VALUES),
            "values_chosen_by_this_project": list(PROJECT_VALUES),
        }


def surface_grid(size: int = GRID_SIZE, half_width: float = GRID_HALF_WIDTH) -> np.ndarray:
    """Return the size x size grid of surface points (size^2, 3) on z = 0, metres."""
    axis = np.linspace(-half_width, half_width, size)
    return np.stack(np.meshgrid(axis, axis, [0.0], indexing="ij"), axis=-1).reshape(-1, 3)


def draw_bowl(axes, bowl: GaussianBowl, alpha: float) -> None:
    """Draw ``bowl``'s surface as a grey wireframe over the worked +-1.6 mm square on 3D ``axes``, in mm."""
    axis = np.linspace(-1.6 * MM, 1.6 * MM, 33)
    x, y = np.meshgrid(axis, axis, indexing="ij")
    z = bowl.height(np.column_stack((x.ravel(), y.ravel()))).reshape(x.shape)
    axes.plot_wireframe(x / MM, y / MM, z / MM, color="tab:gray", lw=0.4, alpha=alpha)


def project_protocol(seed: int = 0) -> Protocol:
    """Return the protocol (the paper's values and this project's, module docstring).

    The initial angles are drawn from ``numpy.random.default_rng(seed)``.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    bowls = project_bowls()
    fields = tuple(bowl.field(FIELD_LOWER, FIELD_UPPER, FIELD_SPACING) for bowl in bowls)
    rng = np.random.default_rng(int(seed))
    angles = rng.uniform(DEFAULT_LOWER, DEFAULT_UPPER, (len(bowls), INITIAL_ANGLES_PER_BOUNDARY, 3))
    return Protocol(
        beam=default_beam(),
        eps=PAPER_THRESHOLD,
        bowls=bowls,
        fields=fields,
        points=surface_grid(),
        center=np.zeros(3),
        initial_angles=angles,
        lower=DEFAULT_LOWER.copy(),
        upper=DEFAULT_UPPER.copy(),
        seed=int(seed),
    )
