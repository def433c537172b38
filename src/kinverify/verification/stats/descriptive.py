"""Descriptive statistics as Excel's Analysis ToolPak prints them ("Descriptive Statistics").

Conventions (the ToolPak's): sample standard deviation and variance (n - 1), KURT's unbiased
excess kurtosis, SKEW's adjusted skewness, MODE the most frequent value (none when every value
is unique, where Excel prints #N/A), and "Confidence Level(c)" the half-width
``t(1 - (1 - c)/2, n - 1) * SE`` of the two-sided interval for the mean.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from ...errors import InvalidInputError

__all__ = ["Descriptive", "describe"]


@dataclasses.dataclass(frozen=True)
class Descriptive:
    """The ToolPak's descriptive set of one sample (units of the data)."""

    mean: float
    standard_error: float | None
    median: float
    mode: float | None
    standard_deviation: float | None
    sample_variance: float | None
    kurtosis: float | None
    skewness: float | None
    range: float
    minimum: float
    maximum: float
    sum: float
    count: int
    confidence_level: float | None
    confidence: float

    @property
    def mean_interval(self) -> tuple[float, float]:
        """Two-sided interval for the mean at ``confidence``: mean -+ confidence_level
        (unbounded from one value)."""
        half = math.inf if self.confidence_level is None else self.confidence_level
        return (self.mean - half, self.mean + half)

    def as_dict(self) -> dict[str, float | int | None]:
        """The ToolPak rows as a dict (without the confidence level used)."""
        d = dataclasses.asdict(self)
        d.pop("confidence")
        return d


def _shape(moment: Callable[[], Any]) -> float | None:
    """A shape statistic, or None (Excel's #DIV/0!) when the values are so alike that it is
    lost to rounding (scipy warns of catastrophic cancellation)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            value = float(moment())
        except RuntimeWarning:
            return None
    return value if math.isfinite(value) else None


def describe(values: ArrayLike, *, confidence: float = 0.99) -> Descriptive:
    """Excel ToolPak descriptive statistics of a sample.

    Parameters
    ----------
    values : array_like, shape (n,)
        The sample; n >= 1 (with one value, the spread's rows are None: Excel's #DIV/0!).
    confidence : float
        Level of the "Confidence Level" row, in (0, 1); 0.99 as in the paper.

    Raises
    ------
    InvalidInputError
        No value, a non-finite value, or a confidence outside (0, 1).
    """
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size < 1:
        raise InvalidInputError("descriptive statistics need at least 1 value, got none",
                                name="values")
    if not np.isfinite(x).all():
        raise InvalidInputError("values must be finite", name="values")
    if not 0.0 < confidence < 1.0:
        raise InvalidInputError(f"confidence must lie in (0, 1), got {confidence}",
                                name="confidence")
    n = x.size
    counts = Counter(x.tolist())
    top = max(counts.values())
    # Excel's MODE: the most frequent value, the first such in the data; #N/A when all unique
    mode = next(v for v in x.tolist() if counts[v] == top) if top > 1 else None
    if n < 2:
        return Descriptive(
            mean=float(x[0]), standard_error=None, median=float(x[0]), mode=None,
            standard_deviation=None, sample_variance=None, kurtosis=None, skewness=None,
            range=0.0, minimum=float(x[0]), maximum=float(x[0]), sum=float(x[0]), count=1,
            confidence_level=None, confidence=confidence)
    sd = float(np.std(x, ddof=1))
    se = sd / np.sqrt(n)
    kurt = _shape(lambda: stats.kurtosis(x, fisher=True, bias=False)) if n >= 4 and sd > 0 \
        else None
    skew = _shape(lambda: stats.skew(x, bias=False)) if n >= 3 and sd > 0 else None
    half = float(stats.t.ppf(1.0 - (1.0 - confidence) / 2.0, n - 1) * se)
    return Descriptive(
        mean=float(x.mean()), standard_error=float(se), median=float(np.median(x)), mode=mode,
        standard_deviation=sd, sample_variance=sd * sd, kurtosis=kurt, skewness=skew,
        range=float(x.max() - x.min()), minimum=float(x.min()), maximum=float(x.max()),
        sum=float(x.sum()), count=n, confidence_level=half, confidence=confidence)
