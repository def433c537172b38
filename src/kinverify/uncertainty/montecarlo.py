"""JCGM 101 Monte Carlo propagation of a budget to a mechanism's point, and the validation of
the GUM against it (JCGM 101 section 8).

Draws come in fixed **blocks** of :data:`BLOCK` trials, block b from the generator of the b-th
child of ``numpy.random.SeedSequence(seed)``: the same seed gives the same trials, and the same
result, whatever ``batch_size`` (how many trials are evaluated at once). Within a block each
input is drawn in the budget's order: an independent input from its distribution (normal,
rectangular, triangular as the difference of two uniforms, U-shaped as a cosine of a uniform),
the correlated (normal) ones jointly from their covariance.

**Adaptive** (JCGM 101 7.9): blocks are the procedure's batches; after each one (from the
second), for each coordinate, the standard deviations of the batches' means, standard
uncertainties and coverage interval ends are compared with the numerical tolerance delta = 1/2
10^l of the standard uncertainty written with ``ndig`` significant digits (u = c 10^l); the
procedure stops when twice each is within delta. **Fixed**: ``trials`` given.

Results per coordinate: the mean, the standard deviation (the standard uncertainty), the
probabilistically symmetric coverage interval (95.45 %, the GUM's U); and the covariance.
**Validation**: d_low = |y - U - y_low|, d_high = |y + U - y_high| against delta (GUM's y and U
against the Monte Carlo interval's ends); the GUM is valid when both are within delta on every
coordinate.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._display import Table, Tabular, result_repr
from ..errors import InvalidInputError
from ..mechanism import Mechanism, as_mechanism
from ..progress import Progress, Tally
from ..streaming import Moments
from .budget import Budget
from .gum import COVERAGE, GumResult
from .model import Plan, evaluate

__all__ = ["BLOCK", "MAX_TRIALS", "MIN_TRIALS", "MonteCarloResult", "Validation", "draw",
           "monte_carlo",
           "numerical_tolerance", "validate"]

Array = NDArray[np.float64]

#: Trials per block (the adaptive procedure's batch, and the unit of the random stream).
BLOCK = 10_000
#: At most this many trials in the adaptive procedure.
MAX_TRIALS = 10_000_000
#: At least this many trials when a fixed number is asked for.
MIN_TRIALS = 10_000


def numerical_tolerance(u: float, ndig: int) -> float:
    """delta = 1/2 10^l with u = c 10^l, c an ``ndig``-digit integer (JCGM 101 7.9.2)."""
    if not u > 0:
        return 0.0
    exponent = math.floor(math.log10(abs(u))) - (ndig - 1)
    return 0.5 * 10.0**exponent


class _Sampler:
    """How to draw a budget's inputs, prepared once."""

    def __init__(self, budget: Budget) -> None:
        n = len(budget)
        corr = budget.correlation
        self.n = n
        self.coupled = [k for k in range(n) if (np.abs(corr[k]) > 1e-15).sum() > 1]
        self.values = np.array([i.value for i in budget.inputs])
        spread = np.array([i.half_width if i.half_width is not None else i.u
                           for i in budget.inputs])
        self.groups = []
        for kind in ("normal", "rectangular", "triangular", "u-shaped"):
            rows = np.array([k for k, item in enumerate(budget.inputs)
                             if item.distribution == kind and k not in self.coupled],
                            dtype=np.intp)
            if rows.size:
                self.groups.append((kind, rows, spread[rows][:, None], self.values[rows][:, None]))
        self.root = None
        if self.coupled:
            cov = budget.covariance[np.ix_(self.coupled, self.coupled)]
            lam, vec = np.linalg.eigh(cov)
            self.root = vec * np.sqrt(np.clip(lam, 0.0, None))

    def fill(self, rng: np.random.Generator, out: Array) -> None:
        """Fill ``out`` (N, m) with m draws: each input's value plus its deviation, in a fixed
        order (the independent normal inputs, the rectangular, the triangular, the U-shaped,
        each kind in one call, then the correlated block)."""
        m = out.shape[1]
        for kind, rows, spread, values in self.groups:
            if kind == "normal":
                dev = rng.standard_normal((rows.size, m))
            elif kind == "rectangular":
                dev = rng.random((rows.size, m))
                dev *= 2.0
                dev -= 1.0
            elif kind == "triangular":
                dev = rng.random((rows.size, m)) - rng.random((rows.size, m))
            else:
                dev = np.cos(math.pi * rng.random((rows.size, m)))
            dev *= spread
            dev += values
            out[rows] = dev
        if self.root is not None:
            z = rng.standard_normal((len(self.coupled), m))
            out[self.coupled] = self.values[self.coupled][:, None] + self.root @ z


