"""One solve of the measurement model: scipy's trust-region reflective least squares.

The unknowns are scaled by their uncertainties (``x_scale``), the Jacobian is analytic
(:meth:`Problem.jacobian`), the loss robust (``soft_l1`` or ``huber``, ``f_scale`` the
instrument's standard uncertainty per coordinate) or ``linear``, and a parameter with a stated
tolerance is bounded to :data:`BOUND_FACTOR` half-widths of its band around the nominal value.

The covariance of the estimates is Huber's (1981) for an M-estimator, the one statsmodels'
RLM calls H1: with u = r / f_scale, psi(u) = u rho'(u^2) and psi'(u) = rho'(u^2) + 2 u^2
rho''(u^2) (scipy's rho of z = u^2),

    C = K^2 [sum (f_scale psi)^2 / (3 n - p)] / [mean psi']^2 (J^T J)^-1,
    K = 1 + (p / 3n) var(psi') / mean(psi')^2,

which for the linear loss is the familiar sum(r^2) / (3 n - p) (J^T J)^-1. Not scipy's ``cost``:
that is half the loss-weighted sum, and for a robust loss not a sum of squares at all.

A Gaussian prior on the parameters (``prior``: each free parameter's prior standard deviation,
centred on the value the problem holds) appends the rows f_scale (theta - centre) / width to
the residuals: the maximum a posteriori estimate with noise f_scale per coordinate (ridge
regression in the parameters' prior widths). The rows are under the same loss as the
measurements (a robust loss is quadratic while a parameter stays within about a prior width of
its centre). The covariance is then the linearised posterior's, C = (J^T J / s^2 + W^-2)^-1
with s^2 the H1 scale above (the noise the residuals show) and W the widths: no standard error
exceeds its prior's width.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from .problem import FRAME_SCALES, Problem, default_scale

__all__ = ["BOUND_FACTOR", "LOSSES", "FitResult", "Loss", "fit", "loss_slopes", "loss_weights",
           "m_covariance", "prior_rows", "scales_of"]

Array = NDArray[np.float64]
Loss = Literal["soft_l1", "huber", "linear"]

#: The robust losses (scipy's names) and the linear one.
LOSSES: tuple[Loss, ...] = ("soft_l1", "huber", "linear")
#: Bounds of a parameter with a stated tolerance: nominal +- this many half-widths of its band
#: (or sqrt(3) standard uncertainties): wide enough for a part far out of tolerance, narrow
#: enough to stop a solver wandering where the model means nothing.
BOUND_FACTOR = 10.0


def loss_weights(residuals: Array, loss: Loss, f_scale: float) -> Array:
    """The loss's weight rho'(z), z = (r / f_scale)^2, of each residual (1 for linear): how
    much of a least-squares residual's pull it keeps."""
    z = (np.asarray(residuals, dtype=np.float64) / f_scale) ** 2
    if loss == "soft_l1":
        return np.asarray(1.0 / np.sqrt(1.0 + z))
    if loss == "huber":
        return np.asarray(1.0 / np.sqrt(np.maximum(z, 1.0)))
    return np.ones_like(z)


def loss_slopes(residuals: Array, loss: Loss, f_scale: float) -> Array:
    """psi'(u) of each residual, u = r / f_scale: the slope of its influence (1 for linear;
    (1 + u^2)^-3/2 for soft_l1; 1 inside the Huber threshold, 0 beyond)."""
    z = (np.asarray(residuals, dtype=np.float64) / f_scale) ** 2
    if loss == "soft_l1":
        return np.asarray((1.0 + z) ** -1.5)
    if loss == "huber":
        return np.asarray(np.where(z <= 1.0, 1.0, 0.0))
    return np.ones_like(z)


def m_covariance(jac: Array, residuals: Array, loss: Loss, f_scale: float,
                 information: Array | None = None) -> Array:
    """Huber's H1 covariance of an M-estimate (see the module), shape (p, p); with a prior's
    precision ``information`` (p, p: W^-2, see the module), the linearised posterior's,
    (J^T J / s^2 + W^-2)^-1 with s^2 the H1 scale."""
    n, p = jac.shape
    w = loss_weights(residuals, loss, f_scale)
    slope = loss_slopes(residuals, loss, f_scale)
    mean = float(np.mean(slope))
    if not mean > 0:
        return np.full((p, p), np.inf)
    k = 1.0 + (p / n) * float(np.var(slope)) / mean**2
    scale2 = k**2 * float(np.sum((w * residuals) ** 2)) / max(n - p, 1) / mean**2
    try:
        if information is None:
            return np.asarray(scale2 * np.linalg.inv(jac.T @ jac))
        return np.asarray(np.linalg.inv(jac.T @ jac / scale2 + information))
    except np.linalg.LinAlgError:
        return np.full((p, p), np.inf)


