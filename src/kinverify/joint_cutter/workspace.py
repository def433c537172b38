"""The reachable region of the blade centre C within the actuators' strokes.

The workspace is the image of the stroke rectangle
[r1_min, r1_max] x [r2_min, r2_max] under the forward kinematics. Where that map is
one-to-one and free of singularities inside the rectangle (checked, and reported in
:attr:`Workspace.fold_free`), the workspace's boundary is the image of the
rectangle's boundary. Points are (x, z) in mm in the device frame.
"""

from __future__ import annotations

import dataclasses
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._arrays import real_array, real_arrays
from ..errors import InvalidInputError, UnreachableError
from .blade_points import centre_from_angles
from .geometry import STROKE_TOLERANCE, DeviceGeometry, require_geometry
from .joint_angles import angles_from_lengths
from .velocity import lengths_jacobian, singularity

__all__ = ["Workspace", "polygon_area", "workspace"]

Array = NDArray[np.float64]

#: The most samples along each side of the stroke rectangle (the boundary then has 4 x this
#: many points; a million per side is far below a micrometre's spacing on any stroke).
MAX_EDGE_POINTS = 1_000_000
#: The most samples per actuator of the conditioning map (grid x grid postures: 1000 x 1000
#: is a million postures, a few hundred MB of temporaries).
MAX_GRID = 1000


@dataclasses.dataclass(frozen=True)
class Workspace:
    """The workspace of C and the Jacobian's conditioning over it.

    Attributes
    ----------
    boundary : ndarray, shape (N, 2)
        Closed polygon (first point not repeated) of C, [x, z] mm, device frame, in the order
        r1_min edge, r2_max edge, r1_max edge, r2_min edge of the stroke rectangle.
    area : float
        Area enclosed by the boundary, mm^2.
    bbox : tuple
        ((x_min, z_min), (x_max, z_max)), mm, device frame.
    r1_grid, r2_grid : ndarray, shape (m, m)
        Actuator lengths of the sample grid, mm.
    c_grid : ndarray, shape (m, m, 2)
        C at the grid's postures, mm, device frame.
    condition : ndarray, shape (m, m)
        Condition number of d(x, z)/d(r1, r2) at the grid's postures.
    task_condition : ndarray, shape (m, m)
        Condition number of d(x, z)/d(theta1, theta2) at the grid's postures.
    fold_free : bool
        True when det d(x, z)/d(r1, r2) keeps one sign over the grid (no singularity inside,
        the boundary polygon is the true outline).
    """

    boundary: Array
    area: float
    bbox: tuple[tuple[float, float], tuple[float, float]]
    r1_grid: Array
    r2_grid: Array
    c_grid: Array
    condition: Array
    task_condition: Array
    fold_free: bool

    def contains(self, x: ArrayLike, z: ArrayLike) -> NDArray[np.bool_]:
        """Whether points (x, z), mm in the device frame (broadcasting), lie inside the
        boundary polygon (a NaN point is outside).

        Raises
        ------
        InvalidInputError
            Coordinates that are not real numbers, or shapes that do not broadcast.
        """
        from matplotlib.path import Path

        ax, az = real_arrays(x=x, z=z)
        pts = np.stack([ax, az], axis=-1)
        inside = Path(self.boundary).contains_points(pts.reshape(-1, 2))
        return inside.reshape(pts.shape[:-1])


def polygon_area(polygon: ArrayLike) -> float:
    """Area of a simple polygon, shape (N, 2) of (x, z) in mm (any one frame), by the
    shoelace formula (absolute value), mm^2.

    Raises
    ------
    InvalidInputError
        Not real numbers, not of shape (N, 2) with N >= 3 (fewer points enclose nothing), or a
        NaN or infinite vertex.
    """
    p = real_array(polygon, "polygon")
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise InvalidInputError(f"polygon must be N >= 3 vertices (x, z), shape (N, 2), got "
                                f"shape {p.shape}", name="polygon")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise InvalidInputError(f"polygon must be finite, vertex {k} is {p[k].tolist()}",
                                name="polygon", index=(k,))
    x, z = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1))))


