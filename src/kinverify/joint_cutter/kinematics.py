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
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import backend
from .._arrays import real_arrays
from ..errors import InvalidInputError
from . import _kernels as kernels
from . import _validity as validity
from .frames import device_from_home, home_from_device
from .geometry import STROKE_TOLERANCE, DeviceGeometry, _Constants, require_geometry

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

OnInvalid = Literal["raise", "nan"]
Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

# Blocks of this many points keep a kernel's temporaries in the CPU's cache.
_BLOCK = 8192


# ------------------------------------------------------------------ evaluation machinery
def _constants(g: DeviceGeometry) -> _Constants:
    """The kernels' constants of ``g``, refusing anything but a DeviceGeometry by name."""
    return require_geometry(g).constants


def _as_arrays(**named: ArrayLike) -> list[Array]:
    """Float arrays broadcast to one shape (finiteness is checked later, on the slow path):
    texts, bools, masked arrays, objects and None refused (:func:`kinverify._arrays.real_array`).
    """
    return real_arrays(**named)


def _evaluate(kernel: Callable[..., tuple[Any, ...]], arrays: list[Array]) -> tuple[Any, ...]:
    """Apply a kernel to equally shaped arrays, in cache-sized blocks for large ones."""
    shape, n = arrays[0].shape, arrays[0].size
    with np.errstate(all="ignore"):
        if n <= _BLOCK:
            return tuple(np.asarray(r) for r in kernel(*arrays))
        flat = [np.ascontiguousarray(a).reshape(-1) for a in arrays]
        first = kernel(*(a[:_BLOCK] for a in flat))
        outs = [np.empty(n, dtype=np.asarray(r).dtype) for r in first]
        for o, r in zip(outs, first, strict=True):
            o[:_BLOCK] = r
        for start in range(_BLOCK, n, _BLOCK):
            sl = slice(start, start + _BLOCK)
            for o, r in zip(outs, kernel(*(a[sl] for a in flat)), strict=True):
                o[sl] = r
    return tuple(o.reshape(shape) for o in outs)


def _scalarize(arrays: tuple[Array, ...]) -> tuple[Any, ...]:
    """0-d arrays to numpy scalars, so scalar inputs give scalars back."""
    return tuple(a[()] if a.ndim == 0 else a for a in arrays)


def _finish(outs: tuple[Array, ...], ok: Mask, on_invalid: OnInvalid,
            explain: Callable[[bool], None], what: str) -> tuple[Array, ...]:
    """Outputs as they are when every element is valid; else explain, or NaN the invalid ones.

    ``explain(raise_all)`` always raises for non-finite input; with ``raise_all`` it raises
    for the first element out of stroke, out of reach or not assemblable.
    """
    if on_invalid not in ("raise", "nan"):
        raise InvalidInputError(f"on_invalid must be 'raise' or 'nan', got {on_invalid!r}",
                                name="on_invalid")
    if ok.all():
        return outs
    explain(on_invalid == "raise")
    if on_invalid == "raise":
        validity.raise_unexplained(what, ok)
    return tuple(np.where(ok, o, np.nan) for o in outs)


def in_stroke(g: DeviceGeometry, r1: ArrayLike, r2: ArrayLike) -> Mask:
    """Whether actuator lengths ``r1, r2`` (mm, broadcasting) lie inside their strokes,
    widened by :data:`STROKE_TOLERANCE` (a NaN length is outside)."""
    k = _constants(g)
    a1, a2 = _as_arrays(r1=r1, r2=r2)
    return np.asarray(kernels.in_stroke(k, a1, a2))[()]


def _evaluate_compiled(name: str, k: _Constants, arrays: list[Array]) -> tuple[Any, ...] | None:
    """The compiled backend's (u, v, ok) of kernel ``name`` on two equally shaped arrays, or
    None when the backend's settings choose numpy for a batch of this size."""
    compiled = backend.compiled("kinverify.joint_cutter._compiled", arrays[0].size)
    if compiled is None:
        return None
    shape = arrays[0].shape
    a, b = (np.ascontiguousarray(x).reshape(-1) for x in arrays)
    u, v, ok = np.empty(a.size), np.empty(a.size), np.empty(a.size, dtype=bool)
    compiled.evaluate(name, k, a, b, u, v, ok)
    return u.reshape(shape), v.reshape(shape), ok.reshape(shape)


def _lengths(k: _Constants, e1: Array, e2: Array) -> tuple[Array, Array]:
    return k.r1_zero + k.kappa1 * e1, k.r2_zero + k.kappa2 * e2


def _counts(k: _Constants, r1: Array, r2: Array) -> tuple[Array, Array]:
    return (r1 - k.r1_zero) * k.inv_kappa1, (r2 - k.r2_zero) * k.inv_kappa2


