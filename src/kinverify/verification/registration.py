"""Best-fit similarity registration of nominal to measured points (Kabsch / Umeyama).

Finds the rotation R, translation t and (optionally) scale s that minimize
sum |measured_i - (s R nominal_i + t)|^2, so that ``nominal2measured(p) = s R p + t``.
What the fit removes is what a better work-object frame (or instrument scale) would remove;
what remains, the residual, is what the mechanism itself owes.

Any degree of freedom can be locked: ``rx, ry, rz`` (fixed-axis X-Y-Z angles, i.e. scipy's
extrinsic ``"xyz"``: R = Rz(rz) Ry(ry) Rx(rx)), ``tx, ty, tz`` and ``scale``.

The fit is the **global** constrained optimum, and the scale is positive:

- the cost sum |q - s R p - t|^2 is a quadratic form in the data, so the campaign is reduced
  once (n) to its sums (Sp, Sq, Spp, Sqp, Sqq): every evaluation after that costs the same for
  25 observations or 10^6;
- for a given rotation, the free translations and the scale are the solution of a small
  linear least-squares problem (closed form); a rotation whose best scale is not positive is
  not admissible;
- over the free angles: none, the closed form; all three with every translation free,
  Umeyama's closed form (1991), itself the global optimum; otherwise a grid over the
  free angles (720 steps for one, 72^2 for two, 12^3 for three, plus the closed form's angles
  as a start), the best cells refined by Levenberg-Marquardt on the whole problem (from the sums),
  so that a locked angle far from its free value cannot leave the fit in a local minimum.

The parameters' covariance is sigma^2 (J^T J)^-1 with J^T J from the same sums and analytic
derivatives of the rotation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .._display import Table, Tabular, result_repr
from ..campaign.records import Grouping
from ..errors import DegenerateRegistrationError, InvalidInputError

__all__ = ["DOF", "DegenerateRegistrationError", "Registration", "register"]

DOF = ("rx", "ry", "rz", "tx", "ty", "tz", "scale")


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def _stats(norms: NDArray[np.float64]) -> dict[str, float]:
    return {"mean": float(norms.mean()), "max": float(norms.max()),
            "rms": float(np.sqrt(np.mean(norms**2)))}


@dataclasses.dataclass(frozen=True)
class Registration(Tabular):
    """A fitted nominal-to-measured similarity transform and what it leaves (in a notebook:
    its seven degrees of freedom, ``to_frame()`` indexed by them).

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
        g = Grouping.of(point)
        if not g.names:
            return []
        mean = g.means(self.residuals)                          # (k, 3), mm
        largest = np.maximum.reduceat(self.after[g.order], g.bounds[:-1])
        columns = zip(g.names, g.counts.tolist(), mean.tolist(),
                      np.linalg.norm(mean, axis=1).tolist(), largest.tolist(), strict=True)
        return [{"point": p, "n": k, "dx": d[0], "dy": d[1], "dz": d[2], "deviation": dev,
                 "max": big} for p, k, d, dev, big in columns]

    def __repr__(self) -> str:
        angle, axis = self.angle_axis
        t = self.translation
        return result_repr("Registration", [
            f"rotation {angle:.4f} deg about [{axis[0]:.3f}, {axis[1]:.3f}, {axis[2]:.3f}], "
            f"translation [{t[0]:.4f}, {t[1]:.4f}, {t[2]:.4f}] mm, scale {self.scale:.6f}",
            f"rms error {np.sqrt(np.mean(self.before**2)):.4f} -> "
            f"{np.sqrt(np.mean(self.after**2)):.4f} mm ({self.explained_share:.1%} of the "
            "mean-square error removed)"])

    def _table(self) -> Table:
        units = {"rx": "deg", "ry": "deg", "rz": "deg", "tx": "mm", "ty": "mm", "tz": "mm",
                 "scale": "1"}
        return Table(
            "Registration nominal -> measured: fixed-axis X-Y-Z rotation, translation, scale",
            {"dof": list(DOF), "value": [self.parameters[k] for k in DOF],
             "std_error": [self.standard_errors.get(k) for k in DOF],
             "unit": [units[k] for k in DOF], "locked": [k in self.locked for k in DOF]},
            [("rms error before", f"{np.sqrt(np.mean(self.before**2)):.4f} mm"),
             ("rms error after", f"{np.sqrt(np.mean(self.after**2)):.4f} mm"),
             ("share removed", f"{self.explained_share:.1%} of the mean-square error"),
             ("degrees of freedom", str(self.dof))], index="dof")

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

    stats = _Sums(p, q)
    angles: list[str] = [d for d in ("rx", "ry", "rz") if d in free]
    t_free = [k for k, d in enumerate(("tx", "ty", "tz")) if d in free]
    with_scale = "scale" in free
    best = _best_angles(stats, angles, t_free, with_scale, p, q)
    if best is None:
        raise DegenerateRegistrationError(
            "no rotation with a positive scale fits the points (the nominal and measured "
            "points are mirror images under these locks): lock the scale or free a rotation")
    rot = _rotation(dict(zip(angles, best, strict=True)))
    t, s, _ = _fit_given_rotation(stats, rot, t_free, with_scale)
    final = ({d: 0.0 for d in ("rx", "ry", "rz")} | dict(zip(angles, best, strict=True))
             | dict(zip(("tx", "ty", "tz"), t.tolist(), strict=True)) | {"scale": s})
    how = ("global optimum: closed form" if not angles or _closed_form_applies(angles, t_free)
           else "global optimum: grid over the free angles, refined")
    res = q - (s * p @ rot.T + t)
    dof = 3 * len(p) - len(free)
    sigma2 = float(np.sum(res**2)) / dof
    to_user = np.array([np.degrees(1.0) if d in ("rx", "ry", "rz") else 1.0 for d in free])
    jtj, _ = _normal_equations(stats, final, free)
    try:
        cov = np.asarray(sigma2 * np.linalg.inv(jtj) * np.outer(to_user, to_user),
                         dtype=np.float64)
    except np.linalg.LinAlgError:
        cov = np.full((len(free), len(free)), np.nan)
    se = np.sqrt(np.abs(np.diag(cov)))
    reported = {d: (float(np.degrees(final[d])) if d in ("rx", "ry", "rz") else float(final[d]))
                for d in DOF}
    errors = {d: float(e) for d, e in zip(free, se, strict=True)}
    return Registration(rot, t, float(s), locked, reported, errors, cov, tuple(free), res,
                        np.linalg.norm(q - p, axis=1), np.linalg.norm(res, axis=1), dof,
                        True, how)


