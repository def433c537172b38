"""GUM linear propagation (JCGM 100; JCGM 102 for the 2-D point), vectorised over postures.

With the sensitivities C = dy/dx (2 x N, :func:`.model.sensitivities`) and the inputs'
covariance U_x: the point's covariance U_y = C U_x C^T; per input and coordinate the
contribution u_i(y_j) = |c_ji| u(x_i) and its share u_i(y_j)^2 / sum_i u_i(y_j)^2 (of the
independent part: with correlated inputs the covariance terms are not a share of anyone's);
the combined standard uncertainty u(y_j) = sqrt(U_y[j, j]); the effective degrees of freedom by
Welch-Satterthwaite, nu_eff = u^4 / sum_i u_i^4 / nu_i (G.4.1 assumes independence; see
below); the
coverage factor k = t_p(nu_eff) for p = 95.45 % (k = 2 for infinite degrees of freedom) and
the expanded uncertainty U = k u; and the 95 % coverage ellipse of the point (JCGM 102 6.5:
(y - ybar)^T U_y^-1 (y - ybar) <= chi2_2(0.95) = 5.991), its semi-axes and the major axis's
angle from the plane's first axis. The ellipse takes the degrees of freedom as infinite (JCGM
102's Hotelling form for finite ones is not applied: with few degrees of freedom it is too
small, and the Monte Carlo is the check). Welch-Satterthwaite is refused only when an input of
finite degrees of freedom correlates with another (correlated inputs of infinite degrees of
freedom, a calibration's estimates say, add nothing to its sum).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from .._display import Table, Tabular, result_repr
from .._linalg import condition_number
from ..errors import InvalidInputError, UnreachableError
from ..mechanism import Mechanism, MechanismBase, PlanarMechanism, as_mechanism, display_unit
from .budget import Budget
from .model import sensitivities

__all__ = ["COVERAGE", "ELLIPSE_PROBABILITY", "GumResult", "gum", "gum_map"]

Array = NDArray[np.float64]

#: Coverage probability of the expanded uncertainty: k = 2 for a normal output.
COVERAGE = float(stats.norm.cdf(2.0) - stats.norm.cdf(-2.0))   # 0.9545
#: Coverage probability of the ellipse.
ELLIPSE_PROBABILITY = 0.95


@dataclasses.dataclass(frozen=True)
class GumResult(Tabular):
    """The GUM at one or many postures (leading shape ``...``).

    In a notebook: a short ``repr``, an HTML table and ``to_frame()``: at one posture its
    budget (each input's sensitivity, contribution and share, indexed by name); at many, one
    row per posture (its point, u, U and U in the least certain direction).

    Attributes
    ----------
    budget : Budget
    axes : tuple of str
        The point's coordinates (``x, z`` or ``x, y``).
    frame : str
    point : ndarray, shape (..., 2)
        mm, in ``frame``.
    sensitivity : ndarray, shape (..., 2, N)
        dy/dx_i in mm per the input's unit.
    covariance : ndarray, shape (..., 2, 2)
        mm^2.
    contribution : ndarray, shape (..., N, 2)
        |c_ji| u(x_i), mm.
    share : ndarray, shape (..., N, 2)
        Of the independent variance.
    u : ndarray, shape (..., 2)
        Combined standard uncertainty per coordinate, mm.
    dof_eff : ndarray, shape (..., 2), or None
        Welch-Satterthwaite (inf where every contribution's is); None with correlated inputs.
    dof_reason : str
    k, U : ndarray, shape (..., 2)
        Coverage factor and expanded uncertainty (95.45 %), mm.
    ellipse_axes : ndarray, shape (..., n_out)
        Semi-axes (largest first) of the 95 % coverage ellipse (ellipsoid in space), mm.
    ellipse_angle : ndarray, shape (...)
        Angle of the major axis from the first coordinate's axis, rad.
    valid : ndarray of bool, shape (...)
    condition : ndarray, shape (...)
        The 2-norm condition number of the inputs' Jacobian d(point)/d(inputs) there: above
        :data:`ILL_CONDITIONED` the posture is near a singularity, where the linearisation
        may not hold (the Monte Carlo is the check).
    """

    budget: Budget
    axes: tuple[str, ...]
    frame: str
    point: Array
    sensitivity: Array
    covariance: Array
    contribution: Array
    share: Array
    u: Array
    dof_eff: Array | None
    dof_reason: str
    k: Array
    U: Array
    ellipse_axes: Array
    ellipse_angle: Array
    valid: NDArray[np.bool_]
    condition: Array | None = None

    @property
    def U_max(self) -> Array:
        """k x the largest standard deviation in any direction of the plane, mm (the expanded
        uncertainty of the point in its least certain direction; k the larger coordinate's)."""
        return np.asarray(np.max(self.k, axis=-1) * self.ellipse_axes[..., 0]
                          / math.sqrt(coverage_chi2(len(self.axes))))

    def at(self, index: int) -> GumResult:
        """The result at one posture of a batch of leading shape (n,)."""
        if self.point.ndim != 2:
            raise ValueError("at() takes a posture of a one-dimensional batch")
        return dataclasses.replace(
            self, point=self.point[index], sensitivity=self.sensitivity[index],
            covariance=self.covariance[index], contribution=self.contribution[index],
            share=self.share[index], u=self.u[index],
            dof_eff=None if self.dof_eff is None else self.dof_eff[index],
            k=self.k[index], U=self.U[index], ellipse_axes=self.ellipse_axes[index],
            ellipse_angle=self.ellipse_angle[index], valid=self.valid[index],
            condition=None if self.condition is None else self.condition[index])

    def __repr__(self) -> str:
        head = f"{len(self.budget)} inputs, {self.frame} frame, coverage {COVERAGE:.2%}"
        if self.point.ndim == 1:
            return result_repr("GumResult", [
                f"({', '.join(self.axes)}) = "
                f"({', '.join(f'{v:.4f}' for v in self.point)}) mm; {head}",
                ", ".join(f"u({c}) = {self.u[i]:.4g} mm, U({c}) = {self.U[i]:.4g} mm"
                          for i, c in enumerate(self.axes))
                + f"; U in the least certain direction {float(self.U_max):.4g} mm"])
        valid = int(np.count_nonzero(self.valid))
        U_max = self.U_max[self.valid]
        span = (f"U in the least certain direction {U_max.min():.4g} to {U_max.max():.4g} mm"
                if valid else "no posture valid")
        return result_repr("GumResult", [
            f"{self.valid.size:,} postures (shape {self.valid.shape}), {valid:,} valid; "
            f"{head}", span])

    def _table(self) -> Table:
        axes = self.axes
        n = len(axes)
        title = f"GUM propagation (JCGM 100), mm, {self.frame} frame"
        if self.point.ndim == 1:
            inputs = self.budget.inputs
            region = ("ellipse" if n == 2 else "ellipsoid") if n > 1 else "interval"
            semi = " and ".join(f"{v:.6g}" for v in self.ellipse_axes)
            orient = (f", major axis at {math.degrees(float(self.ellipse_angle)):.2f} deg from "
                      f"{axes[0]}" if n == 2 else "")
            return Table(
                f"{title}: each input's sensitivity c (mm per its unit inside the library), "
                "contribution |c| u and share of the variance",
                {"input": list(self.budget.names), "u": self.budget.u,
                 "unit": [i.unit for i in inputs],
                 **{f"c_{c}": self.sensitivity[i] for i, c in enumerate(axes)},
                 **{f"contribution_{c}": self.contribution[:, i] for i, c in enumerate(axes)},
                 **{f"share_{c}": self.share[:, i] for i, c in enumerate(axes)}},
                [("point", f"({', '.join(axes)}) = "
                           f"({', '.join(f'{v:.6g}' for v in self.point)}) mm"),
                 *((f"u({c}), k, U({c})", f"{self.u[i]:.6g} mm, {self.k[i]:.4g}, "
                    f"{self.U[i]:.6g} mm") for i, c in enumerate(self.axes)),
                 ("U in the least certain direction", f"{float(self.U_max):.6g} mm"),
                 (f"95 % coverage {region}", f"semi-axes {semi} mm{orient}")],
                index="input")
        p = self.point.reshape(-1, n)
        u = self.u.reshape(-1, n)
        big_u = self.U.reshape(-1, n)
        return Table(f"{title}: one row per posture (u: standard, U: expanded)",
                     {**{c: p[:, i] for i, c in enumerate(axes)},
                      **{f"u_{c}": u[:, i] for i, c in enumerate(axes)},
                      **{f"U_{c}": big_u[:, i] for i, c in enumerate(axes)},
                      "U_max": np.asarray(self.U_max).reshape(-1),
                      "valid": self.valid.reshape(-1)},
                     [("postures", f"{self.valid.size:,} (shape {self.valid.shape})"),
                      ("inputs", str(len(self.budget)))])

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready, for a single posture (the ``uncertainty --json`` document)."""
        if self.point.ndim != 1:
            raise ValueError("as_dict describes one posture; index the result first")
        rows = []
        for i, item in enumerate(self.budget.inputs):
            unit, factor = display_unit(item.unit)
            rows.append({
                "name": item.name, "kind": item.kind, "value": item.value * factor,
                "u": item.u * factor, "unit": unit, "distribution": item.distribution,
                "type": item.type, "dof": None if math.isinf(item.dof) else item.dof,
                "source": item.source,
                "sensitivity": (self.sensitivity[:, i] / factor).tolist(),
                "sensitivity_unit": f"mm/{unit}" if unit else "mm",
                "contribution": self.contribution[i].tolist(),
                "share": self.share[i].tolist()})
        dof = (None if self.dof_eff is None else
               [None if math.isinf(v) else float(v) for v in self.dof_eff])
        return {
            "frame": self.frame, "axes": list(self.axes), "point": self.point.tolist(),
            "budget": rows, "covariance": self.covariance.tolist(),
            "budget_correlated": self.budget.correlated,
            "correlation": (self.budget.correlation.tolist() if self.budget.correlated
                            else None),  # null: the inputs are independent
            "u_combined": self.u.tolist(), "dof_eff": dof, "dof_reason": self.dof_reason,
            "coverage_probability": COVERAGE, "k": self.k.tolist(), "U": self.U.tolist(),
            "U_max": float(self.U_max),
            "condition_number": (None if self.condition is None
                                 or not math.isfinite(float(self.condition))
                                 else float(self.condition)),
            "near_singular": (None if self.condition is None
                              else bool(float(self.condition) > ILL_CONDITIONED)),
            "ellipse": {"probability": ELLIPSE_PROBABILITY,
                        "semi_axes": self.ellipse_axes.tolist(),
                        "angle_deg": (math.degrees(float(self.ellipse_angle))
                                      if len(self.axes) == 2 else None),
                        "covariance": self.covariance.tolist()}}


_CHI2_95 = float(stats.chi2.ppf(ELLIPSE_PROBABILITY, 2))   # 5.991


def coverage_chi2(n: int) -> float:
    """The chi-square quantile of :data:`ELLIPSE_PROBABILITY` at ``n`` degrees of freedom: the
    squared scale of a coverage ellipse (n = 2, 5.991) or ellipsoid (n = 3, 7.815) of a normal
    point in ``n`` coordinates."""
    return _CHI2_95 if n == 2 else float(stats.chi2.ppf(ELLIPSE_PROBABILITY, n))
#: The inputs' Jacobian's condition number above which a posture counts as near a singularity
#: (the joint cutter stays below 3 over its whole workspace; the five-bar reaches thousands).
ILL_CONDITIONED = 100.0


def gum(mech: Mechanism, budget: Budget, q: ArrayLike, *, frame: str = "device",
        check: bool = False) -> GumResult:
    """Propagate a budget to the point at commanded inputs q (..., 2), linearly.

    Raises
    ------
    UnreachableError
        With ``check``, a posture the device cannot take (else its results are NaN).
    """
    mech = as_mechanism(mech)
    y, c, valid = sensitivities(mech, budget, q, frame)
    if check and not np.all(valid):
        first = np.unravel_index(int(np.argmin(valid)), valid.shape) if valid.ndim else ()
        qa = np.asarray(q, dtype=np.float64)
        mech.checked_forward(qa[first] if valid.ndim else qa)
        raise UnreachableError("the posture cannot be assembled", point=(), limit="",
                               excess=0.0)
    cov_x = budget.covariance
    u_x = budget.u
    with np.errstate(all="ignore"):
        cov = np.einsum("...in,nm,...jm->...ij", c, cov_x, c)
        contribution = np.abs(np.swapaxes(c, -1, -2)) * u_x[:, None]       # (..., N, 2)
        independent = np.sum(contribution**2, axis=-2, keepdims=True)
        share = np.where(independent > 0, contribution**2 / independent, 0.0)
        u = np.sqrt(np.clip(np.einsum("...ii->...i", cov), 0.0, None))
        nu_all = np.array([i.dof for i in budget.inputs])
        coupled = np.abs(budget.correlation - np.eye(len(budget))) > 1e-15
        if (coupled.any(axis=1) & np.isfinite(nu_all)).any():
            dof_eff = None
            reason = ("an input of finite degrees of freedom is correlated with another: "
                      "Welch-Satterthwaite does not apply; k = 2 is assumed and the Monte Carlo "
                      "is the check")
            k = np.full(u.shape, 2.0)
        else:  # correlated inputs of infinite degrees of freedom add nothing to its sum
            nu = np.array([i.dof for i in budget.inputs])
            terms = np.where(np.isinf(nu)[:, None], 0.0, contribution**4 / nu[:, None])
            denominator = terms.sum(axis=-2)
            dof_eff = np.where(denominator > 0, u**4 / np.where(denominator > 0, denominator,
                                                                  1.0), np.inf)
            reason = ("Welch-Satterthwaite (null: infinite, where every contribution's degrees "
                      "of freedom are)")
            k = np.where(np.isinf(dof_eff), 2.0, stats.t.ppf(0.5 + COVERAGE / 2.0,
                                                             np.where(np.isinf(dof_eff), 1.0,
                                                                      dof_eff)))
        lam, vec = np.linalg.eigh(np.where(np.isfinite(cov), cov, 0.0))
        n_out = cov.shape[-1]
        axes_ = np.sqrt(np.clip(lam[..., ::-1], 0.0, None) * coverage_chi2(n_out))
        major = vec[..., :, -1]
        angle = (np.arctan2(major[..., 1], major[..., 0]) if n_out == 2 else
                 np.full(major.shape[:-1], np.nan))
        angle = np.where(angle > math.pi / 2, angle - math.pi,
                         np.where(angle <= -math.pi / 2, angle + math.pi, angle))
    overflowed = valid & ~np.isfinite(cov).all(axis=(-2, -1))
    if overflowed.any():
        worst = int(np.argmax(budget.u))
        raise InvalidInputError(f"the budget propagates to a non-finite covariance of the point: "
                                f"an input is too large for the model (largest u: "
                                f"{budget.inputs[worst].name} = {budget.u[worst]:.3g} "
                                f"{budget.inputs[worst].unit})", name="budget")
    bad = ~valid
    if bad.any():
        axes_ = np.where(bad[..., None], np.nan, axes_)
        angle = np.where(bad, np.nan, angle)
    return GumResult(budget=budget, axes=mech.output_names, frame=frame, point=y, sensitivity=c,
                     covariance=cov, contribution=contribution, share=share, u=u,
                     dof_eff=dof_eff, dof_reason=reason, k=np.asarray(k), U=np.asarray(k * u),
                     ellipse_axes=axes_, ellipse_angle=np.asarray(angle), valid=valid,
                     condition=_condition(mech, q, valid))


def _condition(mech: MechanismBase, q: ArrayLike, valid: NDArray[np.bool_]) -> Array:
    """The inputs' Jacobian's condition number at each posture (NaN where invalid)."""
    qa = np.asarray(q, dtype=np.float64)
    with np.errstate(all="ignore"):
        cond = condition_number(mech.jacobian_inputs(np.where(valid[..., None], qa, np.nan)))
    return np.asarray(np.where(valid, cond, np.nan))


def gum_map(mech: Mechanism, budget: Budget, samples: int = 101, *,
            frame: str = "device") -> tuple[Array, GumResult]:
    """The GUM over a ``samples`` x ``samples`` grid of the workspace's bounding box (a
    mechanism with the planar capability: its workspace polygon).

    Returns
    -------
    grid : ndarray, shape (samples, samples, 2)
        The points, mm, device frame.
    result : GumResult
        Of leading shape (samples, samples); NaN where the point is out of reach.
    """
    mech = as_mechanism(mech)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 2 <= samples <= 4001:
        raise InvalidInputError(f"samples must be a whole number in [2, 4001], got "
                                f"{samples!r}", name="samples")
    if not isinstance(mech, PlanarMechanism):
        raise InvalidInputError(f"a map of the uncertainty over the workspace is drawn in a "
                                f"mechanism's plane; the {mech.kind_label} \"{mech.name}\" is "
                                "not planar (compute the GUM at its postures instead)",
                                name="mechanism")
    (x0, y0), (x1, y1) = mech.workspace().bbox
    gx, gy = np.linspace(x0, x1, samples), np.linspace(y0, y1, samples)
    grid = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1)
    q, ok = mech.solve_inputs(grid)
    q = np.where(ok[..., None], q, np.nan)
    return grid, gum(mech, budget, q, frame=frame)