def _explain_lengths(g: DeviceGeometry, r1: Array, r2: Array, describe: validity.Describe,
                     raise_all: bool, inputs: dict[str, Array]) -> None:
    validity.require_finite(**inputs)
    if raise_all:
        validity.raise_stroke(g, r1, r2, describe)
        with np.errstate(all="ignore"):
            s2 = kernels.trig_from_lengths(g.constants, r1, r2, np.sqrt)[2]
        validity.raise_assembly(g, r1, r2, ~np.isfinite(s2))


def _explain_target(g: DeviceGeometry, x: Array, z: Array, point: str, frame: str,
                    raise_all: bool, stroke: bool) -> None:
    validity.require_finite(x=x, z=z)
    if raise_all:
        k = g.constants
        with np.errstate(all="ignore"):
            trig_from_point = kernels.trig_from_centre if point == "C" else kernels.trig_from_edge
            trig = trig_from_point(k, x, z, np.sqrt)
        describe = validity.describe_target(g, point, x, z, frame)
        validity.raise_reach(g, x, z, point, ~np.isfinite(trig[0]), describe)
        if stroke:
            validity.raise_stroke(g, *kernels.lengths_from_trig(k, *trig, np.sqrt), describe)


def _check_point(point: str) -> None:
    if point not in ("C", "E"):
        raise InvalidInputError(f"point must be 'C' (blade centre) or 'E' (blade edge), "
                                f"got {point!r}", name="point")