class _Sums:
    """The campaign reduced to the sums the cost is a quadratic form of (computed once)."""

    def __init__(self, p: NDArray[np.float64], q: NDArray[np.float64]) -> None:
        self.n = len(p)
        # about the nominal points' mean: the sums stay well conditioned for coordinates far
        # from the origin; the shift is undone in the translation (see _fit_given_rotation)
        self.cp = p.mean(axis=0)
        self.cq = q.mean(axis=0)
        pc, qc = p - self.cp, q - self.cq
        self.spp = pc.T @ pc            # sum p~ p~^T (centred), 3x3
        self.sqp = qc.T @ pc            # sum q~ p~^T
        self.sqq = float(np.sum(qc**2))


def _closed_form_applies(angles: list[str], t_free: list[int]) -> bool:
    """Umeyama's centred closed form is the optimum: every rotation and translation free."""
    return len(angles) == 3 and len(t_free) == 3


def _rotation(angles: dict[str, float]) -> NDArray[np.float64]:
    return np.asarray(Rotation.from_euler("xyz", [angles.get("rx", 0.0), angles.get("ry", 0.0),
                                                  angles.get("rz", 0.0)]).as_matrix())


def _fit_given_rotation(st: _Sums, rot: NDArray[np.float64], t_free: list[int],
                        with_scale: bool) -> tuple[NDArray[np.float64], float, float]:
    """Translation (locked components 0), scale and cost that fit best for a rotation.

    With p = cp + p~, q = cq + q~ the residual is q~ - s R p~ + (cq - s R cp - t): the free
    translation components absorb the bracket's mean (so it vanishes there), the locked ones
    keep d_k = cq_k - s (R cp)_k. The cost is then linear-quadratic in s: solved in closed
    form; cost = inf when the best scale is not positive.
    """
    locked = [k for k in range(3) if k not in t_free]
    rcp = rot @ st.cp
    a = float(np.sum(rot * st.sqp))            # sum q~ . R p~ = tr(R^T Sqp)
    b = float(np.trace(st.spp))                # sum |R p~|^2
    if with_scale:
        # cost(s) = Sqq - 2 s a + s^2 b + n sum_locked (cq_k - s rcp_k)^2
        num = a + st.n * sum(st.cq[k] * rcp[k] for k in locked)
        den = b + st.n * sum(rcp[k] ** 2 for k in locked)
        s = num / den if den > 0 else 1.0
        if not s > 0:
            return np.zeros(3), s, math.inf
    else:
        s = 1.0
    cost = st.sqq - 2.0 * s * a + s * s * b + st.n * sum((st.cq[k] - s * rcp[k]) ** 2
                                                         for k in locked)
    t = st.cq - s * rcp
    t[locked] = 0.0
    return t, float(s), float(cost)


