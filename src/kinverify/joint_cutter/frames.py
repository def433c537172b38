"""The device's planar frames: device frame O-XZ and home frame.

- **device frame** O-XZ: origin at the yoke's joint O, +X and +Z as in the paper's
  Fig. 7 (Y out of the mechanism's plane), millimetres.
- **home frame**: origin at the blade centre C in the home posture (or where the device
  file's ``[frames] home`` puts it), axes parallel to the device frame's. The paper's
  measurements (Table 3) are given in it: the work-object frame built with X1 at C in the
  home posture.

Functions are named ``target_from_source`` and take ``(x, z)`` in the source frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._arrays import real_arrays
from ..errors import InvalidInputError
from .geometry import DeviceGeometry, require_geometry

__all__ = ["device_from_home", "home_from_device"]


def device_from_home(g: DeviceGeometry, x: ArrayLike,
                     z: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points (x, z) in the home frame, mm, to the device frame, mm (any broadcasting
    shapes; NaN, infinity, texts, bools and masked arrays refused with
    :class:`~kinverify.errors.InvalidInputError`)."""
    cx, cz = require_geometry(g).home_origin
    ax, az = _checked(x, z)
    return ax + cx, az + cz


def home_from_device(g: DeviceGeometry, x: ArrayLike,
                     z: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points (x, z) in the device frame, mm, to the home frame, mm (any broadcasting
    shapes; NaN, infinity, texts, bools and masked arrays refused with
    :class:`~kinverify.errors.InvalidInputError`)."""
    cx, cz = require_geometry(g).home_origin
    ax, az = _checked(x, z)
    return ax - cx, az - cz


def _checked(x: ArrayLike, z: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """x and z as float arrays of one broadcast shape, finite."""
    ax, az = real_arrays(x=x, z=z)
    for name, a in (("x", ax), ("z", az)):
        bad = ~np.isfinite(a)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise InvalidInputError(f"{name} must be finite, got {a[idx] if idx else a!r}",
                                    name=name, index=idx)
    return ax, az