# ------------------------------------------------------------------ encoder model
def lengths_from_counts(g: DeviceGeometry, e1: ArrayLike, e2: ArrayLike, *,
                        on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Actuator lengths from encoder counts: ``r_i = r_i,home + kappa_i (E_i + e_i_offset)``.

    Parameters
    ----------
    g : DeviceGeometry
    e1, e2 : array_like
        Encoder counts from the homing position (whole or fractional).
    on_invalid : {"raise", "nan"}

    Returns
    -------
    r1, r2 : ndarray
        Actuator lengths, mm.

    Raises
    ------
    StrokeLimitError
        A length outside its stroke (with ``on_invalid="raise"``).
    InvalidInputError
        NaN or infinite counts.
    """
    k = _constants(g)
    a1, a2 = _as_arrays(e1=e1, e2=e2)
    r1, r2 = _lengths(k, a1, a2)

    def explain(raise_all: bool) -> None:
        _explain_lengths(g, r1, r2, validity.describe_counts(a1, a2), raise_all,
                         {"e1": a1, "e2": a2})

    return _scalarize(
        _finish((r1, r2), kernels.in_stroke(k, r1, r2), on_invalid, explain, "lengths_from_counts"))


def counts_from_lengths(g: DeviceGeometry, r1: ArrayLike, r2: ArrayLike, *,
                        on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Float encoder counts from actuator lengths (mm): ``E_i = (r_i - r_i,home) / kappa_i``.

    Raises
    ------
    StrokeLimitError
        A length outside its stroke (with ``on_invalid="raise"``).
    InvalidInputError
        NaN or infinite lengths.
    """
    k = _constants(g)
    a1, a2 = _as_arrays(r1=r1, r2=r2)

    def explain(raise_all: bool) -> None:
        _explain_lengths(g, a1, a2, validity.describe_lengths(a1, a2), raise_all,
                         {"r1": a1, "r2": a2})

    return _scalarize(
        _finish(_counts(k, a1, a2), kernels.in_stroke(k, a1, a2), on_invalid, explain,
                "counts_from_lengths"))


# ------------------------------------------------------------------ lengths <-> angles
def angles_from_lengths(g: DeviceGeometry, r1: ArrayLike, r2: ArrayLike, *,
                        on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Joint angles from actuator lengths: paper eq. 12 and eq. 16.

    Parameters
    ----------
    g : DeviceGeometry
    r1, r2 : array_like
        Actuator lengths, mm.
    on_invalid : {"raise", "nan"}

    Returns
    -------
    theta1, theta2 : ndarray
        Yoke angle ZOP and handle angle XPC, rad (conventions: ``docs/conventions.md``).

    Raises
    ------
    StrokeLimitError, UnreachableError, InvalidInputError
    """
    k = _constants(g)
    a1, a2 = _as_arrays(r1=r1, r2=r2)

    def kernel(r1: Array, r2: Array) -> tuple[Any, ...]:
        s1, c1, s2, c2 = kernels.trig_from_lengths(k, r1, r2, np.sqrt)
        return np.arctan2(s1, c1), np.arctan2(s2, c2), kernels.in_stroke(k, r1, r2) & (s2 == s2)

    def explain(raise_all: bool) -> None:
        _explain_lengths(g, a1, a2, validity.describe_lengths(a1, a2), raise_all,
                         {"r1": a1, "r2": a2})

    *outs, ok = _evaluate(kernel, [a1, a2])
    return _scalarize(
        _finish(tuple(outs), ok, on_invalid, explain, "angles_from_lengths"))


def lengths_from_angles(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike, *,
                        on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Actuator lengths (mm) from joint angles (rad): paper eq. 7 and eq. 9.

    Raises
    ------
    StrokeLimitError
        A length outside its stroke (with ``on_invalid="raise"``).
    InvalidInputError
        NaN or infinite angles.
    """
    k = _constants(g)
    t1, t2 = _as_arrays(theta1=theta1, theta2=theta2)

    def kernel(a: Array, b: Array) -> tuple[Any, ...]:
        r1, r2 = kernels.lengths_from_trig(k, np.sin(a), np.cos(a), np.sin(b), np.cos(b), np.sqrt)
        return r1, r2, kernels.in_stroke(k, r1, r2)

    r1, r2, ok = _evaluate(kernel, [t1, t2])

    def explain(raise_all: bool) -> None:
        _explain_lengths(g, r1, r2, validity.describe_angles(t1, t2), raise_all,
                         {"theta1": t1, "theta2": t2})

    return _scalarize(
        _finish((r1, r2), ok, on_invalid, explain, "lengths_from_angles"))


# ------------------------------------------------------------------ angles <-> points
def _point_from_angles(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike,
                       point_from_trig: Callable[..., tuple[Array, Array]]) -> tuple[Array, Array]:
    k = _constants(g)
    t1, t2 = _as_arrays(theta1=theta1, theta2=theta2)

    def kernel(a: Array, b: Array) -> tuple[Any, ...]:
        x, z = point_from_trig(k, np.sin(a), np.cos(a), np.sin(b), np.cos(b))
        return x, z, np.isfinite(x)

    def explain(raise_all: bool) -> None:
        validity.require_finite(theta1=t1, theta2=t2)

    x, z, ok = _evaluate(kernel, [t1, t2])
    return _scalarize(_finish((x, z), ok, "raise", explain, "point_from_angles"))


def centre_from_angles(g: DeviceGeometry, theta1: ArrayLike,
                       theta2: ArrayLike) -> tuple[Array, Array]:
    """Blade centre C (x, z), mm in the device frame, from joint angles (rad): paper eq. 1.

    Raises
    ------
    InvalidInputError
        NaN or infinite angles.
    """
    return _point_from_angles(g, theta1, theta2, kernels.centre_from_trig)


def edge_from_angles(g: DeviceGeometry, theta1: ArrayLike,
                     theta2: ArrayLike) -> tuple[Array, Array]:
    """Blade edge E (x, z), mm in the device frame, from joint angles (rad): paper eq. 2.

    Raises
    ------
    InvalidInputError
        NaN or infinite angles.
    """
    return _point_from_angles(g, theta1, theta2, kernels.edge_from_trig)


def _angles_from_point(g: DeviceGeometry, x: ArrayLike, z: ArrayLike, point: str,
                       on_invalid: OnInvalid) -> tuple[Array, Array]:
    _check_point(point)
    k = _constants(g)
    ax, az = _as_arrays(x=x, z=z)
    trig_from_point = kernels.trig_from_centre if point == "C" else kernels.trig_from_edge

    def kernel(a: Array, b: Array) -> tuple[Any, ...]:
        s1, c1, s2, c2 = trig_from_point(k, a, b, np.sqrt)
        return np.arctan2(s1, c1), np.arctan2(s2, c2), s1 == s1

    def explain(raise_all: bool) -> None:
        _explain_target(g, ax, az, point, "device", raise_all, stroke=False)

    *outs, ok = _evaluate(kernel, [ax, az])
    return _scalarize(
        _finish(tuple(outs), ok, on_invalid, explain, f"angles_from_{point}"))


def angles_from_centre(g: DeviceGeometry, x: ArrayLike, z: ArrayLike, *,
                       on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Joint angles (rad) that put the blade centre C at (x, z), mm in the device frame.

    Solves |OP| = R, |PC| = L on the elbow branch of the home posture (the corrected
    paper eq. 3-4 with Lc -> L, theta3 -> 0). Checks reach only, not the strokes.

    Raises
    ------
    UnreachableError
        A target outside the annulus |R - L| <= |OC| <= R + L.
    InvalidInputError
        NaN or infinite coordinates.
    """
    return _angles_from_point(g, x, z, "C", on_invalid)


def angles_from_edge(g: DeviceGeometry, x: ArrayLike, z: ArrayLike, *,
                     on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Joint angles (rad) that put the blade edge E at (x, z), mm in the device frame.

    The corrected paper eq. 3-4: |OP| = R, |PE| = Lc, then theta2 = angle(E - P) + theta3.
    Checks reach only, not the strokes.

    Raises
    ------
    UnreachableError
        A target outside the annulus |R - Lc| <= |OE| <= R + Lc.
    InvalidInputError
        NaN or infinite coordinates.
    """
    return _angles_from_point(g, x, z, "E", on_invalid)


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
