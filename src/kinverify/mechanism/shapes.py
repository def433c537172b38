"""Shapes and numbers at the seam: the checks every mechanism's methods apply to their inputs
(commanded inputs ``(..., n_in)``, points ``(..., n_out)``, parameter batches ``(..., n)``)."""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._arrays import real_array
from ..errors import InvalidInputError

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]


def one_number(name: str, value: object, where: str) -> float:
    """``value`` as a float; InvalidInputError for anything that is not one real number (a
    bool, a text, a list, a complex number) or is an integer beyond the float range.
    ``where`` says, in the message, which single-point path asked."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInputError(f"{name} must be one number ({where}), got {value!r}",
                                name=name)
    try:
        return float(value)
    except OverflowError:
        raise InvalidInputError(f"{name} is beyond the range of a float", name=name) from None


def one_posture(method: str, **values: object) -> Array:
    """Two real numbers as a float array (2,) (:func:`one_number` each)."""
    where = f"{method} is the single-point path; forward and inverse take arrays"
    return np.array([one_number(name, v, where) for name, v in values.items()])


def as_inputs(q: ArrayLike, n: int, names: Sequence[str] = ()) -> Array:
    """Commanded inputs as a float array (..., n), checked for shape only.

    Raises
    ------
    InvalidInputError
        Not numeric, or a last axis of another length.
    """
    return _last_axis(q, n, "inputs", names)


def as_points(points: ArrayLike, n: int, names: Sequence[str] = ()) -> Array:
    """Points as a float array (..., n), checked for shape only.

    Raises
    ------
    InvalidInputError
        Not numeric, or a last axis of another length.
    """
    return _last_axis(points, n, "points", names)


def _last_axis(value: ArrayLike, n: int, what: str, names: Sequence[str]) -> Array:
    a = real_array(value, what)   # texts, bools, masks, objects, None refused by name
    if a.ndim == 0 or a.shape[-1] != n:
        listed = f" ({', '.join(names)})" if names else ""
        raise InvalidInputError(f"{what} must have shape (..., {n}){listed}, got {a.shape}",
                                name=what)
    return a


def check_broadcast(params: Array, q: Array, what: str = "inputs") -> None:
    """Refuse a batch of parameter vectors (..., n) whose leading shape does not broadcast
    against that of the inputs or points (..., k).

    Raises
    ------
    InvalidInputError
        Naming both shapes.
    """
    try:
        np.broadcast_shapes(params.shape[:-1], q.shape[:-1])
    except ValueError:
        raise InvalidInputError(f"params of shape {params.shape} do not broadcast against "
                                f"{what} of shape {q.shape} (their leading shapes "
                                f"{params.shape[:-1]} and {q.shape[:-1]})", name="params"
                                ) from None
