r"""The best perpendicular plan: a linear-programming upper bound on completeness at an over-cut budget.

Perpendicular pulses superpose on a heightfield (:mod:`lasersim.planners.deconvolution`): a plan
of amplitudes :math:`a_k \ge 0` (m, the depth at the centre) on a lattice of centres :math:`c_k`
cuts column :math:`i` (at :math:`x_i`) by

.. math::

    \text{cut}_i = \sum_k a_k\,k(x_i - c_k), \qquad k(x) = d(|x|^2) / d(0),

the crater per unit amplitude (:func:`~lasersim.planners.deconvolution.crater_kernel`'s
:math:`k`, truncated where :math:`k <` ``cutoff``). With the column's reach :math:`\rho_i`
(reachable target thickness, m: :attr:`~lasersim.resection_metrics.ResectionGrid.reach`) and the
depth :math:`\kappa_i` of its first critical tissue (:meth:`~lasersim.resection_metrics.ResectionGrid.critical_depth`),
the linear programme (all columns of equal area, so completeness is a plain sum)

.. math::

    \max \sum_i r_i \quad\text{s.t.}\quad r_i \le \text{cut}_i,\ 0 \le r_i \le \rho_i,\quad
    o_i \ge \text{cut}_i - \rho_i,\ o_i \ge 0,\quad \sum_i o_i \le B \sum_i \rho_i,\quad
    \text{cut}_i \le \kappa_i,\quad a \ge 0

gives at its optimum :math:`r_i = \min(\text{cut}_i, \rho_i)` (the removed reachable target of
:mod:`lasersim.resection_metrics`), so :math:`\sum r / \sum \rho` is the completeness of the best
plan whose over-cut, counted per column as :math:`\max(\text{cut}_i - \rho_i, 0)`, stays within
the budget fraction :math:`B` of the target volume, and which cuts no critical tissue. It is
solved by HiGHS (``scipy.optimize.linprog(method="highs")``) on sparse matrices, in mm.

In what sense it is an upper bound, against every perpendicular plan scored by
:class:`~lasersim.resection_metrics.ResectionGrid` on the same columns:

- **Relaxed**: any number of pulses per centre and any amplitude (no pulse count, no per-pulse
  amplitude cap: :math:`a_k` is the sum of the pulses fired there), no budget of pulses, no
  stopping rule, the model known exactly (nominal, exact registration).
- **Over-cut counted exactly** where a column holds no target below its reach (then the tissue
  from :math:`\rho_i` down to :math:`\kappa_i` is healthy, and the cut never passes
  :math:`\kappa_i`). Where target lies below healthy tissue (``unreachable_target_mm3`` > 0) the
  metrics book a cut through it as target, not over-cut, so the programme over-counts over-cut
  there and is no longer a strict bound in those columns (none in the test split).
- **Centres**: only lattice nodes whose truncated support holds a target column enter the
  programme; any other centre adds cut only to columns without target (over-cut, never
  completeness), so leaving them out loses nothing.
- **Restricted** to centres on the lattice of ``pitch``: a finer lattice can only raise the
  bound (a lattice holding this one: every plan stays feasible); the convergence with pitch is
  measured, not proven.
- **Quadrature**: with ``stride`` > 1 the programme sees every ``stride``-th column (each
  standing for ``stride``^2 cells): the cut between them is not constrained.
- **Truncation**: the crater's tail beyond ``cutoff`` of its peak (for a Gaussian a fraction
  ``cutoff`` of each pulse's volume) is dropped: over-cut is under-counted by at most that
  fraction of the volume removed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from lasersim.errors import ParameterError
from lasersim.units import M_PER_MM, MM_PER_M
from lasersim.validation import as_array

MAX_NONZEROS = 20_000_000
"""Largest crater matrix (entries) a programme may allocate."""
_PRICE_TOLERANCE = 1e-7
"""A centre enters when its reduced cost is below minus this (objective in mm of column, per mm of amplitude)."""
_BATCH = 1000
"""Centres added per round of column generation, at most."""
HIGHS_METHODS = ("highs", "highs-ds", "highs-ipm")
"""The ``linprog`` methods the programme accepts (its matrices are sparse)."""


@dataclass(frozen=True)
class SuperpositionBound:
    """The optimum of the programme (module docstring).

    Attributes:
        completeness: the bound, removed reachable target / target volume (``credit`` included).
        credit: the reach of the columns below ``min_reach`` / target volume, counted as removed.
        overcut_fraction: the plan's over-cut (columns' max(cut - rho, 0)) / target volume.
        budget: the over-cut budget B it was solved at (a fraction of the target volume).
        centres: (N, 2) x, y of the plan's centres with a positive amplitude, m.
        amplitudes: (N,) their total amplitudes (the depth each cuts at its centre), m.
        x, y: axes of the programme's columns, m.
        cut: (len(y), len(x)) the plan's cut on those columns, m.
        size: (rows, variables, non-zeros) of the last restricted programme solved.
    """

    completeness: float
    credit: float
    overcut_fraction: float
    budget: float
    centres: np.ndarray
    amplitudes: np.ndarray
    x: np.ndarray
    y: np.ndarray
    cut: np.ndarray
    size: tuple[int, int, int]


def _support(beam, cutoff: float) -> tuple[float, float]:
    """Return the crater's support radius at ``cutoff`` of its peak (m), and the peak (m)."""
    peak = float(beam.radial_depth(np.zeros(1))[0])
    return float(beam.support_radius(cutoff * peak)), peak


