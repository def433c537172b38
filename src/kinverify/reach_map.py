"""A workspace map from random samples, streamed: as many samples as wanted (10^9 and more).

Points drawn uniformly over a rectangle of the mechanism's plane (device frame, mm) are asked
of the inverse kinematics: per cell of a grid, how many were drawn, how many reached, and the
best and worst condition number of d(point)/d(inputs) among those reached. Every figure is a
count or an extreme, folded in any order to the same bits, so a run on Dask gives the
in-process result for the same seed. Block b draws from ``SeedSequence(seed)``'s b-th child.

The reachable area follows with its standard error: A = a n_reached / n (a the rectangle's
area), u(A) = a sqrt(p (1 - p) / n) with p = n_reached / n.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from ._linalg import condition_number
from .csvfile import MAX_COORDINATE
from .errors import InvalidInputError
from .mechanism import PlanarMechanism
from .progress import Progress, part
from .streaming import MAX_WORKERS, fold_blocks, whole_number

__all__ = ["MAX_SAMPLES", "ReachMap", "reach_map"]

Array = NDArray[np.float64]

#: At most this many samples (10^12).
MAX_SAMPLES = 10**12
#: The box's smallest side, mm (a micrometre).
MIN_SIDE = 1e-3


@dataclasses.dataclass(frozen=True)
class ReachMap:
    """Counts per cell of a grid over a rectangle of the plane (device frame).

    Attributes
    ----------
    edges : (ndarray, ndarray)
        The cells' edges along the plane's two coordinates, mm: (bins + 1,) each.
    drawn, reached : ndarray of int, shape (bins, bins)
        Samples drawn in each cell, and of them those the mechanism reaches.
    condition_min, condition_max : ndarray, shape (bins, bins)
        Best and worst condition number among a cell's reached samples (NaN: none reached).
    samples, seed : int
    """

    edges: tuple[Array, Array]
    drawn: NDArray[np.int64]
    reached: NDArray[np.int64]
    condition_min: Array
    condition_max: Array
    samples: int
    seed: int

    @property
    def fraction(self) -> Array:
        """Share of each cell's samples reached (NaN for a cell without samples)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.drawn > 0, self.reached / np.maximum(self.drawn, 1), np.nan)

    @property
    def area(self) -> tuple[float, float]:
        """The reachable area and its standard uncertainty, mm^2."""
        (x0, x1), (y0, y1) = ((e[0], e[-1]) for e in self.edges)
        box = float((x1 - x0) * (y1 - y0))
        p = float(self.reached.sum()) / self.samples
        return box * p, box * math.sqrt(p * (1.0 - p) / self.samples)


def reach_map(mech: PlanarMechanism, *, samples: int, bins: int = 200, seed: int = 0,
              box: tuple[tuple[float, float], tuple[float, float]] | None = None,
              block: int = 1_000_000, workers: int = 2, dask: bool = False,
              progress: Progress | None = None) -> ReachMap:
    """Sample the plane and map where the mechanism reaches, streamed in blocks.

    Parameters
    ----------
    samples : int
        Points drawn, 1 to :data:`MAX_SAMPLES`.
    bins : int
        Cells along each coordinate (2 to 2,000).
    box : ((lo_1, lo_2), (hi_1, hi_2)), optional
        The rectangle sampled, mm, device frame; default: the workspace's bounding box widened
        by 5 % on every side.
    block : int
        Samples per block (the memory of a block: about 100 bytes per sample).
    workers, dask
        As :func:`kinverify.streaming.fold_blocks`.
    progress : callable, optional
        Told ``(samples mapped, samples)`` as each block is folded in
        (:mod:`kinverify.progress`).

    Raises
    ------
    InvalidInputError
        A count out of range, or an empty box.
    """
    samples = whole_number("samples", samples, 1, MAX_SAMPLES)
    bins = whole_number("bins", bins, 2, 2000)
    block = whole_number("block", block, 1000, 10**8)   # a block's samples are its memory
    seed = whole_number("seed", seed, 0, 2**63 - 1)
    workers = whole_number("workers", workers, 1, MAX_WORKERS)
    if box is None:
        (a0, b0), (a1, b1) = mech.workspace().bbox
        pad = 0.05 * max(a1 - a0, b1 - b0)
        box = ((a0 - pad, b0 - pad), (a1 + pad, b1 + pad))
    try:
        corners = np.array(box, dtype=np.float64).reshape(2, 2)
    except (TypeError, ValueError):
        raise InvalidInputError(f"box must be ((lo_1, lo_2), (hi_1, hi_2)) in mm, got {box!r}",
                                name="box") from None
    (a0, b0), (a1, b1) = corners.tolist()
    if not (np.isfinite(corners).all() and np.abs(corners).max() <= MAX_COORDINATE
            and a1 - a0 >= MIN_SIDE and b1 - b0 >= MIN_SIDE):
        raise InvalidInputError(f"the box must be finite, within +-{MAX_COORDINATE:g} mm, at "
                                f"least {MIN_SIDE:g} mm wide and high, got {box!r}", name="box")
    n_blocks = -(-samples // block)
    cells = bins * bins

    def fold(b: int) -> Array:
        m = min(block, samples - b * block)
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(b,)))
        points = np.column_stack([rng.uniform(a0, a1, m), rng.uniform(b0, b1, m)])
        cell = (np.clip(((points[:, 0] - a0) * (bins / (a1 - a0))).astype(np.intp), 0,
                        bins - 1) * bins
                + np.clip(((points[:, 1] - b0) * (bins / (b1 - b0))).astype(np.intp), 0,
                          bins - 1))
        q, ok = mech.inverse(points)
        with np.errstate(all="ignore"):
            cond = condition_number(mech.jacobian_inputs(q[ok]))
        low = np.full(cells, -np.inf)       # the largest of -condition: the smallest condition
        high = np.full(cells, -np.inf)
        np.maximum.at(low, cell[ok], -cond)
        np.maximum.at(high, cell[ok], cond)
        return np.concatenate([np.bincount(cell, minlength=cells).astype(np.float64),
                               np.bincount(cell[ok], minlength=cells).astype(np.float64),
                               low, high])

    folded = fold_blocks(fold, n_blocks, 4 * cells, 2 * cells, workers=workers, dask=dask,
                         progress=part(progress, 0, block, samples, cap=samples))
    shape = (bins, bins)
    reached = folded[cells:2 * cells]
    low, high = -folded[2 * cells:3 * cells], folded[3 * cells:]
    return ReachMap(edges=(np.linspace(a0, a1, bins + 1), np.linspace(b0, b1, bins + 1)),
                    drawn=folded[:cells].astype(np.int64).reshape(shape),
                    reached=reached.astype(np.int64).reshape(shape),
                    condition_min=np.where(reached > 0, low, np.nan).reshape(shape),
                    condition_max=np.where(reached > 0, high, np.nan).reshape(shape),
                    samples=samples, seed=seed)
