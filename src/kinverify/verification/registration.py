"""Best-fit similarity registration of nominal to measured points (Kabsch / Umeyama).

Finds the rotation R, translation t and (optionally) scale s that minimize
sum |measured_i - (s R nominal_i + t)|^2, so that ``nominal2measured(p) = s R p + t``.
What the fit removes is what a better work-object frame (or instrument scale) would remove;
what remains, the residual, is what the mechanism itself owes.

Any degree of freedom can be locked: ``rx, ry, rz`` (fixed-axis X-Y-Z angles, i.e. scipy's
extrinsic ``"xyz"``: R = Rz(rz) Ry(ry) Rx(rx)), ``tx, ty, tz`` and ``scale``. The closed
form (Umeyama 1991) gives the unlocked solution; a Gauss-Newton refinement with scipy's
``least_squares`` honours the locks and supplies the parameters' covariance.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ..errors import DegenerateRegistrationError, InvalidInputError

__all__ = ["DOF", "DegenerateRegistrationError", "Registration", "register"]

DOF = ("rx", "ry", "rz", "tx", "ty", "tz", "scale")


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def _stats(norms: NDArray[np.float64]) -> dict[str, float]:
    return {"mean": float(norms.mean()), "max": float(norms.max()),
            "rms": float(np.sqrt(np.mean(norms**2)))}


@dataclasses.dataclass(frozen=True)
class Registration:
    """A fitted nominal-to-measured similarity transform and what it leaves.

    Attributes
    ----------
    rotation : ndarray, shape (3, 3)
    translation : ndarray, shape (3,)
        Units of the data (mm).
    scale : float
    locked : tuple of str
        The degrees of freedom held fixed (at 0, or scale 1).
    parameters : dict
        Every DOF's value (angles in degrees, translations in mm, scale).
    standard_errors : dict
        Standard errors of the free DOFs (degrees, mm, 1).
    covariance : ndarray, shape (k, k)
        Covariance of the free DOFs' estimates, in the order of ``covariance_names`` and in
        their reported units (degrees, mm, 1): sigma^2 (J^T J)^-1 at the solution, with sigma^2
        the residual sum of squares over ``dof``. NaN when J^T J is singular.
    covariance_names : tuple of str
        The free DOFs, in the covariance's order.
    residuals : ndarray, shape (n, 3)
        measured - nominal2measured(nominal), mm.
    before : ndarray, shape (n,)
        |measured - nominal| per observation, mm.
    after : ndarray, shape (n,)
        |residual| per observation, mm.
    dof : int
        3 n - (number of free parameters).
    success : bool
    reason : str
    """

    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]
    scale: float
    locked: tuple[str, ...]
    parameters: dict[str, float]
    standard_errors: dict[str, float]
    covariance: NDArray[np.float64]
    covariance_names: tuple[str, ...]
    residuals: NDArray[np.float64]
    before: NDArray[np.float64]
    after: NDArray[np.float64]
    dof: int
    success: bool
    reason: str

    @property
    def rotation_deg(self) -> list[float]:
        """Fixed-axis X-Y-Z angles (rx, ry, rz), degrees."""
        return [self.parameters[k] for k in ("rx", "ry", "rz")]

    @property
    def angle_axis(self) -> tuple[float, list[float]]:
        """Rotation angle (degrees) and unit axis."""
        rv = Rotation.from_matrix(self.rotation).as_rotvec()
        angle = float(np.linalg.norm(rv))
        axis = (rv / angle).tolist() if angle > 0 else [0.0, 0.0, 1.0]
        return float(np.degrees(angle)), axis

    @property
    def explained_share(self) -> float:
        """Share of the mean-square error that the fit removes: 1 - rms_after^2 / rms_before^2."""
        before = float(np.mean(self.before**2))
        return 1.0 - float(np.mean(self.after**2)) / before if before > 0 else 0.0

    def nominal2measured(self, points: ArrayLike) -> NDArray[np.float64]:
        """Apply the transform to points, shape (..., 3), mm."""
        p = np.asarray(points, dtype=np.float64)
        return self.scale * p @ self.rotation.T + self.translation

    def measured2nominal(self, points: ArrayLike) -> NDArray[np.float64]:
        """The inverse: measured points expressed in the nominal (corrected) frame."""
        p = np.asarray(points, dtype=np.float64)
        return (p - self.translation) @ self.rotation / self.scale

    @property
    def transform(self) -> NDArray[np.float64]:
        """The 4x4 homogeneous transform nominal -> measured: [[s R, t], [0, 0, 0, 1]], mm."""
        out = np.eye(4)
        out[:3, :3] = self.scale * self.rotation
        out[:3, 3] = self.translation
        return out

    def deviations(self, point: tuple[str, ...]) -> list[dict]:
        """Each point's deviation after the best-fit alignment (what SpatialAnalyzer and
        PolyWorks show first): the mean residual vector over its replicates (mm, the measured
        frame's axes), its length, and the largest residual length; in the order the points
        first appear."""
        groups: dict[str, list[int]] = {}
        for k, p in enumerate(point):
            groups.setdefault(p, []).append(k)
        rows = []
        for p, idx in groups.items():
            r = self.residuals[idx]
            mean = r.mean(axis=0)
            rows.append({"point": p, "n": len(idx), "dx": float(mean[0]), "dy": float(mean[1]),
                         "dz": float(mean[2]), "deviation": float(np.linalg.norm(mean)),
                         "max": float(self.after[idx].max())})
        return rows

    def as_dict(self) -> dict:
        """The registration as a JSON-ready dict (degrees, mm)."""
        angle, axis = self.angle_axis
        return {
            "rotation_deg": self.rotation_deg, "rotation_angle_deg": angle,
            "rotation_axis": axis, "translation": self.translation.tolist(),
            "scale": self.scale, "locked": list(self.locked),
            "transform_4x4": self.transform.tolist(),
            "standard_errors": self.standard_errors,
            "covariance": {"names": list(self.covariance_names),
                           "matrix": [[_finite(v) for v in row] for row in self.covariance]},
            "residual": _stats(self.after), "before": _stats(self.before),
            "explained_share": self.explained_share, "dof": self.dof,
            "success": self.success, "reason": self.reason,
        }


def _umeyama(p: NDArray[np.float64], q: NDArray[np.float64],
             with_scale: bool) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    mu_p, mu_q = p.mean(axis=0), q.mean(axis=0)
    pc, qc = p - mu_p, q - mu_q
    u, d, vt = np.linalg.svd(qc.T @ pc / len(p))
    s = np.ones(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2] = -1.0
    rot = u @ np.diag(s) @ vt
    scale = float(np.sum(d * s) / np.mean(np.sum(pc**2, axis=1))) if with_scale else 1.0
    return rot, mu_q - scale * rot @ mu_p, scale


def register(nominal: ArrayLike, measured: ArrayLike, *, scale: bool = False,
             lock: tuple[str, ...] | list[str] = ()) -> Registration:
    """Fit measured ~ s R nominal + t.

    Parameters
    ----------
    nominal, measured : array_like, shape (n, 3)
        Corresponding points, mm, in one frame.
    scale : bool
        Fit a scale factor (else scale is locked at 1).
    lock : sequence of str
        Degrees of freedom to hold at zero: any of rx, ry, rz, tx, ty, tz.

    Raises
    ------
    DegenerateRegistrationError
        Fewer than 3 distinct, non-collinear nominal points while rotations are free.
    InvalidInputError
        Unknown DOF names, shapes that differ, or non-finite data.
    """
    p = np.asarray(nominal, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(measured, dtype=np.float64).reshape(-1, 3)
    if p.shape != q.shape:
        raise InvalidInputError(f"nominal {p.shape} and measured {q.shape} differ in shape",
                                name="measured")
    if not (np.isfinite(p).all() and np.isfinite(q).all()):
        raise InvalidInputError("registration data must be finite", name="measured")
    unknown = [d for d in lock if d not in DOF[:6]]
    if unknown:
        raise InvalidInputError(f"unknown degree of freedom {unknown[0]!r} (lockable: "
                                f"{', '.join(DOF[:6])})", name="lock")
    locked = tuple(d for d in DOF if d in lock or (d == "scale" and not scale))
    free = [d for d in DOF if d not in locked]
    sv = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
    if len(sv) < 2:   # one point: no direction at all
        sv = np.zeros(2)
    if any(d in free for d in ("rx", "ry", "rz")) and (sv[0] == 0 or sv[1] < 1e-9 * sv[0]):
        what = "coincide" if sv[0] == 0 else "are collinear"
        raise DegenerateRegistrationError(
            f"the {len(p)} nominal points {what} (singular values {sv[0]:.3g}, {sv[1]:.3g} mm): "
            "a rotation about their line is not determined; lock rotations or add points")
    if 3 * len(p) <= len(free):
        raise DegenerateRegistrationError(f"{len(p)} points give {3 * len(p)} equations for "
                                          f"{len(free)} free parameters")

    rot0, t0, s0 = _umeyama(p, q, "scale" in free)
    start = dict(zip(("rx", "ry", "rz"), Rotation.from_matrix(rot0).as_euler("xyz"),
                     strict=True)) | dict(zip(("tx", "ty", "tz"), t0, strict=True)) | {"scale": s0}
    values = {d: (1.0 if d == "scale" else 0.0) if d in locked else float(start[d]) for d in DOF}

    def model(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
        v = values | dict(zip(free, x, strict=True))
        r = Rotation.from_euler("xyz", [v["rx"], v["ry"], v["rz"]]).as_matrix()
        return r, v["scale"], np.array([v["tx"], v["ty"], v["tz"]])

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        r, s, t = model(x)
        return (q - (s * p @ r.T + t)).ravel()

    sol = least_squares(residual, [values[d] for d in free], method="lm", xtol=1e-15,
                        ftol=1e-15, gtol=1e-15)
    rot, s, t = model(sol.x)
    res = residual(sol.x).reshape(-1, 3)
    dof = 3 * len(p) - len(free)
    sigma2 = float(np.sum(res**2)) / dof
    # reported units: degrees for the angles (the solver's are radians), mm, 1
    to_user = np.array([np.degrees(1.0) if d in ("rx", "ry", "rz") else 1.0 for d in free])
    try:
        jac = np.asarray(sol.jac, dtype=np.float64)
        cov = np.asarray(sigma2 * np.linalg.inv(jac.T @ jac) * np.outer(to_user, to_user),
                         dtype=np.float64)
    except np.linalg.LinAlgError:
        cov = np.full((len(free), len(free)), np.nan)
    se = np.sqrt(np.diag(cov))
    final = values | dict(zip(free, sol.x, strict=True))
    reported = {d: (float(np.degrees(final[d])) if d in ("rx", "ry", "rz") else float(final[d]))
                for d in DOF}
    errors = {d: float(e) for d, e in zip(free, se, strict=True)}
    return Registration(rot, t, float(s), locked, reported, errors, cov, tuple(free), res,
                        np.linalg.norm(q - p, axis=1), np.linalg.norm(res, axis=1), dof,
                        bool(sol.success), str(sol.message))
