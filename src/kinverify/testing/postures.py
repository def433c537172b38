"""Where the checks of :mod:`kinverify.testing` pose a mechanism: postures drawn in a box
inside its ``input_bounds`` with a ``numpy.random.Generator``, kept where ``forward`` says
valid."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..mechanism import Mechanism

Array = NDArray[np.float64]

#: The seed of the default generator: every run without ``rng`` draws the same postures.
DEFAULT_SEED = 20_230_523


def posture_box(mech: Mechanism) -> Array:
    """The box postures are drawn from, shape (n_in, 2), in the inputs' units.

    An input bounded on both sides is drawn over its whole ``input_bounds``. Otherwise it is
    drawn around a centre, ``mech.home_inputs`` where the mechanism has it (else 0), clipped
    into its bounds, with a half-width of pi for an angle (unit ``rad``: a whole turn) or
    ``max(1, |centre|)`` in its unit for anything else, cut by the finite bound.
    """
    bounds = np.asarray(mech.input_bounds, dtype=np.float64)
    n = len(mech.inputs)
    centre = np.zeros(n)
    home = getattr(mech, "home_inputs", None)
    if home is not None:
        h = np.asarray(home, dtype=np.float64)
        if h.shape == (n,) and np.isfinite(h).all():
            centre = h
    box = np.empty((n, 2))
    for k, (coordinate, (lo, hi)) in enumerate(zip(mech.inputs, bounds, strict=True)):
        if np.isfinite(lo) and np.isfinite(hi):
            box[k] = lo, hi
            continue
        c = float(np.clip(centre[k], lo, hi))
        half = math.pi if coordinate.unit == "rad" else max(1.0, abs(c))
        box[k] = max(lo, c - half), min(hi, c + half)
    return box


def sample_postures(mech: Mechanism, n: int, *, rng: np.random.Generator | None = None
                    ) -> Array:
    """``n`` valid postures (n, n_in), drawn uniformly in :func:`posture_box` and kept where
    ``forward`` says valid.

    Raises
    ------
    AssertionError
        Fewer than ``n`` valid among 400 n draws (the message says how many).
    """
    rng = np.random.default_rng(DEFAULT_SEED) if rng is None else rng
    return draw(lambda q: np.asarray(mech.forward(q)[1], dtype=bool), posture_box(mech), n,
                rng)[0]


def draw(valid: Callable[[Array], NDArray[np.bool_]], box: Array, n: int,
         rng: np.random.Generator) -> tuple[Array, Array]:
    """``n`` valid postures drawn in ``box``, and up to ``n`` of the invalid ones drawn."""
    found: list[Array] = []
    rejected: list[Array] = []
    drawn = 0
    while sum(len(f) for f in found) < n and drawn < 400 * n:
        q = rng.uniform(box[:, 0], box[:, 1], size=(8 * n, len(box)))
        drawn += len(q)
        ok = valid(q)
        found.append(q[ok])
        rejected.append(q[~ok])
    out = np.concatenate(found)
    if len(out) < n:
        raise AssertionError(f"only {len(out)} of {drawn} postures drawn in the box "
                             f"{box.tolist()} are valid (forward's mask); {n} are needed")
    return out[:n], np.concatenate(rejected)[:n]