def superposition_bounds(x, y, reach, beam, *, budgets=(0.01,), critical_depth=None, pitch: float = 2e-4,
                         stride: int = 1, cutoff: float = 1e-4, max_nonzeros: int = MAX_NONZEROS,
                         min_reach: float = 1e-7, method: str = "highs") -> list[SuperpositionBound]:
    """Solve the programme of the module docstring on the columns (x, y) of a lesion, at each budget.

    Args:
        x: (nx,) increasing, evenly spaced column x, m.
        y: (ny,) column y, m.
        reach: (ny, nx) reachable target thickness per column, m, >= 0 (beyond the grid: 0).
        beam: the perpendicular crater profile (:class:`~lasersim.beam_profile.BeamProfile`).
        critical_depth: (ny, nx) depth of the first critical tissue under each column, m (nan: none), or None.
        budgets: over-cut budgets B, fractions of the target volume, >= 0 each (solved in turn, each
            by column generation from the centres the previous one used).
        pitch: the centre lattice's pitch, m, > 0 (anchored at the first column).
        stride: use every ``stride``-th column in x and y, >= 1.
        cutoff: the crater is truncated below this fraction of its peak, in (0, 1).
        max_nonzeros: refuse a crater matrix larger than this.
        min_reach: columns of a smaller reach (m, > 0) are not target columns of the programme: their
            reach counts as removed (``credit``), their over-cut max(cut - rho, 0) is still charged.
        method: ``linprog``'s HiGHS method (``"highs"``, ``"highs-ds"``, ``"highs-ipm"``).

    Returns:
        One :class:`SuperpositionBound` per budget.

    Raises:
        ParameterError: a budget < 0 or not finite, a pitch not finite and > 0, a stride not an
            integer >= 1, a cutoff outside (0, 1), an unknown method, columns not evenly spaced, a
            negative or infinite critical depth, no target (reach all 0), a lattice or programme
            larger than ``max_nonzeros`` (checked before allocating), or one HiGHS fails to solve.
        ShapeError, NonFiniteError: bad arrays.
    """
    budgets = [float(value) for value in np.atleast_1d(np.asarray(budgets, dtype=np.float64))]
    if not budgets or not all(0.0 <= value < math.inf for value in budgets):
        raise ParameterError(f"budgets must be finite and >= 0 (at least one), got {budgets}")
    if not 0.0 < pitch < math.inf:
        raise ParameterError(f"pitch must be finite and > 0, got {pitch}")
    if not (isinstance(stride, (int, np.integer)) and stride >= 1):
        raise ParameterError(f"stride must be an integer >= 1, got {stride!r}")
    if not 0.0 < cutoff < 1.0:
        raise ParameterError(f"cutoff must be in (0, 1), got {cutoff}")
    if not max_nonzeros >= 1:
        raise ParameterError(f"max_nonzeros must be >= 1, got {max_nonzeros}")
    if method not in HIGHS_METHODS:
        raise ParameterError(f"method must be one of {list(HIGHS_METHODS)}, got {method!r}")
    x, y = as_array(x, "x", (None,)), as_array(y, "y", (None,))
    for name, axis in (("x", x), ("y", y)):
        steps = np.diff(axis)
        if len(axis) < 2 or not (steps > 0).all() or not np.allclose(steps, steps[0], rtol=1e-6, atol=0.0):
            raise ParameterError(f"{name} must hold at least 2 increasing, evenly spaced values")
    reach = as_array(reach, "reach", (len(y), len(x)))
    if (reach < 0.0).any():
        raise ParameterError("reach must be >= 0")
    crit = np.full(reach.shape, np.nan) if critical_depth is None else np.asarray(critical_depth, dtype=np.float64)
    if crit.shape != reach.shape:
        as_array(critical_depth, "critical_depth", reach.shape)  # raises the ShapeError
    if (crit < 0.0).any() or np.isinf(crit).any():
        raise ParameterError("critical_depth must be >= 0 and finite where given (nan: no critical tissue)")
    if not min_reach > 0.0:
        raise ParameterError(f"min_reach must be > 0, got {min_reach}")
    step = int(stride)
    x, y, reach, crit = x[::step], y[::step], reach[::step, ::step], crit[::step, ::step]
    if not (reach >= min_reach).any():
        raise ParameterError(f"empty target: no column has reach >= min_reach = {min_reach} m")
    dx, dy = float(np.mean(np.diff(x))), float(np.mean(np.diff(y)))
    radius, peak = _support(beam, cutoff)
    # pad the columns by the support radius (healthy, no critical tissue) so every cut is counted
    pad_x, pad_y = int(np.ceil(radius / dx)) + 1, int(np.ceil(radius / dy)) + 1
    reach = np.pad(reach, ((pad_y, pad_y), (pad_x, pad_x)))
    crit = np.pad(crit, ((pad_y, pad_y), (pad_x, pad_x)), constant_values=np.nan)
    x = x[0] + dx * np.arange(-pad_x, len(x) + pad_x)
    y = y[0] + dy * np.arange(-pad_y, len(y) + pad_y)
    # centres: lattice nodes within the support radius of a target column
    target = reach >= min_reach
    rows, cols = np.nonzero(target)
    tx, ty = x[cols], y[rows]
    lattice_nodes = ((tx.max() - tx.min() + 2 * radius) / pitch + 2) * ((ty.max() - ty.min() + 2 * radius) / pitch + 2)
    if lattice_nodes > max_nonzeros:  # checked before the lattice is allocated
        raise ParameterError(f"a {pitch:g} m lattice has about {lattice_nodes:.3g} centres (> max_nonzeros = "
                             f"{max_nonzeros}): raise pitch")
    lattice_x = x[0] + pitch * np.arange(int(np.floor((tx.min() - radius - x[0]) / pitch)),
                                         int(np.ceil((tx.max() + radius - x[0]) / pitch)) + 1)
    lattice_y = y[0] + pitch * np.arange(int(np.floor((ty.min() - radius - y[0]) / pitch)),
                                         int(np.ceil((ty.max() + radius - y[0]) / pitch)) + 1)
    near = _near_target(lattice_x, lattice_y, x, y, target, radius)
    cy, cx = np.nonzero(near)
    centres = np.column_stack((lattice_x[cx], lattice_y[cy]))
    half_x, half_y = int(np.floor(radius / dx)) + 1, int(np.floor(radius / dy)) + 1
    estimate = len(centres) * (2 * half_x + 1) * (2 * half_y + 1)
    if estimate > max_nonzeros:
        raise ParameterError(f"the programme needs about {estimate} crater entries (> max_nonzeros = "
                             f"{max_nonzeros}): raise pitch or stride")
    matrix = _crater_matrix(centres, x, y, beam, peak, radius, (half_x, half_y))
    touched = np.flatnonzero(matrix.getnnz(axis=1))
    k = matrix[touched].tocsc()
    rho = reach.ravel()[touched] * MM_PER_M
    is_target = target.ravel()[touched]
    kappa = np.nan_to_num(crit.ravel()[touched] * MM_PER_M, nan=np.inf)
    total = float(reach.sum()) * MM_PER_M
    credit = float(reach[~target].sum()) * MM_PER_M  # columns below min_reach: counted as removed
    # start from the lattice nodes over the target; later budgets start from the centres found so far
    on_target = _near_target(lattice_x, lattice_y, x, y, target, 0.0)[near]
    active = on_target if on_target.any() else np.ones(len(centres), bool)
    bounds = []
    for value in budgets:
        amplitudes, size = _column_generation(k, rho, is_target, kappa, value, total, active, method)
        cut_touched = k @ amplitudes
        cut = np.zeros(len(x) * len(y))
        cut[touched] = cut_touched * M_PER_MM
        used = amplitudes > 0.0
        bounds.append(SuperpositionBound(
            completeness=(float(np.minimum(cut_touched, rho)[is_target].sum()) + credit) / total,
            credit=credit / total,
            overcut_fraction=float(np.maximum(cut_touched - rho, 0.0).sum()) / total, budget=value,
            centres=centres[used], amplitudes=amplitudes[used] * M_PER_MM, x=x, y=y,
            cut=cut.reshape(len(y), len(x)), size=size))
    return bounds


