"""Analysis-of-variance rows, shared by the regression and the factorial analysis.

:func:`lack_of_fit` splits a model's residual sum of squares into pure error (the scatter of
replicates at identical predictor values) and lack of fit (the rest), as Minitab does for any
replicated data: F = MS(lack of fit) / MS(pure error), on (g - p, n - g) degrees of freedom
for n observations in g distinct predictor settings and a model of p terms.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray
from scipy import stats

__all__ = ["AnovaRow", "anova_row", "lack_of_fit"]


@dataclasses.dataclass(frozen=True)
class AnovaRow:
    """One ANOVA row: degrees of freedom, adjusted SS and MS, F and p (None where not tested)."""

    df: int
    ss: float
    ms: float
    f: float | None
    p: float | None


def anova_row(ss: float, df: int, mse: float | None, df_e: int) -> AnovaRow:
    """A row tested against an error mean square ``mse`` on ``df_e`` degrees of freedom (no
    test when there is no error to test against)."""
    ms = ss / df
    if mse is None or mse <= 0 or df_e <= 0:
        return AnovaRow(df, ss, ms, None, None)
    f = ms / mse
    return AnovaRow(df, ss, ms, f, float(stats.f.sf(f, df, df_e)))


def lack_of_fit(y: NDArray[np.float64], settings: NDArray[np.float64], sse: float,
                df_e: int) -> dict[str, AnovaRow]:
    """``{"lack_of_fit": ..., "pure_error": ...}`` when the data are replicated and the model
    leaves lack-of-fit degrees of freedom, else ``{}``.

    Parameters
    ----------
    y : (n,) array
        The response.
    settings : (n, k) array
        Each observation's predictor values; identical rows are replicates. Grouped once
        (``numpy.unique``), so the split is n log n in the observations.
    sse, df_e : float, int
        The model's residual sum of squares and degrees of freedom.
    """
    _, group, counts = np.unique(settings, axis=0, return_inverse=True, return_counts=True)
    group = group.ravel()
    means = np.bincount(group, weights=y) / counts
    ss_pe = float(np.sum((y - means[group]) ** 2))
    df_pe = int(y.size - counts.size)
    df_lof = df_e - df_pe
    if df_lof <= 0 or df_pe <= 0:
        return {}
    ms_pe = ss_pe / df_pe
    return {"lack_of_fit": anova_row(max(sse - ss_pe, 0.0), df_lof, ms_pe, df_pe),
            "pure_error": AnovaRow(df_pe, ss_pe, ms_pe, None, None)}
