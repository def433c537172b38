"""Forward and inverse kinematics of the joint-cutting device, vectorized.

Three coordinate sets (paper Section II) and the encoder counts below them::

    counts (E1, E2) <-> lengths (r1, r2) <-> angles (theta1, theta2) <-> points C, E

Points are ``(x, z)`` in millimetres in the **device frame** O-XZ unless a function
says otherwise (:mod:`kinverify.joint_cutter.frames` converts to and from the home frame);
angles are in radians; counts are float counts from the homing position.
Conventions: ``docs/conventions.md``.

Every function takes scalars or numpy arrays that broadcast against each other,
and works without a Python loop over points (large batches are evaluated in
cache-sized blocks). Scalar inputs give numpy scalars back. :func:`centre_from_counts` and
:func:`counts_from_centre` evaluate large batches with compiled loops on every core when numba
is there (:mod:`kinverify.backend`), to the same bits.

Validity. A posture can fail in three ways: a target out of the two links' reach,
actuator lengths that cannot be assembled, or a length outside an actuator's
stroke. Functions that produce or consume actuator lengths or counts check the
stroke; angle <-> point functions are pure two-link geometry and check reach only.
With ``on_invalid="raise"`` (the default) the first offending element raises
:class:`~kinverify.errors.UnreachableError` or
:class:`~kinverify.errors.StrokeLimitError` naming the point, the limit and the
excess; with ``on_invalid="nan"`` offending elements come back as NaN, and
:class:`Posture` carries a ``valid`` mask.

The maps between neighbouring coordinates live in their own modules, all importable from here:
:mod:`.encoders` (counts <-> lengths, the strokes), :mod:`.joint_angles` (lengths <-> angles),
:mod:`.blade_points` (angles <-> C, E); this module holds the whole chain: counts <-> C fast,
and :func:`forward` and :func:`inverse` giving every coordinate of a :class:`Posture`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError
from . import _kernels as kernels
from . import _validity as validity
from ._evaluation import (
    Array,
    Mask,
    OnInvalid,
    _as_arrays,
    _check_point,
    _constants,
    _evaluate,
    _evaluate_compiled,
    _explain_lengths,
    _explain_target,
    _finish,
    _scalarize,
)
from .blade_points import angles_from_centre, angles_from_edge, centre_from_angles, edge_from_angles
from .encoders import _counts, _lengths, counts_from_lengths, in_stroke, lengths_from_counts
from .frames import device_from_home, home_from_device
from .geometry import STROKE_TOLERANCE, DeviceGeometry, _Constants
from .joint_angles import angles_from_lengths, lengths_from_angles

__all__ = [
    "STROKE_TOLERANCE",
    "OnInvalid",
    "Posture",
    "angles_from_centre",
    "angles_from_edge",
    "angles_from_lengths",
    "centre_from_angles",
    "centre_from_counts",
    "counts_from_centre",
    "counts_from_lengths",
    "edge_from_angles",
    "forward",
    "in_stroke",
    "inverse",
    "lengths_from_angles",
    "lengths_from_counts",
]

# ------------------------------------------------------------------ full chains, fast
def centre_from_counts(g: DeviceGeometry, e1: ArrayLike, e2: ArrayLike, *,
                       on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Blade centre C (x, z), mm in the device frame, from encoder counts: the fast path.

    The paper's direct kinematics (eq. 17, 12, 16, 1) without computing angles; use
    :func:`forward` for every coordinate at once.

    Raises
    ------
    StrokeLimitError, UnreachableError, InvalidInputError
    """
    k = _constants(g)
    a1, a2 = _as_arrays(e1=e1, e2=e2)

    def kernel(e1: Array, e2: Array) -> tuple[Any, ...]:
        return kernels.centre_from_counts(k, e1, e2, np.sqrt)

    def explain(raise_all: bool) -> None:
        _explain_lengths(g, *_lengths(k, a1, a2), validity.describe_counts(a1, a2), raise_all,
                         {"e1": a1, "e2": a2})

    compiled = _evaluate_compiled("centre_from_counts", k, [a1, a2])
    x, z, ok = compiled if compiled is not None else _evaluate(kernel, [a1, a2])
    return _scalarize(_finish((x, z), ok, on_invalid, explain, "centre_from_counts"))