def superposition_bound(x, y, reach, beam, *, budget: float = 0.01, **options) -> SuperpositionBound:
    """:func:`superposition_bounds` at one budget (a fraction of the target volume, >= 0)."""
    return superposition_bounds(x, y, reach, beam, budgets=(budget,), **options)[0]


def _near_target(lattice_x, lattice_y, x, y, target, radius: float) -> np.ndarray:
    """(len(lattice_y), len(lattice_x)) bool: the lattice nodes within ``radius`` of a target column."""
    from scipy.ndimage import distance_transform_edt

    dx, dy = x[1] - x[0], y[1] - y[0]
    distance = distance_transform_edt(~target, sampling=(dy, dx))
    ix = np.clip(np.round((lattice_x - x[0]) / dx).astype(np.intp), 0, len(x) - 1)
    iy = np.clip(np.round((lattice_y - y[0]) / dy).astype(np.intp), 0, len(y) - 1)
    slack = 0.5 * np.hypot(dx, dy)  # the node's distance to its nearest column
    return distance[np.ix_(iy, ix)] <= radius + slack


def _crater_matrix(centres, x, y, beam, peak: float, radius: float, half: tuple[int, int]) -> sparse.csc_matrix:
    """The crater matrix (columns x centres), per unit amplitude, entries below the cutoff dropped."""
    dx, dy = x[1] - x[0], y[1] - y[0]
    ox, oy = np.meshgrid(np.arange(-half[0], half[0] + 1), np.arange(-half[1], half[1] + 1))
    ox, oy = ox.ravel(), oy.ravel()
    ix = np.round((centres[:, 0] - x[0]) / dx).astype(np.intp)[:, None] + ox
    iy = np.round((centres[:, 1] - y[0]) / dy).astype(np.intp)[:, None] + oy
    s_sq = (x[np.clip(ix, 0, len(x) - 1)] - centres[:, :1]) ** 2 + (y[np.clip(iy, 0, len(y) - 1)] - centres[:, 1:]) ** 2
    keep = (s_sq <= radius**2) & (ix >= 0) & (ix < len(x)) & (iy >= 0) & (iy < len(y))
    value = beam.radial_depth(s_sq[keep]) / peak
    column = np.nonzero(keep)[0]
    return sparse.csc_matrix((value, (iy[keep] * len(x) + ix[keep], column)), shape=(len(x) * len(y), len(centres)))


