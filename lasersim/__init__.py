"""lasersim: a MuJoCo simulator for robotic laser surgery (core: numpy, scipy; edt lazily for masks, numba to carve)."""

from lasersim.beam import GaussianBeam
from lasersim.beam_profile import BeamProfile, axis_distance, heron_axis_distance
from lasersim.blob_lesion import Blob
from lasersim.boundaries import GaussianBowl, SlopedMargin, project_bowls
from lasersim.clouds import (
    CavityCloud,
    read_cavity_array,
    read_cavity_cloud,
    read_cavity_csv,
    read_cavity_ply,
    synthetic_cavity_clouds,
    write_cavity_csv,
)
from lasersim.critical_lesion import NearCritical
from lasersim.depth_lesion import DepthLesion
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
from lasersim.fitting import BeamFit, IncidentPlaneSamples, ModelFit, fit_beam, fit_profile, incident_plane_samples
from lasersim.lesion import LESIONS, Lesion, lesion_from_config, register_lesion
from lasersim.lesion_generators import GENERATORS, generate, register_generator
from lasersim.lesion_splits import read_manifest, split_lesions, train_lesion
from lasersim.objective import ContourObjective
from lasersim.obstacle_cost import PAPER_THRESHOLD, ObstacleCost
from lasersim.parameters import LaserParameters, append_laser_row, default_beam, laser_parameters, laser_table
from lasersim.policy import Policy, PulseCommand, SurgeryView
from lasersim.policy_registry import make_policy, policy_names, register_policy
from lasersim.profiles import PROFILES, make_profile, profile_class, profile_from_spec, profile_name, register_profile
from lasersim.radial_beam import RadialBeam
from lasersim.resection_metrics import METRIC_KEYS, ResectionGrid, resection_metrics
from lasersim.rotation import (
    PERPENDICULAR,
    angle_between,
    angles_from_direction,
    incident_vector,
    incident_vector_and_jacobian,
    incident_vector_jacobian,
    rotation_matrix,
)
from lasersim.scan import LesionScan, ScanLesion, load_scan, save_scan
from lasersim.sdf import SignedDistanceField
from lasersim.sloped_lesion import SlopedPocket
from lasersim.terraced_lesion import Terraced
from lasersim.super_gaussian import SuperGaussianBeam
from lasersim.tissue import PulseResult, PulseVolumes, SignedField, TargetEverywhere, TissueState

__all__ = [
    "BeamFit",
    "BeamProfile",
    "Blob",
    "CavityCloud",
    "ConfigError",
    "ContourObjective",
    "DataFormatError",
    "DegenerateDataError",
    "DepthLesion",
    "EmptyInputError",
    "GENERATORS",
    "GaussianBeam",
    "GaussianBowl",
    "IncidentPlaneSamples",
    "LESIONS",
    "LaserParameters",
    "LasersimError",
    "Lesion",
    "LesionScan",
    "METRIC_KEYS",
    "ModelFit",
    "NearCritical",
    "NonFiniteError",
    "ObstacleCost",
    "PAPER_THRESHOLD",
    "PERPENDICULAR",
    "PROFILES",
    "ParameterError",
    "Policy",
    "PulseCommand",
    "PulseResult",
    "PulseVolumes",
    "RadialBeam",
    "ResectionGrid",
    "ScanLesion",
    "ShapeError",
    "SignedDistanceField",
    "SignedField",
    "SlopedMargin",
    "SlopedPocket",
    "SuperGaussianBeam",
    "SurgeryView",
    "TargetEverywhere",
    "Terraced",
    "TissueState",
    "UnreachablePoseError",
    "angle_between",
    "angles_from_direction",
    "append_laser_row",
    "axis_distance",
    "default_beam",
    "fit_beam",
    "fit_profile",
    "generate",
    "heron_axis_distance",
    "incident_plane_samples",
    "incident_vector",
    "incident_vector_and_jacobian",
    "incident_vector_jacobian",
    "laser_parameters",
    "laser_table",
    "lesion_from_config",
    "load_scan",
    "make_policy",
    "make_profile",
    "profile_from_spec",
    "policy_names",
    "profile_class",
    "profile_name",
    "project_bowls",
    "read_cavity_array",
    "read_cavity_cloud",
    "read_cavity_csv",
    "read_cavity_ply",
    "read_manifest",
    "register_generator",
    "register_lesion",
    "register_policy",
    "register_profile",
    "resection_metrics",
    "rotation_matrix",
    "save_scan",
    "split_lesions",
    "synthetic_cavity_clouds",
    "train_lesion",
    "write_cavity_csv",
]
