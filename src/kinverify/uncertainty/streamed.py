"""The Monte Carlo of a budget streamed in blocks: as many trials as wanted (10^9 and more)
in the memory of one block, in process or on a Dask cluster.

Trials are the in-memory Monte Carlo's (:func:`~.montecarlo.monte_carlo`): its blocks of
:data:`~.montecarlo.BLOCK` trials, the b-th from the generator of ``SeedSequence(seed)``'s
b-th child, grouped ``block_trials`` at a time into one streamed block. So the same seed and
number of trials give the same trials either way; the coverage interval's ends are the same
order statistics (:func:`kinverify.streaming.exact_quantiles`), and the mean and covariance
agree to rounding (they are summed in another order). In process or on Dask, the same seed
gives the same bits.

Three passes over the blocks, each drawing and evaluating its trials anew: the moments and the
extremes; a histogram of each coordinate between its extremes; the values in the bins that hold
the interval's ends.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError
from ..mechanism import Mechanism, as_inputs, as_mechanism
from ..progress import Progress
from ..streaming import MAX_WORKERS, Moments, exact_quantiles, run_blocks, whole_number
from .budget import Budget
from .gum import COVERAGE
from .model import Plan, evaluate
from .montecarlo import BLOCK, MAX_TRIALS, MonteCarloResult, _Sampler, numerical_tolerance

__all__ = ["MAX_STREAMED_TRIALS", "monte_carlo_streamed"]

Array = NDArray[np.float64]

#: At most this many trials streamed (10^12: beyond it a run takes weeks on one machine).
MAX_STREAMED_TRIALS = 10**12


def monte_carlo_streamed(mech: Mechanism, budget: Budget, q: ArrayLike, *, trials: int,
                         frame: str = "device", seed: int = 0, ndig: int = 2,
                         block_trials: int = 1_000_000, workers: int = 2,
                         dask: bool = False,
                         progress: Progress | None = None) -> MonteCarloResult:
    """A fixed number of Monte Carlo trials at commanded inputs q (2,), streamed.

    Parameters
    ----------
    trials : int
        A multiple of :data:`~.montecarlo.BLOCK` (10,000), up to :data:`MAX_STREAMED_TRIALS`.
    block_trials : int
        Trials per streamed block (a multiple of 10,000): the memory a block needs is about
        120 bytes per trial. Does not change the result.
    workers : int
        Threads evaluating blocks side by side in process (ignored with ``dask``).
    dask : bool
        Offer the blocks to Dask (:func:`kinverify.streaming.run_blocks`).
    progress : callable, optional
        Told ``(trials evaluated, 3 * trials)`` as each block comes in: each of the three
        passes evaluates every trial (:mod:`kinverify.progress`; on Dask once per pass).

    Raises
    ------
    InvalidInputError
        A trial count or block size that is not a positive multiple of 10,000, a seed that is
        not a whole number >= 0, or no valid trial.
    """
    mech = as_mechanism(mech)
    for name, value in (("trials", trials), ("block_trials", block_trials)):
        if (isinstance(value, bool) or not isinstance(value, int) or value < BLOCK
                or value % BLOCK or value > MAX_STREAMED_TRIALS):
            raise InvalidInputError(f"{name} must be a multiple of {BLOCK:,} from {BLOCK:,} to "
                                    f"{MAX_STREAMED_TRIALS:.0e}, got {value!r}", name=name)
    seed = whole_number("seed", seed, 0, 2**63 - 1)
    workers = whole_number("workers", workers, 1, MAX_WORKERS)
    if len(mech.inputs) != 2 or len(mech.outputs) != 2:
        raise InvalidInputError(f"the streamed Monte Carlo takes a mechanism of two inputs and "
                                f"two outputs; the {mech.kind_label} \"{mech.name}\" has "
                                f"{len(mech.inputs)} and {len(mech.outputs)} (use monte_carlo, "
                                f"up to {MAX_TRIALS:,} trials)", name="mechanism")
    qa = as_inputs(q, 2, mech.input_names)
    if qa.shape != (2,) or not np.isfinite(qa).all():
        raise InvalidInputError(f"q must be one posture's two finite inputs, got {q!r}",
                                name="q")
    if isinstance(ndig, bool) or not isinstance(ndig, int) or not 1 <= ndig <= 4:
        raise InvalidInputError(f"ndig must be 1, 2, 3 or 4, got {ndig!r}", name="ndig")
    plan = Plan(mech, budget, qa, frame)
    sampler = _Sampler(budget)
    per_block = min(block_trials, trials) // BLOCK          # generator blocks per streamed one
    n_blocks = -(-trials // (per_block * BLOCK))
    last = trials // BLOCK                                  # generator blocks in all

    def trials_of(b: int) -> tuple[Array, NDArray[np.bool_]]:
        first = b * per_block
        children = range(first, min(first + per_block, last))
        rows = np.empty((len(budget), len(children) * BLOCK))
        for j, child in enumerate(children):
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(child,)))
            sampler.fill(rng, rows[:, j * BLOCK:(j + 1) * BLOCK])
        return evaluate(plan, rows.T)

    def valid(b: int) -> Array:
        y, ok = trials_of(b)
        return y if ok.all() else y[ok]

    def first_pass(b: int) -> Array:
        y, ok = trials_of(b)
        good = y[ok]
        ends = (np.concatenate([good.min(axis=0), good.max(axis=0)]) if len(good) else
                np.array([np.inf, np.inf, -np.inf, -np.inf]))
        return np.concatenate([Moments.of(good).partial(), [float((~ok).sum())], ends])

    size = per_block * BLOCK                                # trials per streamed block

    def told(blocks: int, _total: int | None) -> None:     # blocks done over the passes
        if progress is not None:
            passes, rest = divmod(blocks, n_blocks)
            progress(passes * trials + min(rest * size, trials), 3 * trials)

    def later(blocks: int, _total: int | None) -> None:    # the quantiles' two passes
        told(n_blocks + blocks, None)

    parts = run_blocks(first_pass, n_blocks, 1 + 2 + 4 + 1 + 4, workers=workers, dask=dask,
                       progress=told)
    moments = Moments(0, np.zeros(2), np.zeros((2, 2)))
    for p in parts:                                          # in block order: the same bits
        moments = moments.merge(Moments.from_partial(p[:7], 2))
    invalid = int(parts[:, 7].sum())
    if moments.n < 2:
        raise InvalidInputError("the draws put the posture out of reach in every trial: no "
                                "Monte Carlo result", name="budget")
    lo, hi = parts[:, 8:10].min(axis=0), parts[:, 10:12].max(axis=0)
    ends = exact_quantiles(valid, n_blocks, [(1.0 - COVERAGE) / 2.0, (1.0 + COVERAGE) / 2.0],
                           workers=workers, dask=dask, extremes=(lo, hi),
                           progress=later)
    cov = moments.covariance
    std = np.sqrt(np.diag(cov))
    delta = max(numerical_tolerance(float(s), ndig) for s in std)
    return MonteCarloResult(trials=trials, invalid=invalid, adaptive=False, ndig=ndig,
                            tolerance=float(delta), mean=moments.mean, std=std, covariance=cov,
                            interval=ends, seed=seed, converged=True,
                            axes=mech.output_names, frame=frame)