def _restricted(k, rho, is_target, kappa, budget: float, total: float, method: str):
    """Solve the programme on the centres of ``k`` (rows: columns, mm); return (a, row duals, budget dual).

    The crater matrix enters once: variables (a, c, r, o), with c = cut on the target columns
    (an equality), r <= c, c - o <= rho there, cut - o <= 0 on the other columns, and the
    critical depth as the upper bound of c (target) or o (elsewhere: o >= cut, and the
    smallest o is the cut itself, so o <= kappa holds exactly when cut <= kappa can). The row
    duals are those of the rows each column's cut enters (scipy's marginals, <= 0 here).
    """
    target, other = np.flatnonzero(is_target), np.flatnonzero(~is_target)
    n_a, n_t, n_h = k.shape[1], len(target), len(other)
    eye_t, eye_h = sparse.identity(n_t, format="csr"), sparse.identity(n_h, format="csr")
    none = sparse.csr_matrix
    # variable order: a (n_a), c (n_t), r (n_t), o on target columns (n_t), o elsewhere (n_h)
    a_eq = sparse.hstack([k[target], -eye_t, none((n_t, 2 * n_t + n_h))], format="csr")
    a_ub = sparse.vstack([
        sparse.hstack([none((n_t, n_a)), -eye_t, eye_t, none((n_t, n_t + n_h))]),   # r - c <= 0
        sparse.hstack([none((n_t, n_a)), eye_t, none((n_t, n_t)), -eye_t, none((n_t, n_h))]),  # c - o <= rho
        sparse.hstack([k[other], none((n_h, 3 * n_t)), -eye_h]),                       # cut - o <= 0
        sparse.hstack([none((1, n_a + 2 * n_t)), np.ones((1, n_t + n_h))]),            # sum o <= B sum rho
    ], format="csr")
    b_ub = np.concatenate((np.zeros(n_t), rho[target], rho[other], [budget * total]))
    cost = np.concatenate((np.zeros(n_a + n_t), -np.ones(n_t), np.zeros(n_t + n_h)))
    upper = np.concatenate((np.full(n_a, np.inf), kappa[target], rho[target], np.full(n_t, np.inf), kappa[other]))
    result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(n_t),
                     bounds=np.column_stack((np.zeros(len(upper)), upper)), method=method)
    if result.status != 0:
        raise ParameterError(f"HiGHS did not solve the programme: {result.message}")
    duals = np.empty(len(rho))
    duals[target] = result.eqlin.marginals
    duals[other] = result.ineqlin.marginals[2 * n_t: 2 * n_t + n_h]
    size = (a_ub.shape[0] + a_eq.shape[0], a_ub.shape[1], a_ub.nnz + a_eq.nnz)
    return np.maximum(result.x[:n_a], 0.0), duals, float(result.ineqlin.marginals[-1]), size


