"""Samples too many to hold at once, streamed in blocks into reducers, in process or on Dask.

A streamed computation is a number of **blocks**, each a pure function of its index (its
random draws come from its own ``numpy.random.SeedSequence`` child), that returns a
fixed-length float vector: its **partial** (a count, sums, a histogram). The partials are
combined in block order, always the same way, so that a run gives the same bits whether its
blocks ran one after another, on threads, or on a Dask cluster.

Reducers:

- :class:`Moments`: count, mean and the matrix of centred cross-products (Chan, Golub and
  LeVeque's pairwise update), from which the covariance;
- :func:`histogram_partial`: counts per bin over fixed edges (and the counts below and above);
- :func:`exact_quantiles`: the order statistics a quantile needs, found in three passes over
  the blocks (extremes, a histogram of 65,536 bins between them, then only the values in the
  bins that hold the wanted ranks), so that a quantile of 10^9 samples is the one
  ``numpy.quantile`` (method ``linear``) would give with all of them in memory.

The runner, :func:`run_blocks`, maps the blocks on threads or, with ``dask=True``, as the
chunks of a ``dask.array`` (``map_blocks``) computed by Dask's configured scheduler: local
threads by default, a cluster when the user has a ``dask.distributed`` client. Dask is an
optional extra (``pip install kinverify[dask]``).
"""

from __future__ import annotations

import collections
import dataclasses
import math
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidInputError
from .progress import Progress, part

__all__ = ["MAX_BLOCKS", "MAX_WORKERS", "QUANTILE_BINS", "Moments", "bin_of",
           "exact_quantiles", "fold_blocks", "histogram_partial", "run_blocks", "whole_number"]

Array = NDArray[np.float64]
Block = Callable[[int], Array]

#: Bins of the histogram that brackets the wanted ranks (the second pass).
QUANTILE_BINS = 65_536


def whole_number(name: str, value: object, lo: int, hi: int) -> int:
    """``value`` as an int in [lo, hi], or InvalidInputError naming it and the range."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not \
            lo <= int(value) <= hi:
        raise InvalidInputError(f"{name} must be a whole number from {lo:,} to {hi:,}, got "
                                f"{value!r}", name=name)
    return int(value)


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(f"{name} must be True or False, got {value!r}", name=name)
    return bool(value)


#: At most this many blocks (and this many threads).
MAX_BLOCKS = 10**9
MAX_WORKERS = 1024


def _partial(block: Block, b: int, width: int) -> Array:
    """Block b's partial as a float vector of ``width``, or InvalidInputError saying how not."""
    part = np.asarray(block(b), dtype=np.float64)
    if part.shape != (width,):
        raise InvalidInputError(f"block {b} gave a partial of shape {part.shape}, not "
                                f"({width},)", name="block")
    return part


def _in_order(block: Block, n_blocks: int, width: int, workers: int) -> Iterator[Array]:
    """Each block's partial in block order, evaluated on ``workers`` threads with at most two
    blocks per thread in flight (the memory of a few blocks, whatever their number); an
    interruption (Ctrl-C) or an error cancels the blocks not yet started."""
    threads = max(1, min(workers, os.cpu_count() or 1))
    if threads == 1:
        for b in range(n_blocks):
            yield _partial(block, b, width)
        return
    pool = ThreadPoolExecutor(max_workers=threads)
    pending: collections.deque[Future[Array]] = collections.deque()
    try:
        for b in range(n_blocks):
            pending.append(pool.submit(_partial, block, b, width))
            if len(pending) >= 2 * threads:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _checked(n_blocks: int, width: int, workers: int, dask: bool) -> tuple[int, int, int, bool]:
    return (whole_number("n_blocks", n_blocks, 1, MAX_BLOCKS),
            whole_number("width", width, 1, 2**31), whole_number("workers", workers, 1,
                                                                  MAX_WORKERS),
            _flag("dask", dask))


