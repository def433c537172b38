"""What every check of :mod:`kinverify.testing` shares: its errors, the context of one
mechanism (settings, postures drawn once, moved parameter vectors) and the calls that turn a
mechanism's exception or warning into a failure naming the call."""

from __future__ import annotations

import dataclasses
import unittest
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .postures import draw, posture_box

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]


#: Central differences step ``STEP`` times a value's magnitude (eps^(1/3), the step that
#: balances truncation against rounding).
STEP = float(np.finfo(np.float64).eps) ** (1.0 / 3.0)
#: Relative moves of the parameters where a check needs a vector other than the nominal.
MOVE = 1e-2
EPS = float(np.finfo(np.float64).eps)


class MechanismContractError(AssertionError):
    """A mechanism breaks its contract: one check of :func:`check_mechanism` failed.

    Attributes
    ----------
    check : str
        The check's name (one of :data:`CHECK_NAMES`).
    posture : tuple of float or None
        The inputs (in the inputs' units) at which it failed, when one posture is to blame.
    """

    def __init__(self, message: str, *, check: str, posture: tuple[float, ...] | None = None
                 ) -> None:
        super().__init__(message)
        self.check = check
        self.posture = posture


class CheckSkipped(unittest.SkipTest):
    """A check that does not apply to this mechanism (the message says why)."""


class BreachError(Exception):
    """A failure inside a check; the runner names the check."""

    def __init__(self, message: str, posture: ArrayLike | None = None) -> None:
        super().__init__(message)
        self.posture = None if posture is None else tuple(float(v) for v in np.ravel(posture))


@dataclasses.dataclass
class Context:
    """What every check of one mechanism shares: settings, and postures drawn once."""

    mech: Any
    rng: np.random.Generator
    n_postures: int
    rtol: float
    atol: float
    jacobian_rtol: float
    _cache: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        self._posture_rng, self._params_rng = self.rng.spawn(2)

    def _postures(self) -> tuple[Array, Array]:
        if "q" not in self._cache:
            def valid(q: Array) -> NDArray[np.bool_]:
                return np.asarray(pair(self, "forward", q, where=" (drawing postures)")[1])
            try:
                self._cache["q"] = draw(valid, posture_box(self.mech), self.n_postures,
                                        self._posture_rng)
            except AssertionError as e:
                raise BreachError(f"drawing postures: {e}") from None
        return self._cache["q"]

    @property
    def q(self) -> Array:
        """The valid postures drawn (n, n_in)."""
        return self._postures()[0]

    @property
    def rejected(self) -> Array:
        """Postures drawn in the box that ``forward`` marked invalid (up to n)."""
        return self._postures()[1]

    def moved(self, shape: tuple[int, ...] = ()) -> Array:
        """Parameter vectors (*shape, n_params): each value moved by MOVE of its magnitude
        (of its unit when 0), in a random direction (the same vectors on every call)."""
        key = f"moved{shape}"
        if key not in self._cache:
            v = self.mech.parameters.to_vector()
            scale = MOVE * np.where(v != 0, np.abs(v), 1.0)
            signs = self._params_rng.choice([-1.0, 1.0], size=(*shape, len(v)))
            self._cache[key] = v + signs * scale
        return self._cache[key]

    def close(self, actual: Array, expected: Array) -> NDArray[np.bool_]:
        """Where ``actual`` agrees with ``expected`` (NaN with NaN) within atol + rtol."""
        a, e = np.asarray(actual, dtype=np.float64), np.asarray(expected, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            ok = (a == e) | (np.abs(a - e) <= self.atol + self.rtol * np.abs(e))
        return np.asarray(ok | (np.isnan(a) & np.isnan(e)))


def text(values: ArrayLike) -> str:
    return "(" + ", ".join(f"{float(v):.10g}" for v in np.ravel(values)) + ")"


def at(mech: Any, q: ArrayLike) -> str:
    names = ", ".join(c.name for c in mech.inputs)
    return f"inputs ({names}) = {text(q)}"


def call(ctx: Context, method: str, *args: Any, where: str = "") -> Any:
    """``mech.method(*args)``; an exception or a warning is a failure naming the call."""
    try:
        return getattr(ctx.mech, method)(*args)
    except Warning as w:
        raise BreachError(f"{method} warned ({type(w).__name__}: {w}){where}: a mechanism never "
                          "warns") from w
    except Exception as e:
        raise BreachError(f"{method} raised {type(e).__name__}: {e}{where}") from e


def pair(ctx: Context, method: str, *args: Any, where: str = "") -> tuple[Array, Mask]:
    """forward or inverse: (values float array, valid bool array), checked to be a pair."""
    out = call(ctx, method, *args, where=where)
    if not (isinstance(out, tuple) and len(out) == 2):
        raise BreachError(f"{method} must return (values, valid), got {type(out).__name__}")
    values, valid = np.asarray(out[0]), np.asarray(out[1])
    if values.dtype != np.float64 or valid.dtype != np.bool_:
        raise BreachError(f"{method} must return float64 values and a bool mask, got "
                          f"{values.dtype} and {valid.dtype}")
    return values, valid


def expect_close(ctx: Context, actual: Array, expected: Array, what: str,
                 postures: Array | None = None) -> None:
    """A failure naming the first element where ``actual`` and ``expected`` differ."""
    a, e = np.asarray(actual), np.asarray(expected)
    if a.shape != e.shape:
        raise BreachError(f"{what}: shape {a.shape}, expected {e.shape}")
    bad = ~ctx.close(a, e)
    if bad.any():
        i = tuple(int(j) for j in np.argwhere(bad)[0])
        posture = None if postures is None or not i else postures[i[0]]
        where = "" if posture is None else f" at {at(ctx.mech, posture)}"
        raise BreachError(f"{what}{where}: {float(a[i]):.12g}, expected {float(e[i]):.12g} "
                          f"(element {i}; tolerance {ctx.atol:g} + {ctx.rtol:g} x |expected|)",
                          posture)