def _column_generation(k: sparse.csc_matrix, rho, is_target, kappa, budget: float, total: float,
                       active: np.ndarray, method: str):
    r"""The programme over every centre of ``k``, solved on a growing set of centres (``active``, updated).

    Each round solves the programme on the active centres and the columns they or the target
    touch, extends its duals to every column (an untouched non-target column: the budget's
    dual, a feasible dual there since its o has reduced cost 0), and adds the centres of
    negative reduced cost :math:`-\sum_i k_{ij} y_i`; none left: the restricted optimum is
    the full programme's (LP duality).
    """
    while True:
        sub = k[:, active]
        rows = np.flatnonzero(is_target | (sub.getnnz(axis=1) > 0))
        amplitudes, duals, budget_dual, size = _restricted(sub[rows], rho[rows], is_target[rows], kappa[rows],
                                                           budget, total, method)
        y = np.full(len(rho), budget_dual)
        y[rows] = duals
        reduced = -(k.T @ y)
        reduced[active] = np.inf
        entering = np.flatnonzero(reduced < -_PRICE_TOLERANCE)
        if len(entering) == 0:
            full = np.zeros(k.shape[1])
            full[active] = amplitudes
            return full, size
        active[entering[np.argsort(reduced[entering])[:_BATCH]]] = True


def grid_superposition_bounds(grid, beam, **options) -> list[SuperpositionBound]:
    """:func:`superposition_bounds` on a :class:`~lasersim.resection_metrics.ResectionGrid`'s columns (reach, critical depth)."""
    return superposition_bounds(grid.x, grid.y, grid.reach, beam, critical_depth=grid.critical_depth(), **options)


__all__ = ["MAX_NONZEROS", "SuperpositionBound", "grid_superposition_bounds", "superposition_bound",
           "superposition_bounds"]