def run_blocks(block: Block, n_blocks: int, width: int, *, workers: int = 1,
               dask: bool = False, progress: Progress | None = None) -> Array:
    """Every block's partial, in block order, shape (n_blocks, width).

    Parameters
    ----------
    block : callable
        ``block(b)`` -> the partial of block b, a float vector of ``width`` entries.
    n_blocks, width : int
        At least 1 each.
    workers : int
        Threads in process (1 to 1024; at most the machine's cores are used); ignored with
        ``dask``.
    dask : bool
        Offer the blocks to Dask: one chunk of a ``dask.array`` per block (``map_blocks``),
        computed by Dask's configured scheduler.
    progress : callable, optional
        Told ``(blocks done, n_blocks)`` as each block's partial comes in, in block order
        (:mod:`kinverify.progress`; on Dask once, when all are in).

    Raises
    ------
    InvalidInputError
        A count out of range, a partial of another width, or ``dask`` without Dask installed.
    """
    n_blocks, width, workers, dask = _checked(n_blocks, width, workers, dask)
    if dask:
        parts = np.asarray(_dask_parts(block, n_blocks, width).compute())
        if progress is not None:
            progress(n_blocks, n_blocks)
        return parts
    out = np.empty((n_blocks, width))
    for b, partial in enumerate(_in_order(block, n_blocks, width, workers)):
        out[b] = partial
        if progress is not None:
            progress(b + 1, n_blocks)
    return out


def fold_blocks(block: Block, n_blocks: int, width: int, sums: int, *, workers: int = 1,
                dask: bool = False, progress: Progress | None = None) -> Array:
    """The blocks' partials folded into one (width,): the first ``sums`` entries summed (exact,
    in any order, while they are whole numbers below 2^53: counts), the rest the largest of
    each (a minimum is folded as the largest of its negatives). Nothing order-dependent is
    folded, so a Dask reduction gives the in-process bits; in process only a few partials
    are held at a time. ``progress``: as for :func:`run_blocks`.

    Raises
    ------
    InvalidInputError
        A count out of range (``sums`` 0 to ``width``), a partial of another width, or
        ``dask`` without Dask installed.
    """
    n_blocks, width, workers, dask = _checked(n_blocks, width, workers, dask)
    sums = whole_number("sums", sums, 0, width)
    if dask:
        da = _dask_array()
        parts = _dask_parts(block, n_blocks, width)
        total, top = da.compute(parts[:, :sums].sum(axis=0), parts[:, sums:].max(axis=0))
        if progress is not None:
            progress(n_blocks, n_blocks)
        return np.concatenate([total, top])
    out = np.concatenate([np.zeros(sums), np.full(width - sums, -np.inf)])
    for b, partial in enumerate(_in_order(block, n_blocks, width, workers)):
        out[:sums] += partial[:sums]
        np.maximum(out[sums:], partial[sums:], out=out[sums:])
        if progress is not None:
            progress(b + 1, n_blocks)
    return out


def _dask_parts(block: Block, n_blocks: int, width: int) -> Any:
    """The blocks as the chunks of a (n_blocks, width) ``dask.array``."""
    da = _dask_array()

    def chunk(index: NDArray[np.int64]) -> Array:
        return _partial(block, int(index[0]), width).reshape(1, width)

    return da.map_blocks(chunk, da.arange(n_blocks, chunks=1, dtype=np.int64), new_axis=1,
                         chunks=(1, width), dtype=np.float64)


def _dask_array() -> Any:
    """``dask.array``, or the error that says how to install it."""
    try:
        import dask.array as da
    except ImportError:
        raise InvalidInputError("dask=True needs Dask (pip install 'kinverify[dask]')",
                                name="dask") from None
    return da


