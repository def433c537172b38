"""Normality of residuals: Anderson-Darling test and the normal probability plot's data.

The statistic A^2 is the unadjusted one Minitab prints; its p-value comes from the
small-sample adjusted A*^2 = A^2 (1 + 0.75/n + 2.25/n^2) (D'Agostino and Stephens), as
statsmodels' ``normal_ad`` computes it. Plot positions are Minitab's median ranks
(i - 0.3)/(n + 0.4).

The plot's confidence band (:meth:`Normality.percentile_band`) is the one Minitab's probability
plot draws: around the fitted normal's percentile x_p = mean + z_p s, the normal-approximation
interval x_p +/- z_(1+c)/2 s sqrt(1/n + z_p^2 / (2 (n - 1))), the variance of the sample mean
and of the sample standard deviation (independent for normal data) carried to x_p. It is
pointwise: at each percentile it holds the true one with probability c (about: the
approximation is for s), not the whole line at once.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats
from statsmodels.stats.diagnostic import normal_ad

from ..._sampling import evenly_spaced
from ...errors import InvalidInputError

__all__ = ["Normality", "anderson_darling"]


@dataclasses.dataclass(frozen=True)
class Normality:
    """Anderson-Darling result and normal-probability-plot data.

    Attributes
    ----------
    a2 : float
        The Anderson-Darling statistic (unadjusted).
    p : float
        Its p-value for "the data are normal" (mean and variance estimated).
    n : int
    mean, sd : float
        The fitted normal (the plot's straight line).
    sorted_values : ndarray
        The data in increasing order.
    percent : ndarray
        Median-rank plot positions, percent.
    theoretical : ndarray
        Standard normal quantiles of those positions.
    """

    a2: float
    p: float
    n: int
    mean: float
    sd: float
    sorted_values: NDArray[np.float64]
    percent: NDArray[np.float64]
    theoretical: NDArray[np.float64]

    def plotted(self, most: int = 2000) -> NDArray[np.intp]:
        """Indices of the order statistics a plot draws: all of them up to ``most``, else
        ``most`` evenly spaced ranks (both ends kept): the plot's shape, not its ink."""
        return evenly_spaced(self.n, most)

    def percentile_band(self, z: ArrayLike, confidence: float = 0.95
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The pointwise confidence interval of the fitted normal's percentiles.

        Parameters
        ----------
        z : array_like, shape (k,)
            Standard normal quantiles of the percentiles (``theoretical`` for the plotted
            points).
        confidence : float
            In (0, 1).

        Returns
        -------
        lower, upper : ndarray, shape (k,)
            The interval of mean + z s, in the data's unit.
        """
        if not 0.0 < confidence < 1.0:
            raise InvalidInputError(f"confidence must lie in (0, 1), got {confidence!r}",
                                    name="confidence")
        q = np.asarray(z, dtype=np.float64)
        se = self.sd * np.sqrt(1.0 / self.n + q**2 / (2.0 * (self.n - 1)))
        half = float(stats.norm.ppf(0.5 + confidence / 2.0)) * se
        centre = self.mean + self.sd * q
        return centre - half, centre + half

    def as_dict(self) -> dict:
        """A^2, p and the plot data as a JSON-ready dict (at most 2000 plotted ranks:
        ``plot.sampled`` says when they are a subset)."""
        k = self.plotted()
        return {"a2": self.a2, "p": self.p, "n": self.n, "mean": self.mean, "sd": self.sd,
                "plot": {"value": self.sorted_values[k].tolist(),
                         "percent": self.percent[k].tolist(), "sampled": len(k) < self.n}}


def anderson_darling(values: ArrayLike) -> Normality:
    """Anderson-Darling normality test of a sample (n >= 8, as the p-value formula needs)."""
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size < 8:
        raise InvalidInputError(f"the Anderson-Darling p-value needs at least 8 values, got "
                                f"{x.size}", name="values")
    a2, p = normal_ad(x)
    n = x.size
    ranks = ((np.arange(1, n + 1) - 0.3) / (n + 0.4)).astype(np.float64)
    return Normality(float(a2), float(p), n, float(x.mean()), float(x.std(ddof=1)),
                     np.sort(x).astype(np.float64),
                     100.0 * ranks, np.asarray(stats.norm.ppf(ranks), dtype=np.float64))
