r"""Data-driven fit of the Gaussian beam (L_G, sigma_G) to cavity point clouds (paper II.B, III.A).

With the ablation centre at the origin and the surface before the pulse at
z = 0, a measured point is :math:`P = q + v\,d` for a surface point :math:`q`
(:math:`q_z = 0`). Projected to the incident plane (perpendicular to the beam),
each point gives a pair

.. math::

    s = \lVert P \times v \rVert = \lVert q \times v \rVert, \qquad d = P_z / v_z,

the distance from the beam axis (the same before and after ablation, since the
point moves along v) and the depth of cut. The fit then follows the paper:

1. log-linear start (Guo 2011): :math:`\ln d = \ln L_G - s^2 / (2\sigma_G^2)` is linear
   in :math:`s^2`; weighted least squares with weights :math:`d^2` over the points with
   :math:`d > 0`;
2. non-linear least squares (:func:`scipy.optimize.least_squares`, Levenberg-Marquardt,
   on :math:`\ln L_G, \ln \sigma_G`) of the residuals
   :math:`r = L_G \exp(-s^2/(2\sigma_G^2)) - d` over all points.

The RMSE is :math:`\sqrt{\overline{r^2}}` (the paper's "re-projected RMSE"), also per
incidence angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lasersim.beam import GaussianBeam, axis_distance
from lasersim.clouds import CavityCloud
from lasersim.errors import DegenerateDataError
from lasersim.rotation import PERPENDICULAR, incident_vector

MIN_POINTS = 3
MAX_TILT_DEG = 89.0
"""Largest tilt of the beam from the surface normal, deg: nearer grazing, d = P_z / v_z is meaningless."""


@dataclass(frozen=True)
class IncidentPlaneSamples:
    """The cloud projected to the incident planes.

    Attributes:
        s: (N,) distance of each point from its beam axis, metres.
        d: (N,) depth of cut along the beam, metres.
        group: (N,) index of each point's incidence angle in ``angles``.
        angles: (K, 3) distinct incidence angles, radians, sorted.
    """

    s: np.ndarray
    d: np.ndarray
    group: np.ndarray
    angles: np.ndarray


@dataclass(frozen=True)
class BeamFit:
    """Result of :func:`fit_beam`, SI units.

    Attributes:
        amplitude: fitted L_G, metres.
        sigma: fitted sigma_G, metres.
        rmse: root mean square depth residual over all points, metres.
        n_points: number of points fitted.
        n_angles: number of distinct incidence angles.
        angles: (K, 3) the distinct incidence angles, radians.
        angle_points: (K,) points per angle.
        angle_rmse: (K,) residual RMS per angle, metres.
        initial_amplitude: L_G of the log-linear start, metres.
        initial_sigma: sigma_G of the log-linear start, metres.
    """

    amplitude: float
    sigma: float
    rmse: float
    n_points: int
    n_angles: int
    angles: np.ndarray
    angle_points: np.ndarray
    angle_rmse: np.ndarray
    initial_amplitude: float
    initial_sigma: float

    @property
    def beam(self) -> GaussianBeam:
        """The fitted beam."""
        return GaussianBeam(self.amplitude, self.sigma)


def incident_plane_samples(cloud: CavityCloud, v0=PERPENDICULAR) -> IncidentPlaneSamples:
    """Project every measured point to its incident plane: (s, d) pairs, grouped by angle.

    Raises:
        DegenerateDataError: an incidence angle within 1 deg of grazing the surface or
            pointing away from it.
    """
    angles, group = np.unique(cloud.angles, axis=0, return_inverse=True)
    group = group.reshape(-1)
    s = np.empty(len(cloud))
    d = np.empty(len(cloud))
    for k, theta in enumerate(angles):
        v = incident_vector(theta, v0)
        if -v[2] < math.cos(math.radians(MAX_TILT_DEG)):
            raise DegenerateDataError(
                f"incidence angle {np.round(np.degrees(theta), 6).tolist()} deg gives v = "
                f"{np.round(v, 6).tolist()}: more than {MAX_TILT_DEG} deg off the surface normal "
                "or pointing away from the surface"
            )
        members = group == k
        points = cloud.points[members]
        s[members] = axis_distance(points, np.zeros(3), v)
        d[members] = points[:, 2] / v[2]
    return IncidentPlaneSamples(s, d, group, angles)


def _log_linear_start(s: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """Return (L_G, sigma_G) from weighted least squares of ln d on s^2 (Guo 2011)."""
    positive = d > 0.0
    s_sq, depth = s[positive] ** 2, d[positive]
    scale = float(s_sq.max())
    if scale == 0.0 or float(np.ptp(s_sq)) <= 1e-12 * scale:
        raise DegenerateDataError(
            "all points below the surface lie at the same distance from the beam axis: "
            "sigma cannot be fitted"
        )
    design = depth[:, None] * np.column_stack((np.ones_like(s_sq), s_sq / scale))
    (log_amplitude, slope), *_ = np.linalg.lstsq(design, depth * np.log(depth), rcond=None)
    if not slope < 0.0:
        raise DegenerateDataError("the depth of cut does not decrease away from the beam axis")
    return math.exp(log_amplitude), math.sqrt(-scale / (2.0 * slope))


def fit_beam(cloud: CavityCloud, v0=PERPENDICULAR) -> BeamFit:
    """Fit (L_G, sigma_G) to a cavity cloud, the paper's way (module docstring).

    Args:
        cloud: measured points and incidence angles (ablation centre at the origin,
            surface z = 0).
        v0: the rotation model's initial incident vector.

    Raises:
        DegenerateDataError: fewer than 3 points, no point below the surface (all at zero
            depth), no spread in s among the points below it, a depth that does not fall
            off away from the axis, a grazing incidence angle, or no convergence.
    """
    from scipy.optimize import least_squares  # lazily: keeps ``import lasersim`` light

    if len(cloud) < MIN_POINTS:
        raise DegenerateDataError(f"need at least {MIN_POINTS} points to fit, got {len(cloud)}")
    samples = incident_plane_samples(cloud, v0)
    if not (samples.d > 0.0).any():
        raise DegenerateDataError("no point lies below the surface (all at zero depth): nothing to fit")
    amplitude0, sigma0 = _log_linear_start(samples.s, samples.d)

    # Dimensionless unknowns x = (ln(L_G / L0), ln(sigma_G / sigma0)), start at 0.
    s_sq = (samples.s / sigma0) ** 2
    depth = samples.d / amplitude0

    def residuals(x: np.ndarray) -> np.ndarray:
        return math.exp(x[0]) * np.exp(-0.5 * s_sq * math.exp(-2.0 * x[1])) - depth

    def jacobian(x: np.ndarray) -> np.ndarray:
        ratio = s_sq * math.exp(-2.0 * x[1])
        model = math.exp(x[0]) * np.exp(-0.5 * ratio)
        return np.column_stack((model, model * ratio))

    solution = least_squares(residuals, np.zeros(2), jac=jacobian, method="lm",
                             xtol=1e-14, ftol=1e-14, gtol=1e-14)
    if not (solution.success and np.isfinite(solution.x).all()):
        raise DegenerateDataError(f"least squares did not converge: {solution.message}")
    residual = solution.fun * amplitude0
    counts = np.bincount(samples.group, minlength=len(samples.angles))
    per_angle = np.bincount(samples.group, weights=residual**2, minlength=len(samples.angles))
    return BeamFit(
        amplitude=amplitude0 * math.exp(solution.x[0]),
        sigma=sigma0 * math.exp(solution.x[1]),
        rmse=float(np.sqrt(np.mean(residual**2))),
        n_points=len(cloud),
        n_angles=len(samples.angles),
        angles=samples.angles,
        angle_points=counts,
        angle_rmse=np.sqrt(per_angle / counts),
        initial_amplitude=amplitude0,
        initial_sigma=sigma0,
    )
