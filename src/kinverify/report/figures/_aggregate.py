"""What a figure of many points draws instead of one mark per point: each point's quantiles
over its observations, the mean of a quantity over the cells of a grid, the largest in each
cell (all O(n) or O(n log n), numpy, no loop over points) and the caption's sentence saying
so.

Which campaigns are "many points" is :mod:`kinverify._listing`'s rule.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..._listing import WORST_NAMED
from ...campaign.records import Grouping

__all__ = ["aggregated", "cell_means", "cells_of", "group_quantiles", "largest_per_cell"]

Array = NDArray[np.float64]


def group_quantiles(g: Grouping, values: Array, qs: tuple[float, ...]) -> Array:
    """Each group's quantiles of ``values`` (n,) over its observations, shape (k, len(qs)),
    linear interpolation between order statistics (numpy's default); one sort in all."""
    v = np.asarray(values, dtype=np.float64)
    order = np.lexsort((v, g.code))                 # by group, ascending within each
    ranked = v[order]
    start = g.bounds[:-1].astype(np.float64)
    count = g.counts.astype(np.float64)
    out = np.empty((len(g.names), len(qs)))
    for j, q in enumerate(qs):
        pos = start + q * (count - 1.0)
        lo = np.floor(pos).astype(np.intp)
        hi = np.minimum(lo + 1, g.bounds[1:] - 1)
        frac = pos - lo
        out[:, j] = ranked[lo] + frac * (ranked[hi] - ranked[lo])
    return out


def cells_of(xy: Array, bins: int) -> tuple[Array, Array, NDArray[np.intp]]:
    """A ``bins`` x ``bins`` grid spanning the points ``xy`` (n, 2) (mm, any frame): its
    edges, (bins + 1,) each, and each point's cell, x bin * bins + y bin, (n,)."""
    xy = np.asarray(xy, dtype=np.float64)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    width = np.where(hi > lo, hi - lo, 1.0)
    lo, hi = lo - 0.01 * width, hi + 0.01 * width   # the extreme points inside the grid
    xedges, yedges = np.linspace(lo[0], hi[0], bins + 1), np.linspace(lo[1], hi[1], bins + 1)
    ix = np.clip(np.searchsorted(xedges, xy[:, 0], side="right") - 1, 0, bins - 1)
    iy = np.clip(np.searchsorted(yedges, xy[:, 1], side="right") - 1, 0, bins - 1)
    return xedges, yedges, np.asarray(ix * bins + iy, dtype=np.intp)


def largest_per_cell(xy: Array, values: Array, bins: int) -> NDArray[np.intp]:
    """In each non-empty cell of a ``bins`` x ``bins`` grid spanning ``xy`` (n, 2), the index
    of the point of largest ``values`` (n,) (NaN never, while the cell has a number; ties: the
    first), by cell."""
    _, _, cell = cells_of(xy, bins)
    v = np.asarray(values, dtype=np.float64)
    v = np.where(np.isnan(v), -np.inf, v)
    order = np.lexsort((np.arange(v.size), -v, cell))
    first = np.flatnonzero(np.r_[True, np.diff(cell[order]) != 0])
    return np.asarray(order[first], dtype=np.intp)


def cell_means(xy: Array, values: Array, bins: int
               ) -> tuple[Array, Array, Array, NDArray[np.intp]]:
    """The mean of ``values`` (n, c) over the cells of a ``bins`` x ``bins`` grid spanning
    the points ``xy`` (n, 2) (mm, any frame).

    Returns
    -------
    xedges, yedges : ndarray, shape (bins + 1,)
        The grid, in ``xy``'s frame.
    mean : ndarray, shape (bins, bins, c)
        [i, j]: the cell of x bin i and y bin j; NaN where no point falls.
    count : ndarray of int, shape (bins, bins)
    """
    vals = np.asarray(values, dtype=np.float64).reshape(len(xy), -1)
    xedges, yedges, cell = cells_of(xy, bins)
    count = np.bincount(cell, minlength=bins * bins)
    sums = np.stack([np.bincount(cell, weights=vals[:, c], minlength=bins * bins)
                     for c in range(vals.shape[1])], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count[:, None] > 0, sums / np.maximum(count, 1)[:, None], np.nan)
    return (xedges, yedges, mean.reshape(bins, bins, -1),
            np.asarray(count.reshape(bins, bins), dtype=np.intp))


def aggregated(points: int, shows: str) -> str:
    """The caption's sentence for a figure of many points: "2,000 points, too many to draw
    one by one: <shows>." (``shows`` may name ``{worst}``: the number of points labelled)."""
    return (f"{points:,} points, too many to draw one by one: "
            f"{shows.format(worst=min(WORST_NAMED, points))}.")