def _best_angles(st: _Sums, angles: list[str], t_free: list[int], with_scale: bool,
                 p: NDArray[np.float64], q: NDArray[np.float64]) -> list[float] | None:
    """The free angles (radians) of the global optimum; None when no rotation admits a
    positive scale."""

    def cost(x: NDArray[np.float64]) -> float:
        return _fit_given_rotation(st, _rotation(dict(zip(angles, x, strict=True))), t_free,
                                   with_scale)[2]

    if not angles:
        return [] if math.isfinite(cost(np.zeros(0))) else None
    rot0, _, _ = _umeyama(p, q, with_scale)
    start = dict(zip(("rx", "ry", "rz"), Rotation.from_matrix(rot0).as_euler("xyz"),
                     strict=True))
    umeyama = np.array([start[d] for d in angles])
    if _closed_form_applies(angles, t_free) and math.isfinite(cost(umeyama)):
        return umeyama.tolist()
    steps = {1: 720, 2: 72, 3: 12}[len(angles)]
    axis = np.linspace(-np.pi, np.pi, steps, endpoint=False)
    grid = np.stack(np.meshgrid(*[axis] * len(angles), indexing="ij"), -1).reshape(-1,
                                                                                  len(angles))
    starts = np.vstack([grid, umeyama])
    values = _grid_costs(st, angles, starts, t_free, with_scale)
    if not np.isfinite(values).any():
        return None
    best: tuple[float, list[float]] | None = None
    for k in np.argsort(values)[:3 if len(angles) < 3 else 8]:
        if not np.isfinite(values[k]):
            break
        x = _levenberg_marquardt(st, angles, starts[k], t_free, with_scale)
        if x is None:
            continue
        v = cost(np.asarray(x))
        if best is None or v < best[0]:
            best = (v, x)
    if best is None:
        return None
    return [float((v + np.pi) % (2 * np.pi) - np.pi) for v in best[1]]


def _full_cost(st: _Sums, v: dict[str, float]) -> float:
    """sum |q_i - s R p_i - t|^2 at ``v``, from the centred sums (no cross terms)."""
    rot = _rotation(v)
    s = v["scale"]
    bias = st.cq - s * rot @ st.cp - np.array([v["tx"], v["ty"], v["tz"]])
    return float(st.sqq - 2.0 * s * np.sum(rot * st.sqp) + s * s * np.trace(st.spp)
                 + st.n * bias @ bias)


def _levenberg_marquardt(st: _Sums, angles: list[str], x0: NDArray[np.float64], t_free: list[int],
                  with_scale: bool, iterations: int = 200) -> list[float] | None:
    """Levenberg-Marquardt on the whole problem (free angles, translations, scale) from a
    start near the optimum, every step from the sums; the free angles at convergence (None
    if no positive scale is reached)."""
    free = [*angles, *(("tx", "ty", "tz")[k] for k in t_free),
            *(["scale"] if with_scale else [])]
    rot = _rotation(dict(zip(angles, x0, strict=True)))
    t, sc, _ = _fit_given_rotation(st, rot, t_free, with_scale)
    if not sc > 0:
        return None
    v = ({"rx": 0.0, "ry": 0.0, "rz": 0.0} | dict(zip(angles, x0.tolist(), strict=True))
         | dict(zip(("tx", "ty", "tz"), t.tolist(), strict=True)) | {"scale": sc})
    cost = _full_cost(st, v)
    damping = 1e-3
    for _ in range(iterations):
        jtj, jtr = _normal_equations(st, v, free)
        scaled = jtj + damping * np.diag(np.diag(jtj))
        try:
            step = np.linalg.solve(scaled, jtr)
        except np.linalg.LinAlgError:
            return None
        trial = v | {d: v[d] + float(dv) for d, dv in zip(free, step, strict=True)}
        trial_cost = _full_cost(st, trial)
        if trial["scale"] > 0 and trial_cost <= cost:
            done = cost - trial_cost <= 1e-15 * max(cost, 1e-300) or float(
                np.max(np.abs(step))) < 1e-14
            v, cost, damping = trial, trial_cost, max(damping / 3.0, 1e-12)
            if done:
                break
        else:
            damping *= 4.0
            if damping > 1e12:
                break
    return [v[d] for d in angles]


