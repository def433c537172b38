"""Two-level factorial analysis with centre points, as Minitab's "Analyze Factorial Design".

The design comes from the data, not from constants: observations with role ``corner`` are
the factorial points and ``center`` the centre points; each factor's coded level (-1 or +1)
is the side of the corners' mid-range the corner lies on. The four corners must cover the
four combinations of a 2^2 design; where the corners' actual levels differ within a side
(the paper's do, by a few mm) the design records it (:attr:`FactorialDesign.level_spread`).

Model: coded terms A, B, AB and, with centre points, the centre-point indicator (Minitab's
"Ct Pt"), whose adjusted sum of squares is the curvature test. Adjusted (Type III) sums of
squares from statsmodels OLS F tests; groups (Linear, 2-Way Interactions, Model) by joint F
tests. The error splits into Lack-of-fit and Pure error (replicates at identical design
points) when the model leaves lack-of-fit degrees of freedom.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray
from statsmodels.regression.linear_model import OLS
from statsmodels.tools.tools import add_constant

from ..._display import Table, Tabular, result_repr
from ..._listing import named
from ...campaign.records import MeasurementSet
from ...errors import NotFactorialError
from ...formatting import p_clause
from .anova import AnovaRow, anova_row, lack_of_fit

__all__ = ["AnovaRow", "Factorial", "FactorialDesign", "NotFactorialError", "analyze_factorial",
           "design_from_data"]


@dataclasses.dataclass(frozen=True)
class FactorialDesign:
    """Coded levels of every observation used by the factorial analysis.

    Attributes
    ----------
    factors : tuple of str
        Names of the two factors (the nominal axes that vary, e.g. ``("x", "z")``).
    index : ndarray of int
        Indices of the observations in the design (corners and centres; ``other`` excluded).
    a, b : ndarray, shape (m,)
        Coded levels (-1, 0, +1) of the used observations.
    center : ndarray of bool, shape (m,)
    low, high : tuple of float
        Mean actual level of each factor on the low and high sides, units of the data.
    level_spread : tuple of float
        Largest difference between the actual levels of corners on the same side, per factor.
    """

    factors: tuple[str, str]
    index: NDArray[np.intp]
    a: NDArray[np.float64]
    b: NDArray[np.float64]
    center: NDArray[np.bool_]
    low: tuple[float, float]
    high: tuple[float, float]
    level_spread: tuple[float, float]


def design_from_data(m: MeasurementSet, factors: tuple[str, str] = ("x", "z")) -> FactorialDesign:
    """Derive the 2^2 design with centre points from a campaign's roles and nominal coordinates.

    Raises
    ------
    NotFactorialError
        Not four distinct corner points, corners that do not cover (-, -), (-, +), (+, -),
        (+, +), or no replicate at any corner.
    """
    axis = {"x": 0, "y": 1, "z": 2}
    cols = [axis[f] for f in factors]
    roles = np.asarray(m.role)
    g = m.grouping
    corners = [p for p, k in zip(g.names, g.order[g.bounds[:-1]].tolist(), strict=True)
               if m.role[k] == "corner"]           # each point's role: its first observation's
    if len(corners) != 4:
        raise NotFactorialError(f"a 2^2 design needs 4 corner points, the data have "
                                  f"{len(corners)} ({named(corners) or 'none'})",
                                  path=m.source, column="role")
    nominal = {p: m.nominal[m.indices(p)[0]] for p in corners}
    coded: dict[str, tuple[int, int]] = {}
    mid = [0.5 * (min(nominal[p][c] for p in corners) + max(nominal[p][c] for p in corners))
           for c in cols]
    for p in corners:
        sides = [1 if nominal[p][c] > mid[k] else -1 for k, c in enumerate(cols)]
        coded[p] = (sides[0], sides[1])
    if len(set(coded.values())) != 4:
        listing = ", ".join(f"{p}: {coded[p]}" for p in corners)
        raise NotFactorialError(f"the corners do not cover the four combinations of a 2^2 "
                                  f"design in {factors} (coded {listing})", path=m.source,
                                  column="role")
    use = np.flatnonzero((roles == "corner") | (roles == "center"))
    a = np.zeros(len(use))
    b = np.zeros(len(use))
    for i, obs in enumerate(use):
        if m.role[obs] == "corner":
            a[i], b[i] = coded[m.point[obs]]
    low, high, spread = [], [], []
    for k, c in enumerate(cols):
        lo = [nominal[p][c] for p in corners if coded[p][k] < 0]
        hi = [nominal[p][c] for p in corners if coded[p][k] > 0]
        low.append(float(np.mean(lo)))
        high.append(float(np.mean(hi)))
        spread.append(float(max(np.ptp(lo), np.ptp(hi))))
    return FactorialDesign(factors, use, a, b, roles[use] == "center", (low[0], low[1]),
                           (high[0], high[1]), (spread[0], spread[1]))


@dataclasses.dataclass(frozen=True)
class CodedCoefficient:
    effect: float | None
    coef: float
    se: float
    t: float
    p: float


@dataclasses.dataclass(frozen=True)
class Factorial(Tabular):
    """The factorial analysis: coded coefficients, ANOVA, fit summary (in a notebook: the
    ANOVA table, ``to_frame()`` indexed by its rows' keys).

    ``rows`` keys: ``model``, ``linear``, ``A``, ``B``, ``interaction``, ``AB``, ``curvature``
    (with centre points), ``error``, ``lack_of_fit`` and ``pure_error`` (when they have degrees
    of freedom), ``total``. ``coefficients`` keys: ``const``, ``A``, ``B``, ``AB``, ``ct_pt``.
    """

    design: FactorialDesign
    coefficients: dict[str, CodedCoefficient]
    rows: dict[str, AnovaRow]
    s: float
    r_squared: float
    r_squared_adj: float
    residuals: NDArray[np.float64]
    fitted: NDArray[np.float64]
    cell_means: dict[tuple[int, int], float]
    center_mean: float | None

    def __repr__(self) -> str:
        fa, fb = self.design.factors
        tested = [f"{k} {p_clause(r.p)}" for k, r in self.rows.items()
                  if k in ("A", "B", "AB", "curvature") and r.p is not None]
        return result_repr("Factorial", [
            f"2^2 in A = {fa}, B = {fb}, {int(self.design.center.sum())} centre observations; "
            f"S = {self.s:.4g}, R-sq {self.r_squared:.1%}", "; ".join(tested)])

    def _table(self) -> Table:
        rows = list(self.rows.values())
        fa, fb = self.design.factors
        return Table(
            "Factorial ANOVA (adjusted sums of squares)",
            {"source": list(self.rows), "df": [r.df for r in rows], "ss": [r.ss for r in rows],
             "ms": [r.ms for r in rows], "f": [r.f for r in rows], "p": [r.p for r in rows]},
            [("factors", f"A = {fa}, B = {fb}"), ("S", f"{self.s:.6g}"),
             ("R-sq", f"{self.r_squared:.1%}"), ("R-sq(adj)", f"{self.r_squared_adj:.1%}"),
             ("centre mean", "-" if self.center_mean is None else f"{self.center_mean:.6g}")],
            index="source")

    def as_dict(self) -> dict:
        """The analysis as a JSON-ready dict."""
        return {
            "factors": {"A": self.design.factors[0], "B": self.design.factors[1]},
            "levels": {"low": list(self.design.low), "high": list(self.design.high),
                       "spread": list(self.design.level_spread)},
            "coefficients": {k: dataclasses.asdict(v) for k, v in self.coefficients.items()},
            "rows": {k: dataclasses.asdict(v) for k, v in self.rows.items()},
            "s": self.s, "r_squared": self.r_squared, "r_squared_adj": self.r_squared_adj,
            "cell_means": {f"{a:+d},{b:+d}": v for (a, b), v in self.cell_means.items()},
            "center_mean": self.center_mean,
        }


def analyze_factorial(y: NDArray[np.float64], design: FactorialDesign, *,
                      terms: tuple[str, ...] = ("A", "B", "AB")) -> Factorial:
    """Analyze a response over a 2^2 design with centre points.

    Parameters
    ----------
    y : ndarray, shape (n_observations,)
        Response of every observation of the campaign (indexed by ``design.index``).
    design : FactorialDesign
    terms : tuple of str
        Factorial terms in the model, a subset of ("A", "B", "AB"); the centre-point term
        is added whenever there are centre points.

    Raises
    ------
    InvalidInputError
        No residual degrees of freedom left for the error.
    """
    from ...errors import InvalidInputError

    yv = np.asarray(y, dtype=np.float64)[design.index]
    columns: dict[str, NDArray[np.float64]] = {"A": design.a, "B": design.b,
                                               "AB": design.a * design.b}
    names: list[str] = [t for t in ("A", "B", "AB") if t in terms]
    has_center = bool(design.center.any())
    if has_center:
        names.append("ct_pt")
        columns["ct_pt"] = design.center.astype(float)
    X = add_constant(np.column_stack([columns[k] for k in names]), has_constant="add")
    n = yv.size
    if n <= X.shape[1]:
        raise InvalidInputError(f"the factorial model has {X.shape[1]} terms and only {n} "
                                "observations: no degrees of freedom for the error", name="y")
    if np.ptp(yv) <= 1e-12 * max(1.0, float(np.abs(yv).max())):
        raise InvalidInputError(f"the response is the same in every run ({yv[0]:.6g}): there "
                                "is no variation for the factorial to explain", name="y")
    fit = OLS(yv, X).fit()
    mse, df_e = float(fit.mse_resid), int(fit.df_resid)
    if mse <= 1e-24 * float(np.mean((yv - yv.mean()) ** 2)):
        raise InvalidInputError("the model fits every run exactly (no error variance, e.g. "
                                "identical replicates): its F tests are undefined", name="y")
    pos = {k: i + 1 for i, k in enumerate(names)}

    def group(keys: list[str]) -> AnovaRow | None:
        keys = [k for k in keys if k in pos]
        if not keys:
            return None
        r = np.zeros((len(keys), X.shape[1]))
        for i, k in enumerate(keys):
            r[i, pos[k]] = 1.0
        ft = fit.f_test(r)
        ss = float(np.squeeze(ft.fvalue)) * len(keys) * mse
        return anova_row(ss, len(keys), mse, df_e)

    rows: dict[str, AnovaRow] = {}
    sst = float(np.sum((yv - yv.mean()) ** 2))
    sse = float(fit.ssr)
    rows["model"] = anova_row(sst - sse, X.shape[1] - 1, mse, df_e)
    for label, keys in (("linear", ["A", "B"]), ("A", ["A"]), ("B", ["B"]),
                        ("interaction", ["AB"]), ("AB", ["AB"]), ("curvature", ["ct_pt"])):
        row = group(keys)
        if row is not None:
            rows[label] = row
    rows["error"] = AnovaRow(df_e, sse, mse, None, None)
    # pure error: replicates at identical design points (cells of (a, b, centre))
    settings = np.column_stack([design.a, design.b, design.center]).astype(np.float64)
    rows |= lack_of_fit(yv, settings, sse, df_e)
    cells: dict[tuple[float, float, bool], list[float]] = {}
    for a, b, c, v in zip(design.a, design.b, design.center, yv, strict=True):
        cells.setdefault((a, b, bool(c)), []).append(float(v))
    rows["total"] = AnovaRow(n - 1, sst, sst / (n - 1), None, None)

    coefs = {}
    for i, k in enumerate(["const", *names]):
        effect = 2.0 * float(fit.params[i]) if k in ("A", "B", "AB") else None
        coefs[k] = CodedCoefficient(effect, float(fit.params[i]), float(fit.bse[i]),
                                    float(fit.tvalues[i]), float(fit.pvalues[i]))
    means = {(int(a), int(b)): float(np.mean(v)) for (a, b, c), v in cells.items() if not c}
    centre = next((float(np.mean(v)) for (_, _, c), v in cells.items() if c), None)
    return Factorial(design, coefs, rows, float(np.sqrt(mse)), float(fit.rsquared),
                     float(fit.rsquared_adj), np.asarray(fit.resid), np.asarray(fit.fittedvalues),
                     means, centre)
