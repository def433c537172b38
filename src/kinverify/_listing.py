"""How many of a campaign's points one figure, table or sentence names.

A figure, a table of the report or a line on the terminal names every point of a campaign of
up to :data:`EACH_POINT_UP_TO` points. A larger campaign's are not read one by one (2,000
labels are a black square, 2,000 ids a screenful): there the figure draws an aggregate (a
density, an envelope) and names the :data:`WORST_NAMED` worst points, a table lists those
rows, a sentence names them and counts the rest. The files beside the report (results.json,
observations.csv) list every point and every observation whatever the size.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["EACH_POINT_UP_TO", "WORST_NAMED", "each_point", "named", "worst"]

#: A campaign of up to this many points is drawn, tabulated and named point by point.
EACH_POINT_UP_TO = 50
#: Above it, the worst this many points are named (labelled, listed); the rest are counted.
WORST_NAMED = 20


def each_point(points: int) -> bool:
    """Whether a campaign of ``points`` points is shown point by point."""
    return points <= EACH_POINT_UP_TO


def worst(values: ArrayLike, most: int = WORST_NAMED) -> NDArray[np.intp]:
    """The indices of the ``most`` largest of ``values`` (n,), largest first (ties: the
    earlier index first; NaN never chosen while a number is left), in O(n)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    v = np.where(np.isnan(v), -np.inf, v)
    most = min(int(most), v.size)
    if most <= 0:
        return np.zeros(0, dtype=np.intp)
    if most < v.size:
        cut = np.partition(v, v.size - most)[v.size - most]    # the most-th largest
        pick = np.concatenate([np.flatnonzero(v > cut), np.flatnonzero(v == cut)])[:most]
    else:
        pick = np.arange(v.size)
    return np.asarray(pick[np.lexsort((pick, -v[pick]))], dtype=np.intp)


def named(names: Sequence[str], total: int | None = None) -> str:
    """``names`` joined by commas: every one up to :data:`EACH_POINT_UP_TO`, else the first
    :data:`WORST_NAMED` and "and 1,980 more" (``total``: how many there are in all, when
    ``names`` holds only the first ones)."""
    count = len(names) if total is None else int(total)
    if count <= EACH_POINT_UP_TO and len(names) >= count:
        return ", ".join(names[:count])
    shown = list(names[:WORST_NAMED])
    return f"{', '.join(shown)} and {count - len(shown):,} more"
