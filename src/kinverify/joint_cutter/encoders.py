"""The joint cutter's encoder model and strokes: encoder counts <-> actuator lengths
(``r_i = r_i,home + kappa_i (E_i + e_i_offset)``), and whether lengths lie inside their strokes.

Lengths in millimetres, counts as float counts from the homing position; scalars or arrays that
broadcast, evaluated as :mod:`._evaluation` says (``on_invalid``: ``docs/conventions.md`` and
:mod:`kinverify.joint_cutter.kinematics`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels as kernels
from . import _validity as validity
from ._evaluation import (
    Array,
    Mask,
    OnInvalid,
    _as_arrays,
    _constants,
    _explain_lengths,
    _finish,
    _scalarize,
)
from .geometry import DeviceGeometry, _Constants

__all__ = ["counts_from_lengths", "in_stroke", "lengths_from_counts"]


def in_stroke(g: DeviceGeometry, r1: ArrayLike, r2: ArrayLike) -> Mask:
    """Whether actuator lengths ``r1, r2`` (mm, broadcasting) lie inside their strokes,
    widened by :data:`STROKE_TOLERANCE` (a NaN length is outside)."""
    k = _constants(g)
    a1, a2 = _as_arrays(r1=r1, r2=r2)
    return np.asarray(kernels.in_stroke(k, a1, a2))[()]


def _lengths(k: _Constants, e1: Array, e2: Array) -> tuple[Array, Array]:
    return k.r1_zero + k.kappa1 * e1, k.r2_zero + k.kappa2 * e2


def _counts(k: _Constants, r1: Array, r2: Array) -> tuple[Array, Array]:
    return (r1 - k.r1_zero) * k.inv_kappa1, (r2 - k.r2_zero) * k.inv_kappa2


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
