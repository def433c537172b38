"""Least-squares regression of a response on predictors, as Minitab's Regression reports it.

- Per term: coefficient, standard error, t, p, its confidence interval (at ``confidence``:
  the interval excludes 0 exactly when p < 1 - confidence) and, per predictor, the variance
  inflation factor VIF = 1 / (1 - R_j^2) (statsmodels).
- The regression equation in the predictors' own (uncoded) units.
- The analysis of variance: the regression's overall F test, each predictor's adjusted SS
  (t^2 MSE, one degree of freedom), the error and, for replicated data, its split into lack of
  fit and pure error (:func:`.anova.lack_of_fit`), and the total.
- The fit: S (the residual standard deviation), R-sq, R-sq(adj) and R-sq(pred), the last from
  the PRESS statistic (leave-one-out residuals e_i / (1 - h_ii)).
- Unusual observations as Minitab flags them: a standardized residual e_i / (S sqrt(1 - h_ii))
  beyond 2 in magnitude ("R"), a leverage h_ii above 3p/n (or 0.99; "X").

Fitted with statsmodels OLS.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray
from statsmodels.regression.linear_model import OLS
from statsmodels.tools.tools import add_constant

from ..._display import Table, Tabular, result_repr
from ...errors import InvalidInputError
from .anova import AnovaRow, anova_row, lack_of_fit

__all__ = ["Regression", "Term", "Unusual", "independent", "regress"]

#: Minitab's limits for an unusual observation: |standardized residual| and leverage factor.
LARGE_RESIDUAL = 2.0
LEVERAGE_FACTOR = 3.0


@dataclasses.dataclass(frozen=True)
class Term:
    """One term of a regression: coefficient, standard error, t, p, the coefficient's
    confidence interval and (a predictor's, not the constant's) VIF."""

    coef: float
    se: float
    t: float
    p: float
    ci: tuple[float, float] = (float("nan"), float("nan"))
    vif: float | None = None


@dataclasses.dataclass(frozen=True)
class Unusual:
    """An observation Minitab would list as unusual: ``flags`` "R" (large standardized
    residual), "X" (high leverage) or both; ``index`` into the regression's data."""

    index: int
    response: float
    fit: float
    residual: float
    standardized: float
    leverage: float
    flags: str


@dataclasses.dataclass(frozen=True)
class Regression(Tabular):
    """An ordinary least-squares fit (in a notebook: its coefficients' table, as Minitab's
    and statsmodels' summaries; ``to_frame()`` indexed by term).

    Attributes
    ----------
    terms : dict
        ``{"const": Term, name: Term, ...}`` in the order of the model.
    s : float
        Residual standard deviation sqrt(SSE / (n - p)), units of the response.
    r_squared, r_squared_adj, r_squared_pred : float
        As fractions (Minitab prints them in %).
    fitted, residuals, leverage, standardized : ndarray, shape (n,)
        ``standardized``: the residuals over S sqrt(1 - h_ii).
    f, f_p : float
        The regression's overall F test.
    df_resid : int
    confidence : float
        Of the coefficients' intervals.
    anova : dict of str -> AnovaRow
        ``regression``, one row per predictor, ``error``, ``lack_of_fit`` and ``pure_error``
        (replicated data with lack-of-fit degrees of freedom only), ``total``.
    unusual : tuple of Unusual
        In the order of the data.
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
    confidence: float = 0.95
    anova: dict[str, AnovaRow] = dataclasses.field(default_factory=dict)
    standardized: NDArray[np.float64] = dataclasses.field(
        default_factory=lambda: np.zeros(0))
    unusual: tuple[Unusual, ...] = ()

    #: results.json lists at most this many unusual observations (the largest |standardized
    #: residual| first); the count is always complete.
    UNUSUAL_SHOWN = 100

    @property
    def predictors(self) -> tuple[str, ...]:
        """The predictors' names, in the order of the model (the constant excluded)."""
        return tuple(k for k in self.terms if k != "const")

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

    def __repr__(self) -> str:
        return result_repr("Regression", [
            f"{self.equation('y')}",
            f"S = {self.s:.4g}, R-sq {self.r_squared:.1%}, R-sq(adj) {self.r_squared_adj:.1%}, "
            f"R-sq(pred) {self.r_squared_pred:.1%}; {len(self.residuals)} observations"])

    def _table(self) -> Table:
        terms = list(self.terms.values())
        return Table(
            f"Regression: coefficients (confidence intervals at {self.confidence:.0%})",
            {"term": list(self.terms), "coef": [t.coef for t in terms],
             "se": [t.se for t in terms], "t": [t.t for t in terms],
             "p": [t.p for t in terms], "ci_low": [t.ci[0] for t in terms],
             "ci_high": [t.ci[1] for t in terms], "vif": [t.vif for t in terms]},
            [("equation", self.equation("y")), ("S", f"{self.s:.6g}"),
             ("R-sq", f"{self.r_squared:.1%}"), ("R-sq(adj)", f"{self.r_squared_adj:.1%}"),
             ("R-sq(pred)", f"{self.r_squared_pred:.1%}"),
             ("F", f"{self.f:.4g} on {len(self.predictors)} and {self.df_resid} degrees of "
                   f"freedom, p = {self.f_p:.3g}"),
             ("unusual observations", str(len(self.unusual)))], index="term")

    def as_dict(self) -> dict:
        """The fit as a JSON-ready dict (at most :attr:`UNUSUAL_SHOWN` unusual observations,
        the largest standardized residuals first, with their total count)."""
        shown = sorted(self.unusual, key=lambda u: -abs(u.standardized))[:self.UNUSUAL_SHOWN]
        return {
            "equation": self.equation("error"),
            "terms": {k: dataclasses.asdict(v) | {"ci": list(v.ci)}
                      for k, v in self.terms.items()},
            "confidence": self.confidence,
            "s": self.s, "r_squared": self.r_squared, "r_squared_adj": self.r_squared_adj,
            "r_squared_pred": self.r_squared_pred, "f": self.f, "f_p": self.f_p,
            "df_resid": self.df_resid,
            "anova": {k: dataclasses.asdict(v) for k, v in self.anova.items()},
            "unusual": {"count": len(self.unusual),
                        "large_residual": sum("R" in u.flags for u in self.unusual),
                        "high_leverage": sum("X" in u.flags for u in self.unusual),
                        "observations": [dataclasses.asdict(u) for u in
                                         sorted(shown, key=lambda u: u.index)]},
        }


