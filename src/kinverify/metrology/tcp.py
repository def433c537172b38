"""TCP calibration by the N-point method (ABB's 4-point method is N = 4).

N flange poses (flange2base: rotation R_i, position p_i, as robtargets taught with tool0) all
put the tool's tip on one fixed point. With t the tip in the flange frame and X the point in
the base frame, every pose gives R_i t + p_i = X: 3N linear equations

    [R_i  -I] [t; X] = -p_i

solved by least squares. The conditioning of that system measures how much the orientations
differ: poses that only translate leave t undetermined. Poses too alike are refused with the
condition number and the largest angle between two orientations.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .._linalg import check_max_condition
from ..errors import IllConditionedPosesError, InvalidInputError

__all__ = ["MAX_CONDITION", "MIN_POSES", "IllConditionedPosesError", "TcpCalibration",
           "calibrate_tcp"]

#: Fewest poses accepted (ABB's 4-point method).
MIN_POSES = 4
#: Largest condition number of the stacked system accepted.
MAX_CONDITION = 1e3


@dataclasses.dataclass(frozen=True)
class TcpCalibration:
    """The fitted tool offset and fixed point, with what is left over.

    Attributes
    ----------
    tcp : ndarray, shape (3,)
        Tool tip in the flange frame, mm (tooldata tframe.trans).
    point : ndarray, shape (3,)
        The fixed point in the base frame, mm.
    residuals : ndarray, shape (N, 3)
        R_i t + p_i - X per pose, base frame, mm.
    errors : ndarray, shape (N,)
        |residual| per pose, mm.
    condition_number : float
    max_angle_deg : float
    standard_errors : ndarray, shape (6,)
        Of (t, X), mm, from the residual variance (NaN for N = 4 with no redundancy... never:
        3N - 6 >= 6).
    """

    tcp: NDArray[np.float64]
    point: NDArray[np.float64]
    residuals: NDArray[np.float64]
    errors: NDArray[np.float64]
    condition_number: float
    max_angle_deg: float
    standard_errors: NDArray[np.float64]

    @property
    def mean_error(self) -> float:
        """Mean residual over the poses, mm."""
        return float(self.errors.mean())

    @property
    def max_error(self) -> float:
        """Largest residual over the poses, mm."""
        return float(self.errors.max())

    def as_dict(self) -> dict:
        """The calibration as a JSON-ready dict (mm)."""
        return {"tcp": self.tcp.tolist(), "point": self.point.tolist(),
                "errors": self.errors.tolist(), "mean_error": self.mean_error,
                "max_error": self.max_error, "condition_number": self.condition_number,
                "max_angle_deg": self.max_angle_deg,
                "standard_errors": {"tcp": self.standard_errors[:3].tolist(),
                                    "point": self.standard_errors[3:].tolist()}}


def calibrate_tcp(rotations: Rotation, positions: ArrayLike, *,
                  max_condition: float = MAX_CONDITION) -> TcpCalibration:
    """Solve the N-point TCP calibration.

    Parameters
    ----------
    rotations : Rotation, N rotations
        Flange orientations in the base frame (flange2base).
    positions : array_like, shape (N, 3)
        Flange positions in the base frame, mm.
    max_condition : float
        Refuse systems with a larger condition number.

    Raises
    ------
    InvalidInputError
        Fewer than 4 poses, or mismatched counts.
    IllConditionedPosesError
        Orientations too alike (condition number above ``max_condition``).
    """
    check_max_condition(max_condition)
    try:
        p = np.asarray(positions, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError("positions must be numeric, of shape (N, 3)",
                                name="positions") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidInputError(f"positions must have shape (N, 3), got {p.shape}",
                                name="positions")
    if not np.isfinite(p).all():
        raise InvalidInputError("positions must be finite", name="positions")
    n = len(p)
    if n < MIN_POSES:
        raise InvalidInputError(f"the TCP calibration needs at least {MIN_POSES} poses, got {n}",
                                name="positions")
    if len(rotations) != n:
        raise InvalidInputError(f"{len(rotations)} orientations for {n} positions",
                                name="rotations")
    mats = rotations.as_matrix()
    a = np.zeros((3 * n, 6))
    for i in range(n):
        a[3 * i:3 * i + 3, :3] = mats[i]
        a[3 * i:3 * i + 3, 3:] = -np.eye(3)
    b = -p.ravel()
    cond = float(np.linalg.cond(a))
    max_angle = max(float(np.degrees((rotations[i].inv() * rotations[j]).magnitude()))
                    for i, j in itertools.combinations(range(n), 2))
    if not cond <= max_condition:
        raise IllConditionedPosesError(
            f"the {n} poses' orientations are too alike to find the tool offset: condition "
            f"number {cond:.3g} exceeds {max_condition:g} (largest angle between two poses "
            f"{max_angle:.2f} deg); reorient the tool by more degrees between poses (30 deg or "
            "more, about different axes)", condition_number=cond, max_angle_deg=max_angle)
    x = np.asarray(np.linalg.lstsq(a, b, rcond=None)[0], dtype=np.float64)
    res = (a @ x - b).reshape(n, 3)
    dof = 3 * n - 6
    sigma2 = float(np.sum(res**2)) / dof
    se = np.sqrt(np.diag(sigma2 * np.linalg.inv(a.T @ a)))
    return TcpCalibration(x[:3], x[3:], res, np.linalg.norm(res, axis=1), cond, max_angle, se)
