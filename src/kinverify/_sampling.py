"""Evenly spaced subsets of a large sample, without randomness: what a figure or a document
shows of a campaign too large to show whole (both ends always kept)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["evenly_spaced"]


def evenly_spaced(n: int, most: int) -> NDArray[np.intp]:
    """Indices 0..n-1, or ``most`` of them evenly spaced (both ends kept) when n is larger."""
    if n <= most:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, most)).astype(np.intp))