def independent(columns: NDArray[np.float64]) -> bool:
    """Whether the (n, k) columns, each varying, are linearly independent once centred (none
    a linear function of the others over the data), scaled to their ranges."""
    centred = (columns - columns.mean(axis=0)) / np.ptp(columns, axis=0)
    tol = 1e-9 * np.sqrt(len(columns))
    return bool(np.linalg.matrix_rank(centred, tol=tol) == columns.shape[1])


def regress(y: ArrayLike, predictors: dict[str, ArrayLike], *,
            confidence: float = 0.95) -> Regression:
    """Fit ``y = const + sum(b_k * x_k)`` by ordinary least squares.

    Parameters
    ----------
    y : array_like, shape (n,)
    predictors : dict of name -> array_like, shape (n,)
    confidence : float
        Of the coefficients' confidence intervals, in (0, 1).

    Raises
    ------
    InvalidInputError
        Too few observations for the terms, non-finite data, a predictor that does not vary,
        or predictors that are linear functions of one another (collinear).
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
    if np.ptp(yv) <= 1e-12 * max(1.0, float(np.abs(yv).max())):
        raise InvalidInputError(f"the response does not vary (all {yv[0]:.6g}): there is no "
                                "variation to explain", name="y")
    if not 0.0 < confidence < 1.0:
        raise InvalidInputError(f"confidence must lie in (0, 1), got {confidence}",
                                name="confidence")
    settings = np.column_stack(cols)
    if not independent(settings):
        raise InvalidInputError(f"the predictors {', '.join(names)} are collinear over the "
                                "data (a linear function of one another): regress on fewer",
                                name="predictors")
    X = add_constant(settings, has_constant="add")
    fit = OLS(yv, X).fit()
    if float(fit.mse_resid) <= 1e-24 * float(np.mean((yv - yv.mean()) ** 2)):
        raise InvalidInputError("the plane fits every observation exactly (no residual "
                                "variance): its t and F tests are undefined", name="y")
    h = np.asarray(fit.get_influence().hat_matrix_diag, dtype=np.float64)
    resid = np.asarray(fit.resid, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        press = float(np.sum((resid / (1.0 - h)) ** 2))
        s_fit = float(np.sqrt(fit.mse_resid))
        std = resid / (s_fit * np.sqrt(np.clip(1.0 - h, 0.0, None)))
    std = np.where(np.isfinite(std), std, 0.0)
    sst = float(np.sum((yv - yv.mean()) ** 2))
    ci = np.asarray(fit.conf_int(alpha=1.0 - confidence), dtype=np.float64)
    vif = _vif(X)
    terms = {k: Term(float(fit.params[i]), float(fit.bse[i]), float(fit.tvalues[i]),
                     float(fit.pvalues[i]), (float(ci[i, 0]), float(ci[i, 1])),
                     None if i == 0 else vif[i - 1])
             for i, k in enumerate(["const", *names])}
    mse, df_e, sse = float(fit.mse_resid), int(fit.df_resid), float(fit.ssr)
    anova = {"regression": anova_row(sst - sse, p - 1, mse, df_e)}
    for k in names:
        anova[k] = anova_row(terms[k].t ** 2 * mse, 1, mse, df_e)
    anova["error"] = AnovaRow(df_e, sse, mse, None, None)
    anova |= lack_of_fit(yv, settings, sse, df_e)
    anova["total"] = AnovaRow(n - 1, sst, sst / (n - 1), None, None)
    fitted = np.asarray(fit.fittedvalues, dtype=np.float64)
    high = min(LEVERAGE_FACTOR * p / n, 0.99)
    flagged = np.flatnonzero((np.abs(std) > LARGE_RESIDUAL) | (h > high))
    unusual = tuple(Unusual(int(i), float(yv[i]), float(fitted[i]), float(resid[i]),
                            float(std[i]), float(h[i]),
                            ("R" if abs(std[i]) > LARGE_RESIDUAL else "")
                            + ("X" if h[i] > high else "")) for i in flagged)
    return Regression(
        terms=terms, s=s_fit, r_squared=float(fit.rsquared),
        r_squared_adj=float(fit.rsquared_adj),
        r_squared_pred=1.0 - press / sst,
        fitted=fitted, residuals=resid, leverage=h,
        f=float(fit.fvalue), f_p=float(fit.f_pvalue), df_resid=df_e, confidence=confidence,
        anova=anova, standardized=std, unusual=unusual)


def _vif(X: NDArray[np.float64]) -> list[float]:
    """Each predictor's variance inflation factor (columns 1.. of a design with a constant)."""
    from statsmodels.stats.outliers_influence import variance_inflation_factor

    if X.shape[1] == 2:
        return [1.0]
    return [float(variance_inflation_factor(X, j)) for j in range(1, X.shape[1])]
