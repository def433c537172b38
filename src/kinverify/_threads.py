"""Small dense linear algebra on one BLAS thread.

A calibration's least squares, covariances and identifiability are many small dense problems
(a few thousand rows, a few dozen columns): OpenBLAS's threads cost more to wake and join
than they save there, and on a machine shared with other work (a laptop, CI) they make the
whole slower by several times (issue 21: 13.5 s against 4.4 s for the CLI on 1000
observations). :func:`one_blas_thread` runs a function under a BLAS limit of one thread
(threadpoolctl), restoring the previous limits on the way out, whatever the exit.

The limit is process-wide while it holds (a BLAS library has one thread count): a calibration
running beside other BLAS work in another Python thread limits that work too, for its
duration. Nothing else is limited: numba's threads (:mod:`kinverify.backend`) are not BLAS.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from threadpoolctl import threadpool_limits

__all__ = ["one_blas_thread"]

P = ParamSpec("P")
R = TypeVar("R")


def one_blas_thread(fn: Callable[P, R]) -> Callable[P, R]:
    """``fn`` run with the BLAS libraries loaded limited to one thread (a decorator)."""

    @functools.wraps(fn)
    def limited(*args: P.args, **kwargs: P.kwargs) -> R:
        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return limited