def workspace(g: DeviceGeometry, *, edge_points: int = 400, grid: int = 81,
              stroke: tuple[tuple[float, float], tuple[float, float]] | None = None
              ) -> Workspace:
    """Compute the workspace of C for a geometry.

    Parameters
    ----------
    g : DeviceGeometry
    edge_points : int
        Samples along each side of the stroke rectangle for the boundary, a whole number from 1
        (the corners only) to :data:`MAX_EDGE_POINTS`.
    grid : int
        Samples per actuator for the conditioning map (grid x grid postures), a whole number
        from 2 to :data:`MAX_GRID`.
    stroke : ((r1_min, r1_max), (r2_min, r2_max)), optional
        A box of actuator lengths inside the strokes, mm, to map instead of the whole strokes
        (e.g. the strokes less a margin); each pair increasing.

    Returns
    -------
    Workspace

    Raises
    ------
    UnreachableError
        When part of the stroke rectangle cannot be assembled (the workspace is then not the
        image of the rectangle; the message names the first such pair of lengths).
    InvalidInputError
        A ``g`` that is not a DeviceGeometry, ``edge_points`` or ``grid`` that is not a whole
        number in its range, a ``stroke`` box that is not two increasing pairs of finite
        lengths inside the strokes.
    """
    g = require_geometry(g)
    _whole("edge_points", edge_points, 1, MAX_EDGE_POINTS)
    _whole("grid", grid, 2, MAX_GRID)
    (a0, a1), (b0, b1) = g.stroke if stroke is None else _box(g, stroke)
    s = np.linspace(0.0, 1.0, edge_points, endpoint=False)
    r1 = np.concatenate([np.full_like(s, a0), a0 + (a1 - a0) * s, np.full_like(s, a1),
                         a1 - (a1 - a0) * s])
    r2 = np.concatenate([b0 + (b1 - b0) * s, np.full_like(s, b1), b1 - (b1 - b0) * s,
                         np.full_like(s, b0)])
    try:
        x, z = centre_from_angles(g, *angles_from_lengths(g, r1, r2))
    except UnreachableError as e:
        raise UnreachableError(
            f"the workspace is not the image of the stroke box r1 [{a0:g}, {a1:g}] x r2 "
            f"[{b0:g}, {b1:g}] mm: {e.count} of {r1.size} boundary samples cannot be "
            f"assembled, the first at r = ({e.point[0]:.4f}, {e.point[1]:.4f}) mm ({e.limit})",
            point=e.point, limit=e.limit, excess=e.excess, count=e.count) from None
    boundary = np.stack([x, z], axis=-1)

    r1g, r2g = np.meshgrid(np.linspace(a0, a1, grid), np.linspace(b0, b1, grid), indexing="ij")
    t1, t2 = angles_from_lengths(g, r1g, r2g)
    cg = np.stack(centre_from_angles(g, t1, t2), axis=-1)
    jl = lengths_jacobian(g, t1, t2)
    det = jl[..., 0, 0] * jl[..., 1, 1] - jl[..., 0, 1] * jl[..., 1, 0]
    sing = singularity(g, t1, t2)
    fold_free = bool(np.all(np.isfinite(det)) and (np.all(det > 0) or np.all(det < 0)))
    return Workspace(
        boundary=boundary,
        area=polygon_area(boundary),
        bbox=((float(x.min()), float(z.min())), (float(x.max()), float(z.max()))),
        r1_grid=r1g, r2_grid=r2g, c_grid=cg,
        condition=sing.lengths_condition, task_condition=sing.task_condition,
        fold_free=fold_free,
    )


def _whole(name: str, value: object, lo: int, hi: int) -> None:
    """InvalidInputError unless ``value`` is a whole number (not a bool) in [lo, hi]."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral) or not (
            lo <= int(value) <= hi):
        raise InvalidInputError(f"{name} must be a whole number from {lo} to {hi:,}, got "
                                f"{value!r}", name=name)


def _box(g: DeviceGeometry, stroke: object) -> tuple[tuple[float, float], tuple[float, float]]:
    """``stroke`` as ((r1_lo, r1_hi), (r2_lo, r2_hi)), mm: finite, increasing, inside g's."""
    box = real_array(stroke, "stroke")
    if box.shape != (2, 2):
        raise InvalidInputError(f"stroke must be ((r1_min, r1_max), (r2_min, r2_max)) in mm, "
                                f"shape (2, 2), got shape {box.shape}", name="stroke")
    for i, ((lo, hi), (s_lo, s_hi)) in enumerate(zip(box.tolist(), g.stroke, strict=True)):
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise InvalidInputError(f"stroke of r{i + 1} must be two finite lengths, the "
                                    f"first below the second, got [{lo:g}, {hi:g}] mm",
                                    name="stroke")
        if lo < s_lo - STROKE_TOLERANCE or hi > s_hi + STROKE_TOLERANCE:
            raise InvalidInputError(f"stroke of r{i + 1} [{lo:g}, {hi:g}] mm must lie inside "
                                    f"the actuator's stroke [{s_lo:g}, {s_hi:g}] mm",
                                    name="stroke")
    (a0, a1), (b0, b1) = box.tolist()
    return (a0, a1), (b0, b1)
