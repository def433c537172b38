"""Rotations and rigid transforms at the boundaries where conventions differ.

> **Quaternion order.** ABB RAPID writes orientations as ``[q1, q2, q3, q4]`` with **q1 the
> scalar part** (w, x, y, z). scipy's :class:`~scipy.spatial.transform.Rotation` uses
> **scalar-last** ``[x, y, z, w]``. Every RAPID quaternion crosses into the library through
> :func:`rotation_from_rapid_quaternion` and back through :func:`rapid_quaternion_from_rotation`;
> nothing else reorders components.

Transforms are 4x4 homogeneous matrices named ``A2B`` (from frame A to frame B):
``flange2base`` maps flange coordinates to base coordinates.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .errors import InvalidInputError

__all__ = [
    "QUATERNION_NORM_TOLERANCE",
    "rapid_quaternion_from_rotation",
    "rotation_from_rapid_quaternion",
    "transform_from",
    "transform_points",
]

#: A RAPID quaternion whose norm differs from 1 by more than this is refused (the controller
#: refuses such orientations too); within it, it is normalized.
QUATERNION_NORM_TOLERANCE = 1e-3


def rotation_from_rapid_quaternion(q: ArrayLike) -> Rotation:
    """Rotation(s) from RAPID quaternions ``[q1, q2, q3, q4]`` (scalar first), shape (..., 4).

    Raises
    ------
    InvalidInputError
        A quaternion whose norm is not 1 within :data:`QUATERNION_NORM_TOLERANCE`.
    """
    qa = np.asarray(q, dtype=np.float64)
    if qa.shape[-1] != 4:
        raise InvalidInputError(f"a quaternion has 4 components, got shape {qa.shape}", name="q")
    norm = np.linalg.norm(qa, axis=-1)
    bad = np.abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE
    if np.any(bad):
        first = float(np.atleast_1d(norm)[np.argmax(np.atleast_1d(bad))])
        raise InvalidInputError(f"quaternion norm {first:.6f} is not 1 (tolerance "
                                f"{QUATERNION_NORM_TOLERANCE:g})", name="q")
    return Rotation.from_quat(qa[..., [1, 2, 3, 0]])


def rapid_quaternion_from_rotation(r: Rotation) -> NDArray[np.float64]:
    """RAPID quaternion(s) ``[q1, q2, q3, q4]`` (scalar first, q1 >= 0) of a rotation."""
    xyzw = r.as_quat()
    wxyz = xyzw[..., [3, 0, 1, 2]]
    sign = np.where(wxyz[..., :1] < 0, -1.0, 1.0)
    return wxyz * sign


def transform_from(rotation: Rotation | ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
    """4x4 homogeneous transform from a rotation (or 3x3 matrix) and a translation (mm)."""
    m = rotation.as_matrix() if isinstance(rotation, Rotation) else np.asarray(rotation, float)
    out = np.eye(4)
    out[:3, :3] = m
    out[:3, 3] = np.asarray(translation, dtype=np.float64)
    return out


def transform_points(a2b: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Apply a 4x4 transform A2B to points (..., 3) given in frame A: their coordinates in B."""
    t = np.asarray(a2b, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64)
    return p @ t[:3, :3].T + t[:3, 3]
