"""Velocity kinematics: Jacobians, rates and singularity measures.

All Jacobians are evaluated at joint angles ``(theta1, theta2)`` in radians and
returned with shape ``(..., 2, 2)``; rows are the outputs, columns the inputs, in
the order written in the function's name:

- :func:`task_jacobian`: d(x, z)/d(theta1, theta2), mm/rad, of C or E in the device
  frame (paper eq. 5, whose columns are in the order (theta2, theta1)).
- :func:`actuator_jacobian`: d(r1, r2)/d(theta1, theta2), mm/rad (paper eq. 8, 10).
- :func:`lengths_jacobian`: d(x, z)/d(r1, r2), mm/mm, the composition.
- :func:`counts_jacobian`: d(x, z)/d(E1, E2), mm/count.

The home frame differs from the device frame by a translation, so every velocity
and Jacobian is the same in both.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._arrays import real_array
from .._linalg import check_max_condition
from .._linalg import condition_number as _condition
from .._linalg import inverse as _inverse2
from .._linalg import matrix as _matrix
from ..errors import InvalidInputError, SingularPostureError
from ._evaluation import _as_arrays
from ._validity import first, require_finite
from .geometry import DeviceGeometry, require_geometry

__all__ = [
    "DEFAULT_MAX_CONDITION",
    "Singularity",
    "actuator_jacobian",
    "actuator_rates",
    "condition_number",
    "counts_jacobian",
    "joint_rates",
    "joint_rates_from_actuator_rates",
    "lengths_jacobian",
    "singularity",
    "task_jacobian",
    "velocity_from_actuator_rates",
]

Array = NDArray[np.float64]
Point = Literal["C", "E"]

#: Rates are refused at postures whose Jacobian has a larger condition number than this.
DEFAULT_MAX_CONDITION = 1e6


def _trig(theta1: ArrayLike, theta2: ArrayLike) -> tuple[Array, Array, Array, Array]:
    t1, t2 = _as_arrays(theta1=theta1, theta2=theta2)
    require_finite(theta1=t1, theta2=t2)
    return np.sin(t1), np.cos(t1), np.sin(t2), np.cos(t2)


def task_jacobian(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike,
                  point: Point = "C") -> Array:
    """d(x, z)/d(theta1, theta2) of the blade centre C or edge E, mm/rad, shape (..., 2, 2).

    For C (paper eq. 5 with its columns swapped): ``[[R c1, -L s2], [-R s1, -L c2]]``.
    For E = C + Rc (s2, c2) the second column gains ``Rc (c2, -s2)``.
    """
    g = require_geometry(g)
    s1, c1, s2, c2 = _trig(theta1, theta2)
    if point == "C":
        return _matrix(g.R * c1, -g.L * s2, -g.R * s1, -g.L * c2)
    if point == "E":
        return _matrix(g.R * c1, -g.L * s2 + g.Rc * c2, -g.R * s1, -g.L * c2 - g.Rc * s2)
    raise InvalidInputError(f"point must be 'C' or 'E', got {point!r}", name="point")


def _actuator_terms(g: DeviceGeometry, s1: Array, c1: Array, s2: Array,
                    c2: Array) -> tuple[Array, Array, Array]:
    """(r2, dr1/dtheta1, r2 * [dr2/dtheta1, dr2/dtheta2]) of eq. 8 and eq. 10."""
    k = g.constants
    sin_t1_t0 = s1 * k.cos0 - c1 * k.sin0
    cos_t1_t0 = c1 * k.cos0 + s1 * k.sin0
    r1 = np.sqrt(k.K1 + k.K2 * sin_t1_t0)
    a = g.R * s1 + g.L2 * c2 - g.L2
    b = g.R * c1 - g.L2 * s2
    r2 = np.hypot(a, b)
    dr1_dt1 = 0.5 * k.K2 * cos_t1_t0 / r1  # L1 R1 cos(theta1 - theta0) / r1, eq. 8
    return r2, dr1_dt1, np.stack([a * g.R * c1 - b * g.R * s1,
                                      -(a * g.L2 * s2 + b * g.L2 * c2)], axis=-1)


def actuator_jacobian(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike) -> Array:
    """d(r1, r2)/d(theta1, theta2), mm/rad, shape (..., 2, 2): paper eq. 8 and eq. 10.

    With a = R s1 + L2 c2 - L2 and b = R c1 - L2 s2 (the components of O2P2):
    ``dr1/dtheta1 = L1 R1 cos(theta1 - theta0) / r1``, ``dr1/dtheta2 = 0``,
    ``r2 dr2/dtheta1 = a R c1 - b R s1``, ``r2 dr2/dtheta2 = -(a L2 s2 + b L2 c2)``.
    """
    g = require_geometry(g)
    s1, c1, s2, c2 = _trig(theta1, theta2)
    r2, d11, n2 = _actuator_terms(g, s1, c1, s2, c2)
    return _matrix(d11, np.zeros_like(d11), n2[..., 0] / r2, n2[..., 1] / r2)


def lengths_jacobian(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike,
                     point: Point = "C") -> Array:
    """d(x, z)/d(r1, r2), mm/mm, shape (..., 2, 2): task Jacobian times the inverse actuator one.

    Infinite entries where the actuators lose control of the linkage (det d(r)/d(theta) = 0).
    """
    inv, _ = _inverse2(actuator_jacobian(g, theta1, theta2))
    return task_jacobian(g, theta1, theta2, point) @ inv


def counts_jacobian(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike,
                    point: Point = "C") -> Array:
    """d(x, z)/d(E1, E2), mm per count, shape (..., 2, 2)."""
    return lengths_jacobian(g, theta1, theta2, point) * np.array([g.kappa1, g.kappa2])


@dataclasses.dataclass(frozen=True)
class Singularity:
    """Singularity measures at one or many postures.

    Attributes
    ----------
    task_det : ndarray
        det d(x, z)/d(theta1, theta2), mm^2/rad^2; zero when yoke and handle are aligned.
    task_condition : ndarray
        Its condition number.
    actuator_det : ndarray
        det d(r1, r2)/d(theta1, theta2), mm^2/rad^2; zero when the actuators lose the linkage.
    actuator_condition : ndarray
        Its condition number.
    lengths_condition : ndarray
        Condition number of d(x, z)/d(r1, r2): how unevenly actuator errors map to C.
    """

    task_det: Array
    task_condition: Array
    actuator_det: Array
    actuator_condition: Array
    lengths_condition: Array


def singularity(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike,
                point: Point = "C") -> Singularity:
    """Determinants and condition numbers of the device's Jacobians at joint angles (rad).

    A condition number is ``inf`` where its Jacobian is singular.

    Raises
    ------
    InvalidInputError
        Angles that are not finite real numbers, or a point other than C or E.
    """
    jt = task_jacobian(g, theta1, theta2, point)
    ja = actuator_jacobian(g, theta1, theta2)
    inv, det_a = _inverse2(ja)
    with np.errstate(invalid="ignore"):
        jl = jt @ inv
    _, det_t = _inverse2(jt)
    return Singularity(det_t, _condition(jt), det_a, _condition(ja), _condition(jl))


def condition_number(j: ArrayLike) -> Array:
    """2-norm condition number of 2x2 Jacobians, shape (..., 2, 2), as an array (...).

    ``inf`` for a singular matrix (determinant 0): the all-zero matrix is singular too (it
    maps every rate to zero: the limiting case), so its condition number is ``inf``, as
    numpy.linalg.cond says.

    Raises
    ------
    InvalidInputError
        Not numeric (texts, bools, masked arrays, objects), not of shape (..., 2, 2), or with
        a NaN or infinite entry (its condition number is not defined).
    """
    a = real_array(j, "j")
    if a.ndim < 2 or a.shape[-2:] != (2, 2):
        raise InvalidInputError(f"j must be 2x2 Jacobians, shape (..., 2, 2), got shape "
                                f"{a.shape}", name="j")
    bad = np.asarray(~np.isfinite(a).all(axis=(-2, -1)))
    if bad.any():
        index = first(bad)[0] if bad.ndim else ()
        where = f" (element {index})" if index else ""
        raise InvalidInputError(f"j must be finite{where}, got {a[index].tolist()}: a "
                                "Jacobian with a NaN or infinite entry has no condition "
                                "number", name="j", index=index)
    return _condition(a)


def _solve_checked(j: Array, v: Array, what: str, max_condition: float) -> Array:
    check_max_condition(max_condition)
    cond = _condition(j)
    bad = ~(cond <= max_condition)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0]) if bad.ndim else ()
        c = float(cond[idx])
        where = f"element {idx} of the batch" if idx else "this posture"
        raise SingularPostureError(
            f"{what} is singular at {where}: condition number {c:.4g} exceeds {max_condition:.4g}",
            condition_number=c, limit=max_condition, index=idx)
    inv, _ = _inverse2(j)
    return (inv @ v[..., None])[..., 0]


def joint_rates(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike, vx: ArrayLike,
                vz: ArrayLike, *, point: Point = "C",
                max_condition: float = DEFAULT_MAX_CONDITION) -> tuple[Array, Array]:
    """Joint rates (rad/s) that move C (or E) with velocity (vx, vz), mm/s: paper eq. 6.

    Raises
    ------
    SingularPostureError
        Where d(x, z)/d(theta) has a condition number above ``max_condition``.
    """
    vx_, vz_ = _as_arrays(vx=vx, vz=vz)
    require_finite(vx=vx_, vz=vz_)
    j = task_jacobian(g, theta1, theta2, point)
    j, v = np.broadcast_arrays(j, np.stack([vx_, vz_], axis=-1)[..., None, :])
    w = _solve_checked(j, v[..., 0, :], "d(x, z)/d(theta1, theta2)", max_condition)
    return w[..., 0], w[..., 1]


def actuator_rates(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike, vx: ArrayLike,
                   vz: ArrayLike, *, point: Point = "C",
                   max_condition: float = DEFAULT_MAX_CONDITION) -> tuple[Array, Array]:
    """Actuator rates (mm/s) that move C (or E) with velocity (vx, vz), mm/s.

    Joint rates by eq. 6, then eq. 8 and eq. 10.

    Raises
    ------
    SingularPostureError
    """
    w1, w2 = joint_rates(g, theta1, theta2, vx, vz, point=point, max_condition=max_condition)
    ja = actuator_jacobian(g, theta1, theta2)
    return (ja[..., 0, 0] * w1 + ja[..., 0, 1] * w2, ja[..., 1, 0] * w1 + ja[..., 1, 1] * w2)


def joint_rates_from_actuator_rates(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike,
                                    r1dot: ArrayLike, r2dot: ArrayLike, *,
                                    max_condition: float = DEFAULT_MAX_CONDITION
                                    ) -> tuple[Array, Array]:
    """Joint rates (rad/s) from actuator rates (mm/s): eq. 8 inverted, and eq. 11 corrected.

    ``theta1dot = r1 r1dot / (L1 R1 cos(theta1 - theta0))`` and
    ``theta2dot = (r2 r2dot - (a R c1 - b R s1) theta1dot) / (-(a L2 s2 + b L2 c2))``.

    Raises
    ------
    SingularPostureError
        Where d(r1, r2)/d(theta) has a condition number above ``max_condition``.
    """
    d1, d2 = _as_arrays(r1dot=r1dot, r2dot=r2dot)
    require_finite(r1dot=d1, r2dot=d2)
    ja = actuator_jacobian(g, theta1, theta2)
    ja, v = np.broadcast_arrays(ja, np.stack([d1, d2], axis=-1)[..., None, :])
    w = _solve_checked(ja, v[..., 0, :], "d(r1, r2)/d(theta1, theta2)", max_condition)
    return w[..., 0], w[..., 1]


def velocity_from_actuator_rates(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike,
                                 r1dot: ArrayLike, r2dot: ArrayLike, *, point: Point = "C",
                                 max_condition: float = DEFAULT_MAX_CONDITION
                                 ) -> tuple[Array, Array]:
    """Velocity (vx, vz), mm/s, of C (or E) from actuator rates, mm/s."""
    w1, w2 = joint_rates_from_actuator_rates(g, theta1, theta2, r1dot, r2dot,
                                             max_condition=max_condition)
    jt = task_jacobian(g, theta1, theta2, point)
    return (jt[..., 0, 0] * w1 + jt[..., 0, 1] * w2, jt[..., 1, 0] * w1 + jt[..., 1, 1] * w2)