@dataclasses.dataclass(frozen=True)
class Moments:
    """Count, mean (d,) and centred cross-products (d, d) of samples of d coordinates."""

    n: int
    mean: Array
    m2: Array

    @classmethod
    def of(cls, values: Array) -> Moments:
        """The moments of values (n, d)."""
        n = len(values)
        if n == 0:
            d = values.shape[1]
            return cls(0, np.zeros(d), np.zeros((d, d)))
        mean = values.mean(axis=0)
        centred = values - mean
        return cls(n, mean, centred.T @ centred)

    def partial(self) -> Array:
        """As a partial: [n, mean..., m2...]."""
        return np.concatenate([[float(self.n)], self.mean, self.m2.ravel()])

    @classmethod
    def from_partial(cls, p: Array, d: int) -> Moments:
        return cls(int(p[0]), p[1:1 + d].copy(), p[1 + d:1 + d + d * d].reshape(d, d).copy())

    def merge(self, other: Moments) -> Moments:
        """The moments of both samples together (Chan, Golub and LeVeque 1979)."""
        if other.n == 0:
            return self
        if self.n == 0:
            return other
        n = self.n + other.n
        delta = other.mean - self.mean
        mean = self.mean + delta * (other.n / n)
        m2 = self.m2 + other.m2 + np.outer(delta, delta) * (self.n * other.n / n)
        return Moments(n, mean, m2)

    @property
    def covariance(self) -> Array:
        """The sample covariance (d, d) (n - 1 in the denominator; NaN for n < 2)."""
        return self.m2 / (self.n - 1) if self.n > 1 else np.full_like(self.m2, np.nan)


def bin_of(values: Array, lo: float, hi: float, bins: int) -> NDArray[np.intp]:
    """The bin of each value in ``bins`` equal bins over [lo, hi] (hi in the last bin; values
    outside are clipped into the end bins). The same arithmetic in every pass."""
    if hi <= lo:
        return np.zeros(values.shape, dtype=np.intp)
    k = np.floor((values - lo) * (bins / (hi - lo)))
    return np.clip(k, 0, bins - 1).astype(np.intp)


def histogram_partial(values: Array, lo: float, hi: float, bins: int) -> Array:
    """Counts of values in ``bins`` equal bins over [lo, hi], as floats (exact below 2^53)."""
    return np.bincount(bin_of(values, lo, hi, bins), minlength=bins).astype(np.float64)


def _ranks(n: int, p: float) -> tuple[int, int, float]:
    """The order statistics (0-based) and weight numpy's ``linear`` quantile uses."""
    virtual = (n - 1) * p
    below = math.floor(virtual)
    return below, min(below + 1, n - 1), virtual - below