def _grid_costs(st: _Sums, angles: list[str], x: NDArray[np.float64], t_free: list[int],
                with_scale: bool) -> NDArray[np.float64]:
    """:func:`_fit_given_rotation`'s cost for many rotations at once, (G,) (vectorised)."""
    full = np.zeros((len(x), 3))
    for k, d in enumerate(angles):
        full[:, ("rx", "ry", "rz").index(d)] = x[:, k]
    rots = Rotation.from_euler("xyz", full).as_matrix()           # (G, 3, 3)
    locked = [k for k in range(3) if k not in t_free]
    rcp = rots @ st.cp                                              # (G, 3)
    a = np.einsum("gij,ij->g", rots, st.sqp)
    b = float(np.trace(st.spp))
    cq = st.cq[locked]
    rl = rcp[:, locked]
    if with_scale:
        num = a + st.n * (rl @ cq)
        den = b + st.n * np.sum(rl**2, axis=1)
        s = np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)
    else:
        s = np.ones(len(x))
    cost = st.sqq - 2 * s * a + s * s * b + st.n * np.sum((cq - s[:, None] * rl) ** 2, axis=1)
    return np.where(s > 0, cost, np.inf)


def _normal_equations(st: _Sums, v: dict[str, float], free: list[str]
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """J^T J and -J^T r of the residuals r_i = q_i - s R p_i - t in the free parameters
    (angles in radians) at ``v``, from the sums: each residual's derivative is -(A p_i + c)
    with A, c analytic (the rotation's derivative by each extrinsic x-y-z angle)."""
    rx, ry, rz = (Rotation.from_euler(a, v[f"r{a}"]).as_matrix() for a in "xyz")
    gen = {a: np.array(m, dtype=np.float64) for a, m in zip("xyz", (
        [[0, 0, 0], [0, 0, -1], [0, 1, 0]], [[0, 0, 1], [0, 0, 0], [-1, 0, 0]],
        [[0, -1, 0], [1, 0, 0], [0, 0, 0]]), strict=True)}
    rot = rz @ ry @ rx
    d_rot = {"rx": rz @ ry @ rx @ gen["x"], "ry": rz @ ry @ gen["y"] @ rx,
             "rz": rz @ gen["z"] @ ry @ rx}
    s, t = v["scale"], np.array([v["tx"], v["ty"], v["tz"]])
    # raw (uncentred) sums from the centred ones
    n = st.n
    sp, sq = n * st.cp, n * st.cq
    spp = st.spp + n * np.outer(st.cp, st.cp)
    sqp = st.sqp + n * np.outer(st.cq, st.cp)
    parts: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    for d in free:
        if d in d_rot:
            parts[d] = (s * d_rot[d], np.zeros(3))
        elif d == "scale":
            parts[d] = (rot, np.zeros(3))
        else:
            e = np.zeros(3)
            e["xyz".index(d[1])] = 1.0
            parts[d] = (np.zeros((3, 3)), e)
    k = len(free)
    jtj = np.empty((k, k))
    jtr = np.empty(k)
    for i, a in enumerate(free):
        ai, ci = parts[a]
        # sum (Ai p + ci).(q - s R p - t)
        jtr[i] = (float(np.sum(ai * sqp)) - s * float(np.sum((ai @ spp) * rot))
                  - float(t @ (ai @ sp)) + float(ci @ sq) - s * float(ci @ (rot @ sp))
                  - n * float(ci @ t))
        for j, b in enumerate(free[i:], i):
            aj, cj = parts[b]
            # sum (Ai p + ci).(Aj p + cj) = tr(Ai Spp Aj^T) + ci.(Aj Sp) + cj.(Ai Sp) + n ci.cj
            val = (float(np.sum((ai @ spp) * aj)) + float(ci @ (aj @ sp))
                   + float(cj @ (ai @ sp)) + n * float(ci @ cj))
            jtj[i, j] = jtj[j, i] = val
    return jtj, jtr