def counts_from_centre(g: DeviceGeometry, x: ArrayLike, z: ArrayLike, *,
                       on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Float encoder counts that put the blade centre C at (x, z), mm in the device frame.

    The fast inverse path (no angles); use :func:`inverse` for every coordinate at once.

    Raises
    ------
    UnreachableError, StrokeLimitError, InvalidInputError
    """
    k = _constants(g)
    ax, az = _as_arrays(x=x, z=z)

    def kernel(a: Array, b: Array) -> tuple[Any, ...]:
        return kernels.counts_from_centre(k, a, b, np.sqrt)

    def explain(raise_all: bool) -> None:
        _explain_target(g, ax, az, "C", "device", raise_all, stroke=True)

    compiled = _evaluate_compiled("counts_from_centre", k, [ax, az])
    e1, e2, ok = compiled if compiled is not None else _evaluate(kernel, [ax, az])
    return _scalarize(_finish((e1, e2), ok, on_invalid, explain, "counts_from_centre"))


# ------------------------------------------------------------------ the posture record
@dataclasses.dataclass(frozen=True)
class Posture:
    """Every coordinate of one or many postures, as computed by :func:`forward` or :func:`inverse`.

    Attributes
    ----------
    geometry : DeviceGeometry
    theta1, theta2 : ndarray
        Joint angles, rad.
    r1, r2 : ndarray
        Actuator lengths, mm.
    e1, e2 : ndarray
        Float encoder counts from the homing position.
    cx, cz : ndarray
        Blade centre C, mm, device frame.
    ex, ez : ndarray
        Blade edge E, mm, device frame.
    valid : ndarray of bool
        False where the posture is unreachable (all other arrays hold NaN there);
        all True unless ``on_invalid="nan"`` was asked for.
    """

    geometry: DeviceGeometry
    theta1: Array
    theta2: Array
    r1: Array
    r2: Array
    e1: Array
    e2: Array
    cx: Array
    cz: Array
    ex: Array
    ez: Array
    valid: NDArray[np.bool_]

    @property
    def theta1_deg(self) -> Array:
        """Yoke angle, degrees."""
        return np.degrees(self.theta1)

    @property
    def theta2_deg(self) -> Array:
        """Handle angle, degrees."""
        return np.degrees(self.theta2)

    @property
    def e1_whole(self) -> Array:
        """Encoder count 1 rounded to the nearest whole count (half to even), float, NaN kept."""
        return np.rint(self.e1)

    @property
    def e2_whole(self) -> Array:
        """Encoder count 2 rounded to the nearest whole count (half to even), float, NaN kept."""
        return np.rint(self.e2)

    @property
    def c_device(self) -> Array:
        """Blade centre C, shape (..., 2) as [x, z], mm, device frame."""
        return np.stack([self.cx, self.cz], axis=-1)

    @property
    def c_home(self) -> Array:
        """Blade centre C, shape (..., 2) as [x, z], mm, home frame."""
        return np.stack(home_from_device(self.geometry, self.cx, self.cz), axis=-1)

    @property
    def e_device(self) -> Array:
        """Blade edge E, shape (..., 2) as [x, z], mm, device frame."""
        return np.stack([self.ex, self.ez], axis=-1)

    @property
    def e_home(self) -> Array:
        """Blade edge E, shape (..., 2) as [x, z], mm, home frame."""
        return np.stack(home_from_device(self.geometry, self.ex, self.ez), axis=-1)


def _posture_outputs(k: _Constants, s1: Array, c1: Array, s2: Array, c2: Array, r1: Array,
                     r2: Array) -> tuple[Array, ...]:
    """(theta1, theta2, r1, r2, e1, e2, cx, cz, ex, ez) from a posture's sines and cosines."""
    return (np.arctan2(s1, c1), np.arctan2(s2, c2), r1, r2, *_counts(k, r1, r2),
            *kernels.centre_from_trig(k, s1, c1, s2, c2),
            *kernels.edge_from_trig(k, s1, c1, s2, c2))


def _posture(g: DeviceGeometry, outs: tuple[Array, ...], valid: Mask) -> Posture:
    theta1, theta2, r1, r2, e1, e2, cx, cz, ex, ez = _scalarize(outs)
    return Posture(g, theta1, theta2, r1, r2, e1, e2, cx, cz, ex, ez,
                   valid=valid[()] if valid.ndim == 0 else valid)


def forward(g: DeviceGeometry, *, counts: tuple[ArrayLike, ArrayLike] | None = None,
            lengths: tuple[ArrayLike, ArrayLike] | None = None,
            angles: tuple[ArrayLike, ArrayLike] | None = None,
            on_invalid: OnInvalid = "raise") -> Posture:
    """Forward kinematics from exactly one of counts, lengths (mm) or angles (rad).

    Parameters
    ----------
    g : DeviceGeometry
    counts : (e1, e2), optional
        Encoder counts from the homing position.
    lengths : (r1, r2), optional
        Actuator lengths, mm.
    angles : (theta1, theta2), optional
        Joint angles, rad.
    on_invalid : {"raise", "nan"}

    Returns
    -------
    Posture

    Raises
    ------
    StrokeLimitError, UnreachableError, InvalidInputError
    """
    k = _constants(g)
    given = [n for n, v in (("counts", counts), ("lengths", lengths), ("angles", angles))
             if v is not None]
    if len(given) != 1:
        raise InvalidInputError("give exactly one of counts, lengths or angles, got "
                                f"{', '.join(given) or 'none'}", name="forward")
    pair: Any = {"counts": counts, "lengths": lengths, "angles": angles}[given[0]]
    if isinstance(pair, str | bytes) or not hasattr(pair, "__len__") or len(pair) != 2:
        shown = f"{len(pair)} values" if hasattr(pair, "__len__") else repr(pair)
        names = {"counts": "e1, e2", "lengths": "r1, r2", "angles": "theta1, theta2"}
        raise InvalidInputError(f"{given[0]} must be a pair ({names[given[0]]}), got {shown}",
                                name=given[0])
    if angles is not None:
        t1, t2 = _as_arrays(theta1=angles[0], theta2=angles[1])

        def from_angles(a: Array, b: Array) -> tuple[Any, ...]:
            s1, c1, s2, c2 = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
            r1, r2 = kernels.lengths_from_trig(k, s1, c1, s2, c2, np.sqrt)
            return (*_posture_outputs(k, s1, c1, s2, c2, r1, r2), kernels.in_stroke(k, r1, r2))

        *outs, ok = _evaluate(from_angles, [t1, t2])

        def explain_angles(raise_all: bool) -> None:
            _explain_lengths(g, outs[2], outs[3], validity.describe_angles(t1, t2), raise_all,
                             {"theta1": t1, "theta2": t2})

        return _posture(g, _finish(tuple(outs), ok, on_invalid, explain_angles, "forward"), ok)

    if counts is not None:
        a1, a2 = _as_arrays(e1=counts[0], e2=counts[1])
        r1, r2 = _lengths(k, a1, a2)
        inputs, describe = {"e1": a1, "e2": a2}, validity.describe_counts(a1, a2)
    else:
        assert lengths is not None
        r1, r2 = _as_arrays(r1=lengths[0], r2=lengths[1])
        inputs, describe = {"r1": r1, "r2": r2}, validity.describe_lengths(r1, r2)

    def from_lengths(r1: Array, r2: Array) -> tuple[Any, ...]:
        s1, c1, s2, c2 = kernels.trig_from_lengths(k, r1, r2, np.sqrt)
        return (*_posture_outputs(k, s1, c1, s2, c2, r1, r2),
                kernels.in_stroke(k, r1, r2) & (s2 == s2))

    *outs, ok = _evaluate(from_lengths, [r1, r2])
    if counts is not None:  # keep the counts as given, not as recomputed from the lengths
        outs[4], outs[5] = a1, a2

    def explain(raise_all: bool) -> None:
        _explain_lengths(g, r1, r2, describe, raise_all, inputs)

    return _posture(g, _finish(tuple(outs), ok, on_invalid, explain, "forward"), ok)


def inverse(g: DeviceGeometry, x: ArrayLike, z: ArrayLike, *, point: Literal["C", "E"] = "C",
            frame: Literal["device", "home"] = "device",
            on_invalid: OnInvalid = "raise") -> Posture:
    """Inverse kinematics: the posture that puts the blade centre C (or edge E) at (x, z).

    Parameters
    ----------
    g : DeviceGeometry
    x, z : array_like
        Target, mm, in ``frame``.
    point : {"C", "E"}
        Blade centre C or blade edge E.
    frame : {"device", "home"}
        Device frame O-XZ, or the home frame (origin at C in the home posture, same axes).
    on_invalid : {"raise", "nan"}

    Returns
    -------
    Posture
        With float counts ``e1, e2`` and whole counts ``e1_whole, e2_whole``.

    Raises
    ------
    UnreachableError
        Target outside the two links' reach.
    StrokeLimitError
        Target that needs an actuator outside its stroke.
    InvalidInputError
        NaN or infinite coordinates, or an unknown point or frame.
    """
    _check_point(point)
    if frame not in ("device", "home"):
        raise InvalidInputError(f"frame must be 'device' or 'home', got {frame!r}", name="frame")
    k = _constants(g)
    ax, az = _as_arrays(x=x, z=z)
    if frame == "home":
        ax, az = device_from_home(g, ax, az)
    trig_from_point = kernels.trig_from_centre if point == "C" else kernels.trig_from_edge

    def kernel(a: Array, b: Array) -> tuple[Any, ...]:
        s1, c1, s2, c2 = trig_from_point(k, a, b, np.sqrt)
        r1, r2 = kernels.lengths_from_trig(k, s1, c1, s2, c2, np.sqrt)
        return (*_posture_outputs(k, s1, c1, s2, c2, r1, r2), kernels.in_stroke(k, r1, r2))

    def explain(raise_all: bool) -> None:
        _explain_target(g, ax, az, point, frame, raise_all, stroke=True)

    *outs, ok = _evaluate(kernel, [ax, az])
    return _posture(g, _finish(tuple(outs), ok, on_invalid, explain, "inverse"), ok)
