r"""Data-driven fit of a crater profile to cavity point clouds (paper II.B, III.A), with model selection.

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
incidence angle. The other models are fitted to the same (s, d) pairs:

- ``super_gaussian``: :math:`L\exp(-(s^2/(2\sigma^2))^p)`, Levenberg-Marquardt (:math:`p`
  clipped to :data:`~lasersim.super_gaussian.SHAPE_EXPONENT_RANGE`) on
  :math:`\ln L, \ln\sigma, \ln p` from the Gaussian fit's amplitude and the widths with the
  same half-depth radius for p = 0.6, 1, 1.6 and 2.5 (the best of the four);
- ``radial``: the monotone profile of :mod:`~lasersim.radial_beam` on
  :data:`RADIAL_INTERVALS` equal intervals from the axis to the farthest point (d = 0 there:
  the cloud must reach beyond the crater's rim), started by non-negative least squares on the
  monotone basis of smoothsteps (the interpolant with zero knot slopes: a sum with
  non-negative weights of steps from 1 to 0 over one interval), then refined by
  Levenberg-Marquardt on z with the depth decrements :math:`z^2 \ge 0`.

Standard errors of the parametric models come from the least-squares Jacobian,
:math:`\mathrm{cov}(\ln x) = \hat s^2 (J^\top J)^{-1}`, :math:`\hat s^2 = RSS/(N - P)`,
by the delta method :math:`SE(x) = x\,SE(\ln x)`; they treat points as independent, which
real clouds (one crater per pulse) are not, so read them as lower bounds.
:func:`fit_profile` fits one model or, with ``auto``, all three and chooses one
(:mod:`~lasersim.model_selection`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lasersim.beam import GaussianBeam
from lasersim.beam_profile import BeamProfile, axis_distance
from lasersim.clouds import CavityCloud
from lasersim.errors import DegenerateDataError, ParameterError
from lasersim.model_selection import DEFAULT_FOLDS, bic, choose_model, pulse_folds
from lasersim.radial_beam import RadialBeam, hermite_depth, pchip_slopes
from lasersim.rotation import PERPENDICULAR, incident_vector
from lasersim.super_gaussian import SHAPE_EXPONENT_RANGE, SuperGaussianBeam

MIN_POINTS = 3
MAX_TILT_DEG = 89.0
"""Largest tilt of the beam from the surface normal, deg: nearer grazing, d = P_z / v_z is meaningless."""
RADIAL_INTERVALS = 12
"""Knot intervals of the fitted radial profile (its parameters: one depth per knot but the last)."""
RADIAL_EVALUATIONS = 100
"""Evaluation budget of the radial refinement (near a zero decrement z^2 it only creeps on)."""
_SUPER_GAUSSIAN_STARTS = (0.6, 1.0, 1.6, 2.5)
MODELS = ("gaussian", "super_gaussian", "radial")
"""The models :func:`fit_profile` fits, simplest first; ``auto`` fits all and chooses."""


@dataclass(frozen=True)
class IncidentPlaneSamples:
    """The cloud projected to the incident planes.

    Attributes:
        s: (N,) distance of each point from its beam axis, metres.
        d: (N,) depth of cut along the beam, metres.
        group: (N,) index of each point's incidence angle in ``angles``.
        angles: (K, 3) distinct incidence angles, radians, sorted.
        pulse: (N,) pulse id of each point (the cloud's).
    """

    s: np.ndarray
    d: np.ndarray
    group: np.ndarray
    angles: np.ndarray
    pulse: np.ndarray


@dataclass(frozen=True)
class ModelFit:
    """One model fitted to a cloud.

    Attributes:
        model: the model's name (:data:`MODELS`).
        beam: the fitted profile.
        rmse: root mean square depth residual over all points, metres.
        heldout_rmse: RMSE of the points predicted from the other folds' fit (by pulse), metres;
            None with fewer than 2 pulses.
        n_parameters: free parameters of the fit.
        bic: N ln(RSS / N) + P ln N.
        standard_errors: standard error of each parameter of ``beam.parameters_mm()`` (mm or
            dimensionless); empty for the radial profile.
    """

    model: str
    beam: BeamProfile
    rmse: float
    heldout_rmse: float | None
    n_parameters: int
    bic: float
    standard_errors: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class BeamFit:
    """Result of :func:`fit_profile` (and :func:`fit_beam`), SI units.

    Attributes:
        model: the chosen model's name.
        beam: the chosen fitted profile.
        amplitude: its peak depth (L_G for the Gaussian), metres.
        sigma: its width sigma (Gaussian, super-Gaussian) or, for other profiles, the width of
            the Gaussian with the same peak and plane integral, metres.
        rmse: root mean square depth residual over all points, metres.
        n_points: number of points fitted.
        n_angles: number of distinct incidence angles.
        angles: (K, 3) the distinct incidence angles, radians.
        angle_points: (K,) points per angle.
        angle_rmse: (K,) residual RMS per angle, metres.
        initial_amplitude: L_G of the log-linear start, metres.
        initial_sigma: sigma_G of the log-linear start, metres.
        candidates: every fitted model, the chosen one included, in :data:`MODELS` order.
    """

    model: str
    beam: BeamProfile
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
    candidates: tuple[ModelFit, ...]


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
    return IncidentPlaneSamples(s, d, group, angles, cloud.pulses)


def _log_linear_start(s: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """Return (L_G, sigma_G) from weighted least squares of ln d on s^2 (Guo 2011)."""
    positive = d > 0.0
    if not positive.any():
        raise DegenerateDataError("no point lies below the surface (all at zero depth): nothing to fit")
    s_sq, depth = s[positive] ** 2, d[positive]
    scale = float(s_sq.max())
    if scale == 0.0 or float(np.ptp(s_sq)) <= 1e-12 * scale:
        raise DegenerateDataError(
            "all points below the surface lie at the same distance from the beam axis: "
            "sigma cannot be fitted"
        )
    design = depth[:, None] * np.column_stack((np.ones_like(s_sq), s_sq / scale))
    try:
        (log_amplitude, slope), *_ = np.linalg.lstsq(design, depth * np.log(depth), rcond=None)
    except np.linalg.LinAlgError as exc:
        raise DegenerateDataError(f"the log-linear start failed: {exc}") from None
    if not slope < 0.0:
        raise DegenerateDataError("the depth of cut does not decrease away from the beam axis")
    return math.exp(log_amplitude), math.sqrt(-scale / (2.0 * slope))


def _standard_errors(jacobian: np.ndarray, residuals: np.ndarray, values: dict[str, float]) -> dict[str, float]:
    """Delta-method standard errors of ``values`` from the residuals' Jacobian in their logarithms (N, P)."""
    dof = max(len(residuals) - len(values), 1)
    try:
        covariance = np.linalg.inv(jacobian.T @ jacobian) * float(residuals @ residuals) / dof
    except np.linalg.LinAlgError:
        return {name: math.inf for name in values}
    spread = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    return {name: value * float(se) for (name, value), se in zip(values.items(), spread)}


def _converged(solution) -> None:
    if not (solution.success and np.isfinite(solution.x).all()):
        raise DegenerateDataError(f"least squares did not converge: {solution.message}")


def _model_fit(model: str, beam: BeamProfile, s: np.ndarray, d: np.ndarray, n_parameters: int,
               standard_errors: dict[str, float]) -> ModelFit:
    residuals = beam.radial_depth(s * s) - d
    return ModelFit(model, beam, float(np.sqrt(np.mean(residuals**2))), None, n_parameters,
                    bic(residuals, n_parameters), standard_errors)


def _fit_gaussian(s: np.ndarray, d: np.ndarray, start: ModelFit | None = None) -> ModelFit:
    """The paper's fit: log-linear start, Levenberg-Marquardt on (ln L_G, ln sigma_G) (``start`` is not needed)."""
    from scipy.optimize import least_squares  # lazily: keeps ``import lasersim`` light

    amplitude0, sigma0 = _log_linear_start(s, d)
    # Dimensionless unknowns x = (ln(L_G / L0), ln(sigma_G / sigma0)), start at 0.
    s_sq = (s / sigma0) ** 2
    depth = d / amplitude0

    def residuals(x: np.ndarray) -> np.ndarray:
        return math.exp(x[0]) * np.exp(-0.5 * s_sq * math.exp(-2.0 * x[1])) - depth

    def jacobian(x: np.ndarray) -> np.ndarray:
        ratio = s_sq * math.exp(-2.0 * x[1])
        model = math.exp(x[0]) * np.exp(-0.5 * ratio)
        return np.column_stack((model, model * ratio))

    solution = least_squares(residuals, np.zeros(2), jac=jacobian, method="lm",
                             xtol=1e-14, ftol=1e-14, gtol=1e-14)
    _converged(solution)
    beam = GaussianBeam(amplitude0 * math.exp(solution.x[0]), sigma0 * math.exp(solution.x[1]))
    errors = _standard_errors(jacobian(solution.x) * amplitude0, solution.fun * amplitude0, beam.parameters_mm())
    return _model_fit("gaussian", beam, s, d, 2, errors)


def _fit_super_gaussian(s: np.ndarray, d: np.ndarray, start: ModelFit | None = None) -> ModelFit:
    """Levenberg-Marquardt on (ln L, ln sigma, ln p), the best of four starts or from ``start``'s fit."""
    from scipy.optimize import least_squares

    scale = _fit_gaussian(s, d).beam if start is None else start.beam
    amplitude0, sigma0 = scale.amplitude, scale.sigma
    half_sq = (s / sigma0) ** 2 / 2.0  # u at sigma0
    depth = d / amplitude0
    log_range = np.log(SHAPE_EXPONENT_RANGE)

    def shape_exponent(x: np.ndarray) -> float:  # clipped to the supported range: flat beyond it
        return math.exp(min(max(x[2], log_range[0]), log_range[1]))

    def parts(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        u = half_sq * math.exp(-2.0 * x[1])
        p = shape_exponent(x)
        power = np.power(u, p)
        return u, power, math.exp(x[0]) * np.exp(-power), p

    def residuals(x: np.ndarray) -> np.ndarray:
        return parts(x)[2] - depth

    def jacobian(x: np.ndarray) -> np.ndarray:
        u, power, model, p = parts(x)
        weighted = np.where(power < 700.0, model * power, 0.0)  # m t -> 0 where exp(-t) underflows
        log_u = np.log(u, out=np.zeros_like(u), where=u > 0.0)
        return np.column_stack((model, 2.0 * p * weighted, -p * weighted * log_u))

    if start is None:  # same half-depth radius as the Gaussian: sigma = sigma0 ln(2)^(1/2 - 1/(2 p0))
        starts = [[0.0, (0.5 - 0.5 / p0) * math.log(math.log(2.0)), math.log(p0)] for p0 in _SUPER_GAUSSIAN_STARTS]
    else:
        starts = [[0.0, 0.0, math.log(start.beam.shape_exponent)]]
    best = None
    for x0 in starts:
        solution = least_squares(residuals, x0, jac=jacobian, method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12)
        if np.isfinite(solution.x).all() and (best is None or solution.cost < best.cost):
            best = solution
    _converged(best)
    beam = SuperGaussianBeam(amplitude0 * math.exp(best.x[0]), sigma0 * math.exp(best.x[1]), shape_exponent(best.x))
    errors = _standard_errors(jacobian(best.x) * amplitude0, best.fun * amplitude0, beam.parameters_mm())
    return _model_fit("super_gaussian", beam, s, d, 3, errors)


def _smoothstep_basis(knots: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Return B (N, K): B_j = 1 before knot j-1, a smoothstep down to 0 over interval j-1, 0 after."""
    t = np.clip((s[:, None] - knots[None, :-1]) / np.diff(knots)[None, :], 0.0, 1.0)
    return 1.0 - t * t * (3.0 - 2.0 * t)


def _radial_jacobian(knots: np.ndarray, depths: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Return d d(s_i) / d depths_k (N, K + 1) of the monotone interpolant, PCHIP slopes included."""
    n_knots = len(knots)
    h = np.diff(knots)
    secant = np.diff(depths) / h
    # d slope / d depth (K + 1, K + 1): interior slopes are weighted harmonic means of the secants.
    slope_jacobian = np.zeros((n_knots, n_knots))
    a, b = secant[:-1], secant[1:]
    w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
    same = a * b > 0.0
    a_safe, b_safe = np.where(same, a, 1.0), np.where(same, b, 1.0)
    denominator = (w1 / a_safe + w2 / b_safe) ** 2
    dm_da = np.where(same, (w1 + w2) * w1 / a_safe**2 / denominator, 0.0)
    dm_db = np.where(same, (w1 + w2) * w2 / b_safe**2 / denominator, 0.0)
    for k in range(1, n_knots - 1):  # a = (y_k - y_{k-1}) / h_{k-1}, b = (y_{k+1} - y_k) / h_k
        slope_jacobian[k, k - 1] -= dm_da[k - 1] / h[k - 1]
        slope_jacobian[k, k] += dm_da[k - 1] / h[k - 1] - dm_db[k - 1] / h[k]
        slope_jacobian[k, k + 1] += dm_db[k - 1] / h[k]
    clipped = np.minimum(s, knots[-1])
    k = np.clip(np.searchsorted(knots, clipped, side="right") - 1, 0, n_knots - 2)
    t = (clipped - knots[k]) / h[k]
    u = 1.0 - t
    rows = np.arange(len(s))
    by_depth = np.zeros((len(s), n_knots))
    by_slope = np.zeros((len(s), n_knots))
    by_depth[rows, k] = (1.0 + 2.0 * t) * u * u
    by_depth[rows, k + 1] = t * t * (3.0 - 2.0 * t)
    by_slope[rows, k] = h[k] * t * u * u
    by_slope[rows, k + 1] = -h[k] * t * t * u
    return by_depth + by_slope @ slope_jacobian


def _fit_radial(s: np.ndarray, d: np.ndarray, start: ModelFit | None = None) -> ModelFit:
    """Non-negative least squares start on the smoothstep basis (or ``start``'s profile), then least squares."""
    from scipy.optimize import least_squares, nnls

    knots = np.linspace(0.0, float(s.max()), RADIAL_INTERVALS + 1)
    if start is None:
        weights, _ = nnls(_smoothstep_basis(knots, s), d)
    else:
        weights = -np.diff(start.beam.radial_depth(knots**2))
    scale = float(weights.sum())
    if not scale > 0.0:
        raise DegenerateDataError("no monotone profile with a positive depth fits the cloud")
    depth = d / scale
    # Unknowns z with decrements z^2 >= 0 (Levenberg-Marquardt, unconstrained); depths = C z^2.
    cumulative = np.triu(np.ones((RADIAL_INTERVALS + 1, RADIAL_INTERVALS)))

    def residuals(z: np.ndarray) -> np.ndarray:
        depths = cumulative @ (z * z)
        return hermite_depth(knots, depths, pchip_slopes(knots, depths), s) - depth

    def jacobian(z: np.ndarray) -> np.ndarray:
        return _radial_jacobian(knots, cumulative @ (z * z), s) @ cumulative * (2.0 * z)

    solution = least_squares(residuals, np.sqrt(np.maximum(weights / scale, 0.0)), jac=jacobian, method="lm",
                             max_nfev=RADIAL_EVALUATIONS)
    # Any finite z is a monotone profile; a refinement stopped by its evaluation budget is still one.
    if not np.isfinite(solution.x).all():
        raise DegenerateDataError(f"least squares did not converge: {solution.message}")
    depths = cumulative @ (solution.x * solution.x) * scale
    if not depths[0] > 0.0:
        raise DegenerateDataError("no monotone profile with a positive depth fits the cloud")
    return _model_fit("radial", RadialBeam(knots, depths), s, d, RADIAL_INTERVALS, {})


FITTERS: dict[str, Callable[..., ModelFit]] = {
    "gaussian": _fit_gaussian,
    "super_gaussian": _fit_super_gaussian,
    "radial": _fit_radial,
}


def _heldout(fitter, samples: IncidentPlaneSamples, folds: np.ndarray | None, start: ModelFit) -> np.ndarray | None:
    """Residuals of each fold's points under the fit to the other folds (N,), or None without folds.

    Each fold's fit starts from the fit to all points ``start``.
    """
    if folds is None:
        return None
    errors = np.empty_like(samples.d)
    for fold in range(int(folds.max()) + 1):
        test = folds == fold
        try:
            beam = fitter(samples.s[~test], samples.d[~test], start).beam
        except DegenerateDataError:
            return None
        errors[test] = beam.radial_depth(samples.s[test] ** 2) - samples.d[test]
    return errors


def fit_profile(cloud: CavityCloud, model: str = "gaussian", v0=PERPENDICULAR, folds: int = DEFAULT_FOLDS) -> BeamFit:
    """Fit a crater profile to a cavity cloud, the paper's way (module docstring).

    Args:
        cloud: measured points, incidence angles and pulses (ablation centre at the origin,
            surface z = 0).
        model: ``gaussian``, ``super_gaussian``, ``radial`` or ``auto`` (all three, chosen by
            held-out RMSE, the simpler within noise: :mod:`~lasersim.model_selection`).
        v0: the rotation model's initial incident vector.
        folds: folds of the held-out error, by pulse.

    Raises:
        ParameterError: an unknown model.
        DegenerateDataError: fewer than 3 points, no point below the surface (all at zero
            depth), no spread in s among the points below it, a depth that does not fall
            off away from the axis, a grazing incidence angle, or no convergence.
    """
    if model not in (*MODELS, "auto"):
        raise ParameterError(f"unknown model {model!r}; expected one of {', '.join(MODELS)}, auto")
    if len(cloud) < MIN_POINTS:
        raise DegenerateDataError(f"need at least {MIN_POINTS} points to fit, got {len(cloud)}")
    samples = incident_plane_samples(cloud, v0)
    amplitude0, sigma0 = _log_linear_start(samples.s, samples.d)
    fold_of = pulse_folds(samples.pulse, folds)
    names = MODELS if model == "auto" else (model,)
    candidates = []
    heldout = {}
    for name in names:
        fit = FITTERS[name](samples.s, samples.d)
        heldout[name] = _heldout(FITTERS[name], samples, fold_of, fit)
        rmse = None if heldout[name] is None else float(np.sqrt(np.mean(heldout[name] ** 2)))
        candidates.append(ModelFit(fit.model, fit.beam, fit.rmse, rmse, fit.n_parameters, fit.bic, fit.standard_errors))
    chosen_name = choose_model(heldout, {c.model: c.n_parameters for c in candidates},
                               {c.model: c.bic for c in candidates}, samples.pulse)
    chosen = next(c for c in candidates if c.model == chosen_name)
    residual = chosen.beam.radial_depth(samples.s**2) - samples.d
    counts = np.bincount(samples.group, minlength=len(samples.angles))
    per_angle = np.bincount(samples.group, weights=residual**2, minlength=len(samples.angles))
    beam = chosen.beam
    return BeamFit(
        model=chosen.model,
        beam=beam,
        amplitude=beam.amplitude,
        sigma=getattr(beam, "sigma", None) or beam.equivalent_sigma(),
        rmse=chosen.rmse,
        n_points=len(cloud),
        n_angles=len(samples.angles),
        angles=samples.angles,
        angle_points=counts,
        angle_rmse=np.sqrt(per_angle / counts),
        initial_amplitude=amplitude0,
        initial_sigma=sigma0,
        candidates=tuple(candidates),
    )


def fit_beam(cloud: CavityCloud, v0=PERPENDICULAR) -> BeamFit:
    """Fit the paper's Gaussian (L_G, sigma_G) to a cavity cloud: :func:`fit_profile` with ``gaussian``."""
    return fit_profile(cloud, "gaussian", v0)
