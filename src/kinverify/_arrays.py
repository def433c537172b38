"""What a numeric argument of the library may be: real numbers, refused in words otherwise.

numpy converts more than numbers to floats: the text ``"12.5"`` (a number typed into a form),
``True`` (1.0), a masked array (its mask silently dropped), an array of Python objects (a
pandas column of mixed types). Each of those is a value a caller did not mean as a coordinate,
so the library's numeric arguments go through :func:`real_array`, which takes floats and
integers of any shape (Python numbers, numpy arrays and scalars, lists) and refuses the rest
with an :class:`~kinverify.errors.InvalidInputError` naming the argument, what it got and what
it takes. Finiteness is each caller's own check (it words the element and the limit).
"""

from __future__ import annotations

import numbers

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidInputError

__all__ = ["ACCEPTED", "described", "real_array"]

#: What a numeric argument takes, as the errors say it.
ACCEPTED = "floats or integers: a number, a list or a numpy array of them"


def described(value: object) -> str:
    """``value`` in a few words for an error message (its repr, cut to 60 characters)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _refuse(name: str, got: str) -> InvalidInputError:
    return InvalidInputError(f"{name} must be numeric ({ACCEPTED}), got {got}", name=name)


def real_array(value: object, name: str) -> NDArray[np.float64]:
    """``value`` as a float64 array (a 0-d one for a number), not copied when it is one.

    Raises
    ------
    InvalidInputError
        Naming ``name``, for text (numeric or not) and bytes, None, a bool or an array of
        them, a masked array (kinverify reads no masks: give ``a.filled(numpy.nan)`` or
        ``a.compressed()``), a numpy array of Python objects (dtype object; a list of Python
        numbers is read), complex numbers, dates, a ragged list, a mapping, or an integer
        beyond the range of a float.
    """
    if type(value) is np.ndarray:   # the usual cases first (a masked array is a subclass)
        if value.dtype.kind in "fiu":
            return value.astype(np.float64, copy=False)
    elif type(value) is float or type(value) is int:
        try:
            return np.asarray(value, dtype=np.float64)
        except OverflowError:
            raise _refuse(name, f"{described(value)}, beyond the range of a float") from None
    if isinstance(value, np.ma.MaskedArray):
        raise _refuse(name, "a masked array (kinverify reads no masks: give a.filled(numpy.nan) "
                            "or a.compressed())")
    if isinstance(value, str | bytes):
        raise _refuse(name, f"the text {described(value)} (convert it with float() first)")
    if value is None or isinstance(value, bool | np.bool_):
        raise _refuse(name, repr(value))
    if isinstance(value, numbers.Real) and not isinstance(value, np.generic):
        try:
            value = float(value)   # a Python int beyond int64, a Fraction
        except OverflowError:
            raise _refuse(name, f"{described(value)}, beyond the range of a float") from None
    try:
        a = np.asarray(value)
    except (TypeError, ValueError, OverflowError):   # a ragged list, 10**400 inside a list
        raise _refuse(name, f"{described(value)}, not numbers of one shape") from None
    kind = a.dtype.kind
    if kind in "fiu":
        return a.astype(np.float64, copy=False)
    if kind == "O" and not isinstance(value, np.ndarray) and a.ndim and all(
            isinstance(v, numbers.Real) and not isinstance(v, bool) for v in a.flat):
        try:   # a list of integers beyond int64 (or of Fractions): numbers all the same
            return a.astype(np.float64)
        except OverflowError:
            raise _refuse(name, f"{described(value)}, beyond the range of a float") from None
    what = {"b": "bools", "c": "complex numbers", "U": "texts", "S": "bytes",
            "O": "Python objects (dtype object)", "M": "dates", "m": "time spans"}.get(
                kind, f"dtype {a.dtype}")
    got = (f"{type(value).__name__} {described(value)}" if a.ndim == 0 else
           f"an array of {what}, {described(value)}")
    raise _refuse(name, got)


def real_arrays(**named: object) -> list[NDArray[np.float64]]:
    """Each ``name=value`` as :func:`real_array` reads it, broadcast to one shape.

    Raises
    ------
    InvalidInputError
        As :func:`real_array`, naming the argument; shapes that do not broadcast, all named.
    """
    arrays = [real_array(value, name) for name, value in named.items()]
    try:
        return list(np.broadcast_arrays(*arrays))
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in zip(named, arrays, strict=True))
        raise InvalidInputError(f"shapes do not broadcast: {shapes}",
                                name=next(iter(named))) from None
