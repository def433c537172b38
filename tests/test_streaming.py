"""Streaming in blocks (issue 14, item 5): reducers against the whole sample in memory, the
streamed Monte Carlo against the in-memory one, and Dask against the in-process run."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import kinverify as kv
from kinverify.errors import InvalidInputError
from kinverify.reach_map import reach_map
from kinverify.streaming import Moments, exact_quantiles, fold_blocks, run_blocks
from kinverify.uncertainty import device_budget, monte_carlo
from kinverify.uncertainty.streamed import monte_carlo_streamed

dask = pytest.importorskip("dask")

PROBABILITIES = [0.0, (1 - 0.9545) / 2, 0.5, (1 + 0.9545) / 2, 1.0]


def _blocks(rng: np.random.Generator, sizes: list[int], d: int, ties: bool) -> list[np.ndarray]:
    blocks = [rng.standard_normal((n, d)) * [1.0, 1e3][: d] for n in sizes]
    if ties:   # few distinct values: many equal order statistics, whole bins of one value
        blocks = [np.round(b) for b in blocks]
    return blocks


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), sizes=st.lists(st.integers(0, 3000), min_size=1,
                                                      max_size=6),
       d=st.integers(1, 2), ties=st.booleans(), known=st.booleans())
def test_exact_quantiles_are_numpys_on_the_whole_sample(seed, sizes, d, ties, known):
    blocks = _blocks(np.random.default_rng(seed), sizes, d, ties)
    whole = np.concatenate(blocks)
    if len(whole) == 0:
        with pytest.raises(InvalidInputError, match="no values"):
            exact_quantiles(lambda b: blocks[b], len(blocks), PROBABILITIES)
        return
    extremes = (whole.min(axis=0), whole.max(axis=0)) if known else None
    got = exact_quantiles(lambda b: blocks[b], len(blocks), PROBABILITIES, extremes=extremes)
    expected = np.quantile(whole, PROBABILITIES, axis=0).T
    np.testing.assert_array_equal(got, expected)   # the same order statistics, the same bits


def test_moments_merge_as_the_whole_sample():
    rng = np.random.default_rng(2)
    blocks = [rng.normal(5.0, 2.0, (n, 3)) for n in (1, 0, 700, 3, 2500)]
    merged = Moments(0, np.zeros(3), np.zeros((3, 3)))
    for b in blocks:
        merged = merged.merge(Moments.from_partial(Moments.of(b).partial(), 3))
    whole = np.concatenate(blocks)
    assert merged.n == len(whole)
    np.testing.assert_allclose(merged.mean, whole.mean(axis=0), rtol=1e-13)
    np.testing.assert_allclose(merged.covariance, np.cov(whole.T), rtol=1e-11)


def test_fold_and_run_blocks_in_process_and_on_dask():
    def block(b: int) -> np.ndarray:
        return np.array([b, 2.0 * b, -b, b % 3], dtype=np.float64)

    local = fold_blocks(block, 10, 4, 2, workers=2)
    np.testing.assert_array_equal(local, [45.0, 90.0, 0.0, 2.0])
    with dask.config.set(scheduler="threads"):
        np.testing.assert_array_equal(fold_blocks(block, 10, 4, 2, dask=True), local)
        np.testing.assert_array_equal(run_blocks(block, 10, 4, dask=True),
                                      run_blocks(block, 10, 4, workers=2))


@pytest.fixture(scope="module")
def cutter():
    mech = kv.load_mechanism(None)
    return mech, device_budget(mech), mech.checked_inverse(np.array([24.987, 25.354]), "home")


def test_streamed_monte_carlo_is_the_in_memory_one(cutter):
    mech, budget, q = cutter
    memory = monte_carlo(mech, budget, q, seed=3, trials=200_000)
    streamed = monte_carlo_streamed(mech, budget, q, seed=3, trials=200_000, block_trials=50_000)
    # the same trials: the interval's ends are the same order statistics, bit for bit
    np.testing.assert_array_equal(streamed.interval, memory.interval)
    np.testing.assert_allclose(streamed.mean, memory.mean, rtol=1e-13)
    np.testing.assert_allclose(streamed.covariance, memory.covariance, rtol=1e-10)
    assert (streamed.trials, streamed.invalid) == (memory.trials, memory.invalid)
    other = monte_carlo_streamed(mech, budget, q, seed=3, trials=200_000, block_trials=30_000,
                                 workers=1)
    np.testing.assert_array_equal(other.interval, streamed.interval)   # blocks change nothing


@pytest.mark.parametrize("scheduler", ["synchronous", "threads"])
def test_streamed_monte_carlo_on_dask_gives_the_in_process_bits(cutter, scheduler):
    mech, budget, q = cutter
    local = monte_carlo_streamed(mech, budget, q, seed=9, trials=120_000, block_trials=40_000)
    with dask.config.set(scheduler=scheduler):
        remote = monte_carlo_streamed(mech, budget, q, seed=9, trials=120_000,
                                      block_trials=40_000, dask=True)
    for field in ("mean", "std", "covariance", "interval"):
        np.testing.assert_array_equal(getattr(remote, field), getattr(local, field))
    assert remote.invalid == local.invalid


def test_streamed_monte_carlo_refuses_what_it_cannot_stream(cutter):
    mech, budget, q = cutter
    with pytest.raises(InvalidInputError, match="trials must be a multiple of 10,000"):
        monte_carlo_streamed(mech, budget, q, trials=15_000)
    with pytest.raises(InvalidInputError, match="seed must be a whole number"):
        monte_carlo_streamed(mech, budget, q, trials=10_000, seed=-1)


@pytest.mark.parametrize("device", [None, "examples/five_bar.toml"])
def test_reach_map_on_dask_and_its_area(device, request):
    mech = kv.load_mechanism(request.config.rootpath / device if device else None)
    local = reach_map(mech, samples=600_000, bins=60, block=100_000, seed=4)
    with dask.config.set(scheduler="threads"):
        remote = reach_map(mech, samples=600_000, bins=60, block=100_000, seed=4, dask=True)
    for field in ("drawn", "reached", "condition_min", "condition_max"):
        np.testing.assert_array_equal(getattr(remote, field), getattr(local, field))
    assert local.drawn.sum() == 600_000 and np.all(local.reached <= local.drawn)
    area, u = local.area
    assert abs(area - mech.workspace().area) < 4 * u + 0.01 * area   # the polygon's own error
    inside = local.reached > 0
    assert np.all(local.condition_min[inside] <= local.condition_max[inside])
    assert np.isnan(local.condition_min[~inside]).all()


@pytest.mark.parametrize(("call", "message"), [
    (lambda: run_blocks(lambda b: np.zeros(2), 0, 2), "n_blocks must be a whole number"),
    (lambda: run_blocks(lambda b: np.zeros(2), 2.5, 2), "n_blocks must be a whole number"),
    (lambda: run_blocks(lambda b: np.zeros(3), 2, 2), r"block 0 gave a partial of shape \(3,\)"),
    (lambda: run_blocks(lambda b: np.zeros(2), 2, 2, workers=0), "workers must be"),
    (lambda: run_blocks(lambda b: np.zeros(2), 2, 2, dask="yes"), "dask must be True or"),
    (lambda: fold_blocks(lambda b: np.zeros(2), 2, 2, 3), "sums must be a whole number"),
    (lambda: exact_quantiles(lambda b: np.zeros((3, 1)), 1, [1.5]), r"lie in \[0, 1\]"),
    (lambda: exact_quantiles(lambda b: np.zeros((3, 1)), 1, [float("nan")]), r"lie in \[0, 1\]"),
    (lambda: exact_quantiles(lambda b: np.zeros((3, 1)), 1, ["a"]), "must be numbers"),
    (lambda: exact_quantiles(lambda b: np.array([[np.nan]]), 1, [0.5]), "NaN or infinite"),
    (lambda: exact_quantiles(lambda b: np.zeros(3), 1, [0.5]), r"of shape \(m, d\)"),
])
def test_streaming_refuses_what_it_cannot_fold(call, message):
    with pytest.raises(InvalidInputError, match=message):
        call()


def test_an_interrupted_run_stops_at_the_blocks_in_flight():
    """Ctrl-C (here: an error in block 3) cancels the blocks not yet started."""
    started = []

    def block(b: int) -> np.ndarray:
        started.append(b)
        if b == 3:
            raise KeyboardInterrupt
        return np.zeros(1)

    with pytest.raises(KeyboardInterrupt):
        run_blocks(block, 10_000, 1, workers=2)
    assert len(started) < 20   # at most two blocks per thread were in flight


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"box": ((0, 0), (5e-324, 5e-324))}, "at least 0.001 mm wide"),
    ({"box": ((0, 0), (float("inf"), 1))}, "must be finite"),
    ({"box": "abc"}, r"box must be \(\(lo_1, lo_2\)"),
    ({"workers": None}, "workers must be"),
    ({"seed": 2**63}, "seed must be a whole number"),
])
def test_reach_map_refuses_bad_arguments(kwargs, message):
    with pytest.raises(InvalidInputError, match=message):
        reach_map(kv.load_mechanism(None), samples=1000, bins=4, **kwargs)


def test_streamed_monte_carlo_refuses_a_bad_posture(cutter):
    mech, budget, _ = cutter
    for q in ((np.nan, 5413.0), (10**400, 1.0), [[1.0, 2.0], [3.0, 4.0]]):
        with pytest.raises(InvalidInputError):
            monte_carlo_streamed(mech, budget, q, trials=10_000)
