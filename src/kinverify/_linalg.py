"""Closed forms for stacks of 2x2 matrices, shape (..., 2, 2): build, invert, condition.

Both planar mechanisms map two inputs to two coordinates; these keep their Jacobians'
algebra free of Python loops and of LAPACK calls per matrix.
"""

from __future__ import annotations

import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidInputError

__all__ = ["check_max_condition", "condition_number", "determinant", "inverse", "matrix"]

Array = NDArray[np.float64]


def check_max_condition(max_condition: object) -> None:
    """InvalidInputError unless ``max_condition`` is a number >= 1 (a condition number is never
    below 1: a smaller limit would call every matrix singular)."""
    if isinstance(max_condition, bool | np.bool_) or not (
            isinstance(max_condition, numbers.Real) and float(max_condition) >= 1):
        raise InvalidInputError(f"max_condition must be a number >= 1 (a condition number is "
                                f"never below 1), got {max_condition!r}", name="max_condition")


def matrix(a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike) -> Array:
    """[[a, b], [c, d]] stacked to shape (..., 2, 2) (the entries broadcast)."""
    a, b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (a, b, c, d)))
    return np.stack([np.stack([a, b], axis=-1), np.stack([c, d], axis=-1)], axis=-2)


def determinant(j: ArrayLike) -> Array:
    """det of (..., 2, 2) matrices."""
    j = np.asarray(j, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        return j[..., 0, 0] * j[..., 1, 1] - j[..., 0, 1] * j[..., 1, 0]


def inverse(j: ArrayLike) -> tuple[Array, Array]:
    """Inverse of (..., 2, 2) matrices by the adjugate, and their determinants (inf or NaN
    entries where a determinant is 0)."""
    j = np.asarray(j, dtype=np.float64)
    det = determinant(j)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = matrix(j[..., 1, 1], -j[..., 0, 1], -j[..., 1, 0], j[..., 0, 0]) / det[..., None,
                                                                                      None]
    return inv, det


def _condition_svd(j: Array) -> Array:
    """2-norm condition number of (..., m, n) matrices from their singular values: the largest
    over the smallest of min(m, n) (inf when it is 0; NaN for a matrix with a NaN entry)."""
    bad = np.asarray(~np.isfinite(j).all(axis=(-2, -1)))
    s = np.linalg.svd(np.where(bad[..., None, None], 1.0, j), compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(s[..., -1] > 0, s[..., 0] / s[..., -1], np.inf)
    out: Array = np.where(bad, np.nan, cond)
    return out if out.ndim else out[()]


def condition_number(j: ArrayLike) -> Array:
    """2-norm condition number of (..., 2, 2) matrices, in closed form (inf when singular);
    of any other (..., m, n), from their singular values (a spatial mechanism's Jacobian).

    With T = ||J||_F^2 and d = det J, the singular values satisfy
    s_max^2 + s_min^2 = T and s_max s_min = |d|, so
    ``cond = s_max / s_min = (T + sqrt(T^2 - 4 d^2)) / (2 |d|)``. A singular matrix (d = 0),
    the all-zero one included, has ``inf`` (numpy.linalg.cond's convention); a matrix with a
    NaN entry has NaN (this kernel checks nothing: the public, checked one is
    :func:`kinverify.joint_cutter.velocity.condition_number`).
    """
    j = np.asarray(j, dtype=np.float64)
    if j.shape[-2:] != (2, 2):
        return _condition_svd(j)
    det = determinant(j)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = np.sum(j * j, axis=(-2, -1))
        cond = (t + np.sqrt(np.maximum(t * t - 4.0 * det * det, 0.0))) / (2.0 * np.abs(det))
    out: Array = np.where(det == 0.0, np.inf, cond)
    return out if out.ndim else out[()]
