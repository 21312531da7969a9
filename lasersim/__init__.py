"""lasersim: a MuJoCo simulator for robotic laser surgery (core layer: numpy and scipy only)."""

from lasersim.beam import GaussianBeam, axis_distance, heron_axis_distance
from lasersim.boundaries import GaussianBowl, SlopedMargin, project_bowls
from lasersim.clouds import CavityCloud, read_cavity_csv, synthetic_cavity_clouds, write_cavity_csv
from lasersim.errors import (
    ConfigError,
    DataFormatError,
    DegenerateDataError,
    EmptyInputError,
    LasersimError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    UnreachablePoseError,
)
from lasersim.fitting import BeamFit, IncidentPlaneSamples, fit_beam, incident_plane_samples
from lasersim.objective import ContourObjective
from lasersim.obstacle_cost import PAPER_THRESHOLD, ObstacleCost
from lasersim.parameters import LaserParameters, default_beam, laser_parameters, laser_table
from lasersim.rotation import (
    PERPENDICULAR,
    angle_between,
    angles_from_direction,
    incident_vector,
    incident_vector_and_jacobian,
    incident_vector_jacobian,
    rotation_matrix,
)
from lasersim.sdf import SignedDistanceField
from lasersim.tissue import PulseVolumes, SignedField, TissueState

__all__ = [
    "BeamFit",
    "CavityCloud",
    "ConfigError",
    "ContourObjective",
    "DataFormatError",
    "DegenerateDataError",
    "EmptyInputError",
    "GaussianBeam",
    "GaussianBowl",
    "IncidentPlaneSamples",
    "LaserParameters",
    "LasersimError",
    "NonFiniteError",
    "ObstacleCost",
    "PAPER_THRESHOLD",
    "PERPENDICULAR",
    "ParameterError",
    "PulseVolumes",
    "ShapeError",
    "SignedDistanceField",
    "SignedField",
    "SlopedMargin",
    "TissueState",
    "UnreachablePoseError",
    "angle_between",
    "angles_from_direction",
    "axis_distance",
    "default_beam",
    "fit_beam",
    "heron_axis_distance",
    "incident_plane_samples",
    "incident_vector",
    "incident_vector_and_jacobian",
    "incident_vector_jacobian",
    "laser_parameters",
    "laser_table",
    "project_bowls",
    "read_cavity_csv",
    "rotation_matrix",
    "synthetic_cavity_clouds",
    "write_cavity_csv",
]