def draw(budget: Budget, rng: np.random.Generator, m: int) -> Array:
    """M draws of the inputs, (M, N): each input's value plus its deviation (a view of an
    (N, M) array: each input's draws contiguous)."""
    out = np.empty((len(budget), m))
    _Sampler(budget).fill(rng, out)
    return out.T


@dataclasses.dataclass(frozen=True)
class MonteCarloResult(Tabular):
    """A Monte Carlo propagation at one posture.

    Attributes
    ----------
    trials : int
        M (valid and invalid).
    invalid : int
        Trials whose draw made the posture invalid (excluded: the model is undefined there).
    adaptive : bool
    ndig : int
    tolerance : float
        The numerical tolerance delta reached (mm; the largest of the coordinates').
    mean, std : ndarray, shape (n_out,)
        mm.
    covariance : ndarray, shape (n_out, n_out)
    interval : ndarray, shape (n_out, 2)
        Per coordinate the probabilistically symmetric 95.45 % coverage interval [low, high].
    seed : int or None
    converged : bool
        The adaptive procedure met its tolerance (False when it stopped at
        :data:`MAX_TRIALS`; True for a fixed number of trials).
    values : ndarray, shape (M, n_out), optional
        The trials' points (kept when asked for).
    axes : tuple of str
        The point's coordinates (``x, z`` or ``x, y``).
    frame : str
        Of the point.

    In a notebook: a short ``repr``, an HTML table and ``to_frame()``, one row per coordinate.
    """

    trials: int
    invalid: int
    adaptive: bool
    ndig: int
    tolerance: float
    mean: Array
    std: Array
    covariance: Array
    interval: Array
    seed: int | None
    converged: bool = True
    values: Array | None = None
    axes: tuple[str, ...] = ("y1", "y2")
    frame: str = "device"

    def __repr__(self) -> str:
        how = "adaptive" if self.adaptive else "fixed"
        return result_repr("MonteCarloResult", [
            f"{self.trials:,} trials ({how}, seed {self.seed}"
            + (f", {self.invalid:,} out of reach" if self.invalid else "")
            + (", not converged" if not self.converged else "") + f"), {self.frame} frame",
            "; ".join(f"u({c}) = {self.std[i]:.4f} mm, interval [{self.interval[i, 0]:.4f}, "
                      f"{self.interval[i, 1]:.4f}] mm" for i, c in enumerate(self.axes))])

    def _table(self) -> Table:
        how = "adaptive" if self.adaptive else "fixed"
        return Table(f"Monte Carlo (JCGM 101), mm, {self.frame} frame: each coordinate's "
                     f"mean, standard uncertainty and {COVERAGE:.2%} coverage interval",
                     {"coordinate": list(self.axes), "mean": self.mean, "std": self.std,
                      "low": self.interval[:, 0], "high": self.interval[:, 1]},
                     [("trials", f"{self.trials:,} ({how}, seed {self.seed})"),
                      ("out of reach", f"{self.invalid:,}"),
                      ("numerical tolerance", f"{self.tolerance:.2g} mm ({self.ndig} "
                                              "significant digits)"),
                      ("converged", "yes" if self.converged else "no")], index="coordinate")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (``monte_carlo`` of ``uncertainty --json``)."""
        return {"trials": self.trials, "invalid": self.invalid, "adaptive": self.adaptive,
                "converged": self.converged, "ndig": self.ndig, "tolerance": self.tolerance,
                "seed": self.seed,
                "coverage_probability": COVERAGE, "mean": self.mean.tolist(),
                "std": self.std.tolist(), "covariance": self.covariance.tolist(),
                "interval": self.interval.tolist()}


def _column_interval(values: Array) -> Array:
    """[low, high] of the probabilistically symmetric coverage interval of one coordinate."""
    lo, hi = (1.0 - COVERAGE) / 2.0, (1.0 + COVERAGE) / 2.0
    return np.asarray(np.quantile(values, [lo, hi]))


def _interval(values: Array) -> Array:
    lo, hi = (1.0 - COVERAGE) / 2.0, (1.0 + COVERAGE) / 2.0
    return np.asarray(np.quantile(values, [lo, hi], axis=0).T)   # (n_out, 2): per coordinate


def monte_carlo(mech: Mechanism, budget: Budget, q: ArrayLike, *, frame: str = "device",
                seed: int | None = 0, trials: int | None = None, ndig: int = 2,
                batch_size: int = 50_000, workers: int = 2,
                keep: bool = False, progress: Progress | None = None) -> MonteCarloResult:
    """The Monte Carlo of a budget at commanded inputs q (n_in,).

    Parameters
    ----------
    seed : int or None
        Of the ``SeedSequence`` the blocks' generators spawn from (recorded in the result).
    trials : int, optional
        A fixed number of trials; None: the adaptive procedure.
    ndig : int
        Significant digits of the standard uncertainty the adaptive procedure aims at.
    batch_size : int
        Trials evaluated at once (whole blocks); does not change the result.
    workers : int
        Threads evaluating chunks side by side (at most the machine's cores); does not change
        the result (each chunk's blocks come from their own generators, taken in order).
    keep : bool
        Keep every trial's point in ``values``.
    progress : callable, optional
        Told ``(trials taken, trials)`` as each chunk (adaptive: each block) is taken in, the
        total None while the adaptive procedure runs; the last call is ``(M, M)``
        (:mod:`kinverify.progress`).

    Raises
    ------
    InvalidInputError
        Fewer than the minimum of trials, more than :data:`MAX_TRIALS` (held in memory: use
        :func:`~kinverify.uncertainty.streamed.monte_carlo_streamed`), ndig outside 1-4, or no
        valid trial.
    """
    mech = as_mechanism(mech)
    if trials is not None and (isinstance(trials, bool) or not isinstance(trials, int)
                               or trials < MIN_TRIALS):
        raise InvalidInputError(f"trials must be a whole number >= {MIN_TRIALS:,} (JCGM 101 "
                                "7.2: a 95 % coverage interval needs far more than a few "
                                f"hundred), got {trials!r}", name="trials")
    if trials is not None and trials > MAX_TRIALS:
        # every trial's point is held for the exact quantiles (about 17 bytes each, more
        # while sorting): refused before any work, not a MemoryError after it
        raise InvalidInputError(f"trials beyond {MAX_TRIALS:,} are held in memory here "
                                f"(about {trials * 17 / 1e9:.3g} GB for {trials:,}): use "
                                "kinverify.uncertainty.streamed.monte_carlo_streamed, which "
                                "streams them (the command line does beyond that)",
                                name="trials")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise InvalidInputError(f"seed must be a whole number >= 0, got {seed!r}", name="seed")
    if isinstance(ndig, bool) or not isinstance(ndig, int) or not 1 <= ndig <= 4:
        raise InvalidInputError(f"ndig must be 1, 2, 3 or 4, got {ndig!r}", name="ndig")
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise InvalidInputError(f"batch_size must be a whole number >= 1, got {batch_size!r}",
                                name="batch_size")
    plan = Plan(mech, budget, q, frame)
    sampler = _Sampler(budget)
    sequence = np.random.SeedSequence(seed)
    per_call = max(1, batch_size // BLOCK)
    target = trials if trials is not None else MAX_TRIALS
    blocks: list[Array] = []
    valid_blocks: list[NDArray[np.bool_]] = []
    stats: list[Array] = []     # per block: mean, std, low, high (n_out each)
    planned = 0
    stopped = False
    tolerance = math.inf

    def run(children: list[np.random.SeedSequence], sizes: list[int]
            ) -> tuple[Array, NDArray[np.bool_], list[Moments]]:
        rows = np.empty((len(budget), sum(sizes)))
        start = 0
        for child, size in zip(children, sizes, strict=True):
            sampler.fill(np.random.default_rng(child), rows[:, start:start + size])
            start += size
        y, ok = evaluate(plan, rows.T)
        # each block's moments, on the worker's core; merged in the stream's order, they give
        # the same bits whatever the batch size
        bounds = np.cumsum([0, *sizes])
        return y, ok, [Moments.of(y[a:b][ok[a:b]]) for a, b in itertools.pairwise(bounds)]

    n_workers = max(1, min(workers, os.cpu_count() or 1))
    n_out = len(mech.outputs)
    moments = Moments(0, np.zeros(n_out), np.zeros((n_out, n_out)))
    tally = Tally(progress, trials)
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        while planned < target and not stopped:
            jobs = []
            for _ in range(n_workers):   # one chunk per worker, in the stream's order
                sizes: list[int] = []
                while len(sizes) < per_call and planned < target:
                    sizes.append(min(BLOCK, target - planned))
                    planned += sizes[-1]
                if not sizes:
                    break
                jobs.append((sizes, pool.submit(run, sequence.spawn(len(sizes)), sizes)))
            for sizes, job in jobs:
                y, ok, block_moments = job.result()
                if trials is not None:  # fixed: no per-block statistics
                    blocks.append(y)
                    valid_blocks.append(ok)
                    for bm in block_moments:
                        moments = moments.merge(bm)
                    tally.add(sum(sizes))
                    continue
                start = 0
                for size, bm in zip(sizes, block_moments, strict=True):
                    yb, okb = y[start:start + size], ok[start:start + size]
                    start += size
                    blocks.append(yb)
                    valid_blocks.append(okb)
                    moments = moments.merge(bm)
                    tally.add(size)
                    good = yb[okb]
                    if len(good) < 10:
                        raise InvalidInputError("the draws put the posture out of reach in "
                                                "nearly every trial: no Monte Carlo result",
                                                name="budget")
                    lo_hi = _interval(good)
                    stats.append(np.concatenate([good.mean(axis=0), good.std(axis=0, ddof=1),
                                                 lo_hi[:, 0], lo_hi[:, 1]]))
                    if len(stats) >= 2:
                        tolerance, stopped = _converged(np.array(stats), ndig)
                        if stopped:
                            break
                if stopped:
                    break
        values = np.vstack(blocks) if len(blocks) > 1 else blocks[0]
        ok_all = np.concatenate(valid_blocks)
        good = values if ok_all.all() else values[ok_all]
        if len(good) < 2:
            raise InvalidInputError("the draws put the posture out of reach in every trial: "
                                    "no Monte Carlo result", name="budget")
        # the interval: each coordinate's order statistics, side by side on the workers
        interval = np.array(list(pool.map(_column_interval, good.T)))
    mean = moments.mean
    cov = moments.covariance
    std = np.sqrt(np.diag(cov))
    delta = max(numerical_tolerance(float(s), ndig) for s in std)
    if trials is not None:
        tolerance = delta
    tally.finish()
    return MonteCarloResult(trials=len(values), invalid=int((~ok_all).sum()),
                            adaptive=trials is None, ndig=ndig, tolerance=float(tolerance),
                            mean=mean, std=std, covariance=cov, interval=interval,
                            seed=seed, converged=trials is not None or stopped,
                            values=values if keep else None, axes=mech.output_names,
                            frame=frame)


def _converged(stats: Array, ndig: int) -> tuple[float, bool]:
    """JCGM 101 7.9.4: the batches' spread against the numerical tolerance."""
    h = len(stats)
    n = stats.shape[1] // 4                                     # mean, std, low, high each
    spread = stats.std(axis=0, ddof=1) / math.sqrt(h)            # of the averages
    u = stats[:, n:2 * n].mean(axis=0)
    delta = np.array([numerical_tolerance(float(v), ndig) for v in u])
    need = np.tile(delta, 4)
    return float(delta.max()), bool(np.all(2.0 * spread <= need))


@dataclasses.dataclass(frozen=True)
class Validation:
    """JCGM 101 section 8: the GUM's interval against the Monte Carlo's, per coordinate."""

    d_low: Array
    d_high: Array
    tolerance: Array
    valid: bool | None
    reason: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (``valid`` null: not judged, ``reason`` says why)."""
        return {"d_low": self.d_low.tolist(), "d_high": self.d_high.tolist(),
                "tolerance": self.tolerance.tolist(), "valid": self.valid,
                "reason": self.reason}


#: A fixed number of trials below this is too few to judge the GUM by (its own numerical
#: error is then comparable to the tolerance); the adaptive procedure judges once converged.
MIN_JUDGED_TRIALS = 100_000
#: Above this share of trials out of reach the model's distribution is cut: not judged.
MAX_INVALID_SHARE = 0.01


def validate(g: GumResult, mc: MonteCarloResult) -> Validation:
    """Whether the GUM's y +/- U agrees with the Monte Carlo's coverage interval to the
    numerical tolerance of the Monte Carlo's standard uncertainties (at ``mc.ndig``).

    Judged only on a Monte Carlo that can judge: adaptive and converged, or fixed with at least
    :data:`MIN_JUDGED_TRIALS` trials, and at most :data:`MAX_INVALID_SHARE` of them out of
    reach; else ``valid`` is None with the reason."""
    if g.point.ndim != 1:
        raise ValueError("validate compares one posture")
    low, high = g.point - g.U, g.point + g.U
    d_low = np.abs(low - mc.interval[:, 0])
    d_high = np.abs(high - mc.interval[:, 1])
    tol = np.array([numerical_tolerance(float(s), mc.ndig) for s in mc.std])
    if mc.adaptive and not mc.converged:
        return Validation(d_low, d_high, tol, None, "the adaptive Monte Carlo did not reach its "
                          "tolerance: not judged")
    if not mc.adaptive and mc.trials < MIN_JUDGED_TRIALS:
        return Validation(d_low, d_high, tol, None, f"{mc.trials:,} trials are too few to judge "
                          f"by (at least {MIN_JUDGED_TRIALS:,}, or the adaptive procedure)")
    if mc.invalid > MAX_INVALID_SHARE * mc.trials:
        return Validation(d_low, d_high, tol, None, f"{mc.invalid:,} of {mc.trials:,} trials "
                          "left the workspace: the model's distribution is cut there, not judged")
    ok = bool(np.all(d_low <= tol) and np.all(d_high <= tol))
    return Validation(d_low, d_high, tol, ok, "JCGM 101 section 8: both ends within the "
                      "tolerance" if ok else "JCGM 101 section 8: an end differs by more than "
                      "the tolerance")
