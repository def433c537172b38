"""Least-squares regression of a response on predictors, as Minitab's Regression reports it.

Per term: coefficient, standard error, t and p; for the fit: S (the residual standard
deviation), R-sq, R-sq(adj) and R-sq(pred), the last from the PRESS statistic
(leave-one-out residuals e_i / (1 - h_ii)). Fitted with statsmodels OLS.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import statsmodels.api as sm
from numpy.typing import ArrayLike, NDArray

from ...errors import InvalidInputError

__all__ = ["Regression", "Term", "regress"]


@dataclasses.dataclass(frozen=True)
class Term:
    """One term of a regression: coefficient, standard error, t and p."""

    coef: float
    se: float
    t: float
    p: float


@dataclasses.dataclass(frozen=True)
class Regression:
    """An ordinary least-squares fit.

    Attributes
    ----------
    terms : dict
        ``{"const": Term, name: Term, ...}`` in the order of the model.
    s : float
        Residual standard deviation sqrt(SSE / (n - p)), units of the response.
    r_squared, r_squared_adj, r_squared_pred : float
        As fractions (Minitab prints them in %).
    fitted, residuals, leverage : ndarray, shape (n,)
    f, f_p : float
        The regression's overall F test.
    df_resid : int
    """

    terms: dict[str, Term]
    s: float
    r_squared: float
    r_squared_adj: float
    r_squared_pred: float
    fitted: NDArray[np.float64]
    residuals: NDArray[np.float64]
    leverage: NDArray[np.float64]
    f: float
    f_p: float
    df_resid: int

    def equation(self, response: str = "y", digits: int = 4) -> str:
        """The fitted equation in words, e.g. "error = 1.184 - 0.01647 x - 0.007122 z"."""
        parts = [f"{self.terms['const'].coef:.{digits}g}"]
        for name, t in self.terms.items():
            if name != "const":
                parts.append(f"{'-' if t.coef < 0 else '+'} {abs(t.coef):.{digits}g} {name}")
        return f"{response} = " + " ".join(parts)

    def predict(self, **predictors: ArrayLike) -> NDArray[np.float64]:
        """The fitted response at given predictor values (names as in ``terms``)."""
        out = np.asarray(self.terms["const"].coef, dtype=np.float64)
        for name, t in self.terms.items():
            if name != "const":
                out = out + t.coef * np.asarray(predictors[name], dtype=np.float64)
        return np.asarray(out, dtype=np.float64)

    def as_dict(self) -> dict:
        """The fit as a JSON-ready dict."""
        return {
            "terms": {k: dataclasses.asdict(v) for k, v in self.terms.items()},
            "s": self.s, "r_squared": self.r_squared, "r_squared_adj": self.r_squared_adj,
            "r_squared_pred": self.r_squared_pred, "f": self.f, "f_p": self.f_p,
            "df_resid": self.df_resid,
        }


def regress(y: ArrayLike, predictors: dict[str, ArrayLike]) -> Regression:
    """Fit ``y = const + sum(b_k * x_k)`` by ordinary least squares.

    Parameters
    ----------
    y : array_like, shape (n,)
    predictors : dict of name -> array_like, shape (n,)

    Raises
    ------
    InvalidInputError
        Too few observations for the terms, non-finite data, or a predictor that does not vary.
    """
    yv = np.asarray(y, dtype=np.float64).ravel()
    names = list(predictors)
    cols = [np.asarray(predictors[k], dtype=np.float64).ravel() for k in names]
    n, p = yv.size, len(names) + 1
    if not names:
        raise InvalidInputError("no nominal coordinate varies over the campaign (one point): "
                                "there is nothing to regress the error on", name="predictors")
    if n <= p:
        raise InvalidInputError(f"regression on {len(names)} predictor(s) needs more than {p} "
                                f"observations, got {n}", name="y")
    if not np.isfinite(yv).all() or not all(np.isfinite(c).all() for c in cols):
        raise InvalidInputError("regression data must be finite", name="y")
    for k, c in zip(names, cols, strict=True):
        if np.ptp(c) == 0:
            raise InvalidInputError(f"predictor {k} does not vary (all {c[0]:g})", name=k)
    X = sm.add_constant(np.column_stack(cols), has_constant="add")
    fit = sm.OLS(yv, X).fit()
    h = fit.get_influence().hat_matrix_diag
    press = float(np.sum((fit.resid / (1.0 - h)) ** 2))
    sst = float(np.sum((yv - yv.mean()) ** 2))
    terms = {k: Term(float(fit.params[i]), float(fit.bse[i]), float(fit.tvalues[i]),
                     float(fit.pvalues[i])) for i, k in enumerate(["const", *names])}
    return Regression(
        terms=terms, s=float(np.sqrt(fit.mse_resid)), r_squared=float(fit.rsquared),
        r_squared_adj=float(fit.rsquared_adj), r_squared_pred=1.0 - press / sst,
        fitted=np.asarray(fit.fittedvalues), residuals=np.asarray(fit.resid), leverage=h,
        f=float(fit.fvalue), f_p=float(fit.f_pvalue), df_resid=int(fit.df_resid))