@dataclasses.dataclass(frozen=True)
class FitResult:
    """One solve.

    Attributes
    ----------
    problem : Problem
    x : ndarray, shape (p,)
        The unknowns at the solution (rad, mm, parameter units).
    covariance : ndarray, shape (p, p)
        The estimates' covariance from the measurements' noise (Huber's H1).
    sigma : float
        The residuals' standard deviation per coordinate, sqrt(sum r^2 / (3 n - p)), mm.
    residuals : ndarray, shape (3 n,)
        measured - predicted, mm.
    weights : ndarray, shape (3 n,)
        The loss's weight of each residual.
    jacobian : ndarray, shape (3 n, p)
        d(residuals)/dx at the solution.
    success : bool
        scipy converged (and every posture can be assembled at the solution).
    message : str
    nfev : int
    at_bound : tuple of str
        Parameters whose estimate sits on a bound.
    loss, f_scale
        As solved.
    prior : ndarray or None
        The free parameters' prior widths, as solved (None: no prior).
    """

    problem: Problem
    x: Array
    covariance: Array
    sigma: float
    residuals: Array
    weights: Array
    jacobian: Array
    success: bool
    message: str
    nfev: int
    at_bound: tuple[str, ...]
    loss: Loss = "linear"
    f_scale: float = 1.0
    prior: Array | None = None

    @property
    def errors(self) -> Array:
        """|measured - predicted| per observation, mm."""
        return np.asarray(np.linalg.norm(self.residuals.reshape(-1, 3), axis=1))


def _bounds(problem: Problem) -> tuple[Array, Array]:
    lo = np.full(problem.size, -np.inf)
    hi = np.full(problem.size, np.inf)
    params = problem.mech.parameters
    for k, i in enumerate(problem.free):
        p = params[int(i)]
        if p.tolerance is not None and p.tolerance > 0:
            half = p.tolerance if p.tolerance_kind == "band" else p.tolerance * math.sqrt(3.0)
            lo[6 + k] = p.nominal - BOUND_FACTOR * half
            hi[6 + k] = p.nominal + BOUND_FACTOR * half
    return lo, hi


def scales_of(problem: Problem) -> Array:
    """Each unknown's scale: the frame's 1 mrad and 1 mm, each parameter's uncertainty."""
    params = problem.mech.parameters
    return np.concatenate([FRAME_SCALES, [default_scale(params[int(i)]) for i in problem.free]])


def prior_rows(problem: Problem, prior: Array | None, f_scale: float
                ) -> tuple[Array, Array]:
    """The prior's row weights f_scale / width of the unknowns it constrains (the frame's
    none), shape (p,), and their centres (the values the problem holds), shape (p,)."""
    weight = np.zeros(problem.size)
    centre = np.zeros(problem.size)
    if prior is not None:
        widths = np.asarray(prior, dtype=np.float64)
        if widths.shape != (len(problem.free),):
            raise ValueError(f"a prior of {widths.shape} widths for {len(problem.free)} free "
                             "parameters")
        with np.errstate(divide="ignore"):
            weight[6:] = np.where(np.isfinite(widths) & (widths > 0), f_scale / widths, 0.0)
        centre[6:] = problem.theta[problem.free]
    return weight, centre


def fit(problem: Problem, x0: Array, *, loss: Loss, f_scale: float,
        prior: Array | None = None) -> FitResult:
    """Solve one measurement model from ``x0``.

    ``prior``: each free parameter's prior standard deviation in its unit (inf: none),
    centred on the value ``problem`` holds for it (see the module); None: no prior."""
    lo, hi = _bounds(problem)
    margin = 1e-9 * np.where(np.isfinite(lo), hi - lo, 0.0)
    start = np.clip(np.asarray(x0, dtype=np.float64), lo + margin, hi - margin)
    weight, centre = prior_rows(problem, prior, f_scale)
    rows = np.flatnonzero(weight)
    extra = np.zeros((rows.size, problem.size))
    extra[np.arange(rows.size), rows] = weight[rows]

    def residuals(x: Array) -> Array:
        r = problem.residuals(x)
        return r if not rows.size else np.concatenate([r, weight[rows] * (x[rows] - centre[rows])])

    def jacobian(x: Array) -> Array:
        j = problem.jacobian(x)
        return j if not rows.size else np.vstack([j, extra])
    with np.errstate(all="ignore"):
        sol = least_squares(residuals, start, jac=jacobian, method="trf",
                            x_scale=scales_of(problem), loss=loss, f_scale=f_scale,
                            bounds=(lo, hi), xtol=1e-10, ftol=1e-12, gtol=1e-10,
                            max_nfev=50 * (problem.size + 1))
        x = np.asarray(sol.x, dtype=np.float64)
        assembled = bool(np.isfinite(problem.predict(x)).all())
        r = problem.residuals(x)
        w = loss_weights(r, loss, f_scale)
        jac = problem.jacobian(x)
        sigma2 = float(np.sum(r * r) / max(r.size - problem.size, 1))
        cov = m_covariance(jac, r, loss, f_scale,
                           np.diag((weight / f_scale) ** 2) if rows.size else None)
    at_bound = tuple(problem.names[k] for k in range(6, problem.size)
                     if np.isfinite(lo[k]) and (x[k] <= lo[k] + 2 * margin[k]
                                                or x[k] >= hi[k] - 2 * margin[k]))
    message = str(sol.message)
    if not assembled:
        message = ("the linkage cannot be assembled at some postures with the parameters the "
                   "solver reached; " + message)
    return FitResult(problem, x, np.asarray(cov, dtype=np.float64), math.sqrt(sigma2), r, w,
                     jac, bool(sol.status > 0) and assembled, message, int(sol.nfev), at_bound,
                     loss, f_scale,
                     None if prior is None else np.asarray(prior, dtype=np.float64))
