"""lasersim: a MuJoCo simulator for robotic laser surgery (core layer: numpy and scipy only)."""

from lasersim.beam import GaussianBeam, axis_distance, heron_axis_distance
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
from lasersim.parameters import LaserParameters, default_beam, laser_parameters, laser_table
from lasersim.rotation import (
    PERPENDICULAR,
    angles_from_direction,
    incident_vector,
    incident_vector_jacobian,
    rotation_matrix,
)

__all__ = [
    "PERPENDICULAR",
    "ConfigError",
    "DataFormatError",
    "DegenerateDataError",
    "EmptyInputError",
    "GaussianBeam",
    "LaserParameters",
    "LasersimError",
    "NonFiniteError",
    "ParameterError",
    "ShapeError",
    "UnreachablePoseError",
    "angles_from_direction",
    "axis_distance",
    "default_beam",
    "heron_axis_distance",
    "incident_vector",
    "incident_vector_jacobian",
    "laser_parameters",
    "laser_table",
    "rotation_matrix",
]