def exact_quantiles(sample: Callable[[int], Array], n_blocks: int,
                    probabilities: Sequence[float], *, workers: int = 1, dask: bool = False,
                    extremes: tuple[Array, Array] | None = None,
                    progress: Progress | None = None) -> Array:
    """Quantiles of each coordinate of a streamed sample, exactly as ``numpy.quantile`` gives
    them (``linear``, along axis 0) on the whole sample, without holding it.

    Parameters
    ----------
    sample : callable
        ``sample(b)`` -> block b's values, shape (m_b, d) (the same every time it is asked).
    probabilities : sequence of float
        In [0, 1].
    extremes : (ndarray, ndarray), optional
        Each coordinate's minimum and maximum (d,) when already known (else a first pass over
        the blocks finds them).
    progress : callable, optional
        Told ``(blocks done, total)`` over the passes: ``total`` is ``n_blocks`` times the
        passes (3, or 2 with ``extremes``; :mod:`kinverify.progress`).

    Returns
    -------
    ndarray, shape (d, len(probabilities))

    Raises
    ------
    InvalidInputError
        An empty sample.
    """
    try:
        p = np.array(probabilities, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInputError(f"probabilities must be numbers, got {probabilities!r}",
                                name="probabilities") from None
    if not np.all((p >= 0.0) & (p <= 1.0)):   # NaN fails too
        raise InvalidInputError(f"probabilities must lie in [0, 1], got {probabilities!r}",
                                name="probabilities")
    probabilities = p.tolist()
    whole_number("n_blocks", n_blocks, 1, MAX_BLOCKS)
    passes = 3 if extremes is None else 2
    told = [part(progress, k * n_blocks, 1, passes * n_blocks) for k in range(passes)]

    raw = sample

    def values_of(b: int) -> Array:
        v = np.asarray(raw(b), dtype=np.float64)
        if v.ndim != 2 or (v.size and not np.isfinite(v).all()):
            raise InvalidInputError(f"block {b} must give finite values of shape (m, d), got "
                                    f"shape {v.shape}" + ("" if v.ndim != 2 else
                                                          " with NaN or infinite values"),
                                    name="sample")
        return v

    if extremes is None:
        d = values_of(0).shape[1]
        ends = run_blocks(lambda b: _extremes(values_of(b)), n_blocks, 2 * d,
                          workers=workers, dask=dask, progress=told.pop(0))
        lo, hi = ends[:, :d].min(axis=0), ends[:, d:].max(axis=0)
    else:
        lo, hi = (np.asarray(e, dtype=np.float64).reshape(-1) for e in extremes)
        d = lo.size
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        if extremes is None:   # every block empty
            raise InvalidInputError("no values to take quantiles of", name="values")
        raise InvalidInputError("extremes must be finite", name="extremes")
    sample = values_of
    bins = QUANTILE_BINS

    def histograms(b: int) -> Array:
        v = sample(b)
        return np.concatenate([histogram_partial(v[:, j], lo[j], hi[j], bins)
                               for j in range(d)])

    counts = run_blocks(histograms, n_blocks, d * bins, workers=workers, dask=dask,
                        progress=told.pop(0)).reshape(n_blocks, d, bins)
    total = counts.sum(axis=0)                                  # (d, bins)
    n = int(total[0].sum())
    if n == 0:
        raise InvalidInputError("no values to take quantiles of", name="values")
    wanted = [_ranks(n, p) for p in probabilities]
    ranks = sorted({r for below, above, _ in wanted for r in (below, above)})
    cumulative = np.cumsum(total, axis=1)                       # (d, bins)
    # per coordinate, the bins that hold the wanted ranks, and the most any block has in them
    held = [sorted({int(np.searchsorted(cumulative[j], r, side="right")) for r in ranks})
            for j in range(d)]
    widths = [int(counts[:, j, held[j]].sum(axis=1).max()) for j in range(d)]

    def gather(b: int) -> Array:
        v = sample(b)
        parts = []
        for j in range(d):
            picked = v[:, j][np.isin(bin_of(v[:, j], lo[j], hi[j], bins), held[j])]
            part = np.full(widths[j], np.nan)
            part[:picked.size] = picked
            parts.append(part)
        return np.concatenate(parts)

    found = run_blocks(gather, n_blocks, sum(widths), workers=workers, dask=dask,
                       progress=told.pop(0))
    out = np.empty((d, len(wanted)))
    start = 0
    for j in range(d):
        values = found[:, start:start + widths[j]].ravel()
        start += widths[j]
        values = np.sort(values[~np.isnan(values)])   # the chosen bins' values, in order
        below_bin = {k: (int(cumulative[j, k - 1]) if k > 0 else 0) for k in held[j]}
        before, offset = 0, {}
        for k in held[j]:
            offset[k] = before
            before += int(total[j, k])

        def value(r: int, j: int = j, values: Array = values,
                  below_bin: dict[int, int] = below_bin, offset: dict[int, int] = offset
                  ) -> float:
            k = int(np.searchsorted(cumulative[j], r, side="right"))
            return float(values[offset[k] + r - below_bin[k]])

        for i, (below, above, weight) in enumerate(wanted):
            # numpy's own interpolation between the two order statistics
            out[j, i] = np.quantile(np.array([value(below), value(above)]), weight)
    return out


def _extremes(values: Array) -> Array:
    """[minimum (d), maximum (d)] of values (m, d) (inf, -inf for no values)."""
    if len(values) == 0:
        d = values.shape[1]
        return np.concatenate([np.full(d, np.inf), np.full(d, -np.inf)])
    return np.concatenate([values.min(axis=0), values.max(axis=0)])
