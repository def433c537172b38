"""The statistics against the paper's tables, textbook examples and independent formulas."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from kinverify.campaign.files import load_gauge_study, load_measurements
from kinverify.campaign.records import MeasurementSet
from kinverify.errors import InvalidInputError, NotFactorialError
from kinverify.examples import COORDINATES_FILE, GAUGE_FILE, example_path
from kinverify.verification.stats.descriptive import describe
from kinverify.verification.stats.factorial import analyze_factorial, design_from_data
from kinverify.verification.stats.gauge import gauge_study
from kinverify.verification.stats.iso9283 import iso9283
from kinverify.verification.stats.normality import anderson_darling
from kinverify.verification.stats.regression import regress
from kinverify.verification.stats.tolerance import tolerance_factor, upper_tolerance_bound

# The paper's Table 2, column by column: P1_P2, P1_P3, P2_P3.
TABLE2 = {
    "mean": (-0.840, -0.334, -0.656), "standard_error": (0.059, 0.079, 0.079),
    "median": (-0.872, -0.357, -0.629), "standard_deviation": (0.131, 0.176, 0.177),
    "sample_variance": (0.017, 0.031, 0.031), "kurtosis": (-2.457, 0.617, -1.405),
    "range": (0.301, 0.425, 0.428), "minimum": (-0.992, -0.486, -0.847),
    "maximum": (-0.692, -0.061, -0.419), "sum": (-4.199, -1.669, -3.281),
    "count": (5, 5, 5), "confidence_level": (0.270, 0.363, 0.364),
}


@pytest.fixture(scope="module")
def paper():
    m = load_measurements(example_path(COORDINATES_FILE))
    return m, np.linalg.norm(m.measured - m.nominal, axis=1)


def test_table2_from_table1():
    study = load_gauge_study(example_path(GAUGE_FILE))
    result = gauge_study(study, confidence=0.99)
    rng = np.random.default_rng(0)
    for j, d in enumerate(result.distances):
        got = d.stats.as_dict()
        for key, expected in TABLE2.items():
            if key != "kurtosis":
                assert got[key] == pytest.approx(expected[j], abs=0.005), (d.name, key)
        # kurtosis of 5 values moves by ~0.03 when the inputs move within their rounding
        # (+-0.0005 mm): the paper's value must lie inside what that rounding allows
        dev = study.deviations[:, j]
        k = [stats.kurtosis(dev + rng.uniform(-5e-4, 5e-4, 5) + rng.uniform(-5e-4, 5e-4),
                            bias=False) for _ in range(4000)]
        assert min(k) <= TABLE2["kurtosis"][j] <= max(k)
        assert got["kurtosis"] == pytest.approx(TABLE2["kurtosis"][j], abs=0.01)


def test_gauge_verdict_is_the_bias_interval():
    result = gauge_study(load_gauge_study(example_path(GAUGE_FILE)))
    p12, p13, _ = result.distances
    assert p12.bias_low == pytest.approx(-0.8398 - 0.26874, abs=1e-4) and p12.significant
    assert not p13.significant  # its 99 % interval [-0.696, +0.029] holds zero
    assert "no significant bias" in p13.verdict() and "up to 1.109 mm" in p12.verdict()


def test_descriptive_against_excel_definitions():
    x = np.array([1.0, 2.0, 2.0, 3.0, 7.0, 4.0])
    d = describe(x, confidence=0.95)
    n, m, s = 6, x.mean(), x.std(ddof=1)
    excel_kurt = (n * (n + 1) / ((n - 1) * (n - 2) * (n - 3)) * np.sum(((x - m) / s) ** 4)
                  - 3 * (n - 1) ** 2 / ((n - 2) * (n - 3)))
    excel_skew = n / ((n - 1) * (n - 2)) * np.sum(((x - m) / s) ** 3)
    assert d.kurtosis == pytest.approx(excel_kurt, rel=1e-12)
    assert d.skewness == pytest.approx(excel_skew, rel=1e-12)
    assert d.mode == 2.0 and d.median == 2.5
    assert d.confidence_level == pytest.approx(2.5705818 * s / np.sqrt(6), rel=1e-6)


def test_table4_and_descriptive_line(paper):
    m, e = paper
    r = regress(e, {"x": m.nominal[:, 0], "z": m.nominal[:, 2]})
    t = r.terms
    assert (round(t["const"].coef, 3), round(t["const"].se, 4), round(t["const"].t, 2)) == \
        (1.184, 0.0341, 34.75)
    assert (round(t["x"].coef, 4), round(t["x"].se, 5), round(t["x"].t, 2)) == \
        (-0.0165, 0.00122, -13.55)
    assert (round(t["z"].coef, 5), round(t["z"].se, 6), round(t["z"].t, 2)) == \
        (-0.00712, 0.000999, -7.13)
    assert round(r.s, 6) == 0.160285 and round(r.r_squared, 3) == 0.917
    assert all(t[k].p < 0.0005 for k in t)  # Minitab's 0.000
    assert (round(e.mean(), 2), round(e.min(), 3), round(e.max(), 3), round(np.ptp(e), 3)) == \
        (1.34, 0.432, 2.315, 1.882)


def test_r_squared_pred_by_leave_one_out(paper):
    m, e = paper
    r = regress(e, {"x": m.nominal[:, 0], "z": m.nominal[:, 2]})
    X = np.column_stack([np.ones(len(e)), m.nominal[:, 0], m.nominal[:, 2]])
    press = 0.0
    for i in range(len(e)):
        keep = np.arange(len(e)) != i
        beta = np.linalg.lstsq(X[keep], e[keep], rcond=None)[0]
        press += (e[i] - X[i] @ beta) ** 2
    assert r.r_squared_pred == pytest.approx(1 - press / np.sum((e - e.mean()) ** 2), rel=1e-10)


def _campaign(cells: dict[tuple[int, int], list[float]], center: list[float] = ()):
    pts, roles, nom, y = [], [], [], []
    for (a, b), values in cells.items():
        for v in values:
            pts.append(f"{a},{b}")
            roles.append("corner")
            nom.append((a, 0.0, b))
            y.append(v)
    for v in center:
        pts.append("c")
        roles.append("center")
        nom.append((0.0, 0.0, 0.0))
        y.append(v)
    return MeasurementSet.from_arrays(pts, roles, np.array(nom), np.array(nom)), np.array(y)


def test_factorial_montgomery_example_6_1():
    """Montgomery, Design and Analysis of Experiments, Example 6.1 (2^2, n = 3): SS_A = 208.33,
    SS_B = 75.00, SS_AB = 8.33, SS_E = 31.34, SS_T = 323.00; F = 53.15, 19.13, 2.13."""
    m, y = _campaign({(-1, -1): [28, 25, 27], (1, -1): [36, 32, 32], (-1, 1): [18, 19, 23],
                      (1, 1): [31, 30, 29]})
    f = analyze_factorial(y, design_from_data(m))
    rows = f.rows
    assert rows["A"].ss == pytest.approx(208.333, abs=1e-3)
    assert rows["B"].ss == pytest.approx(75.0, abs=1e-9)
    assert rows["AB"].ss == pytest.approx(8.333, abs=1e-3)
    assert rows["error"].ss == pytest.approx(31.333, abs=1e-3) and rows["error"].df == 8
    assert rows["total"].ss == pytest.approx(323.0, abs=1e-9) and rows["total"].df == 11
    assert (rows["A"].f, rows["B"].f, rows["AB"].f) == pytest.approx((53.19, 19.15, 2.13),
                                                                     abs=0.05)
    assert rows["model"].ss == pytest.approx(291.667, abs=1e-3)
    assert f.coefficients["A"].effect == pytest.approx(8.333, abs=1e-3)  # effect A = 8.33
    assert "curvature" not in rows


def test_factorial_with_centre_points_montgomery_example():
    """Montgomery's 2^2 with five centre points (the yield example of Section 6.8): corners
    39.3, 40.9, 40.0, 41.5; centre 40.3, 40.5, 40.7, 40.2, 40.6. SS_A = 2.4025,
    SS_B = 0.4225, SS_AB = 0.0025, SS_curvature = 0.0027, SS_E (pure error) = 0.1720, 4 df."""
    m, y = _campaign({(-1, -1): [39.3], (1, -1): [40.9], (-1, 1): [40.0], (1, 1): [41.5]},
                     [40.3, 40.5, 40.7, 40.2, 40.6])
    f = analyze_factorial(y, design_from_data(m))
    assert f.rows["A"].ss == pytest.approx(2.4025, abs=1e-9)
    assert f.rows["B"].ss == pytest.approx(0.4225, abs=1e-9)
    assert f.rows["AB"].ss == pytest.approx(0.0025, abs=1e-9)
    assert f.rows["curvature"].ss == pytest.approx(0.0027, abs=1e-4)
    assert f.rows["error"].ss == pytest.approx(0.1720, abs=1e-9) and f.rows["error"].df == 4
    assert f.rows["curvature"].p > 0.5  # no curvature in that process
    # a reduced model leaves lack-of-fit degrees of freedom, split from pure error
    r = analyze_factorial(y, design_from_data(m), terms=("A", "B"))
    assert r.rows["lack_of_fit"].ss == pytest.approx(0.0025, abs=1e-9)
    assert r.rows["pure_error"].ss == pytest.approx(0.1720, abs=1e-9)


def test_paper_factorial_design_comes_from_the_data(paper):
    m, e = paper
    d = design_from_data(m)
    coded = {m.point[i]: (d.a[k], d.b[k]) for k, i in enumerate(d.index)}
    assert coded == {"6": (1, 1), "7": (1, -1), "8": (-1, -1), "9": (-1, 1), "10": (0, 0)}
    assert d.level_spread == pytest.approx((2.427, 1.391), abs=1e-9)
    f = analyze_factorial(e, d)
    assert f.rows["error"].df == 20 and f.rows["total"].df == 24
    # orthogonal design: the factorial SS add up to the model SS
    parts = sum(f.rows[k].ss for k in ("A", "B", "AB", "curvature"))
    assert parts == pytest.approx(f.rows["model"].ss, rel=1e-10)
    assert f.rows["curvature"].p < 0.01 and f.rows["AB"].p > 0.5


def test_not_a_factorial_design():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-30, 30, (12, 3))
    m = MeasurementSet.from_arrays(range(12), ["other"] * 12, pts, pts)
    with pytest.raises(NotFactorialError, match="needs 4 corner points, the data have 0"):
        design_from_data(m)
    m2 = MeasurementSet.from_arrays(range(4), ["corner"] * 4,
                                    [[0, 0, 0], [1, 0, 0], [2, 0, 5], [3, 0, 5]],
                                    np.zeros((4, 3)))
    with pytest.raises(NotFactorialError, match="do not cover the four combinations"):
        design_from_data(m2)


def test_anderson_darling_against_scipy_and_the_formula(paper):
    m, e = paper
    r = regress(e, {"x": m.nominal[:, 0], "z": m.nominal[:, 2]})
    nm = anderson_darling(r.residuals)
    z = np.sort((r.residuals - r.residuals.mean()) / r.residuals.std(ddof=1))
    i = np.arange(1, 26)
    a2 = -25 - np.mean((2 * i - 1) * (stats.norm.logcdf(z) + stats.norm.logsf(z[::-1])))
    assert nm.a2 == pytest.approx(a2, rel=1e-9)
    a = nm.a2 * (1 + 0.75 / 25 + 2.25 / 625)  # D'Agostino & Stephens, 0.34 < A* < 0.6 branch
    assert 0.34 < a < 0.6
    assert nm.p == pytest.approx(np.exp(0.9177 - 4.279 * a - 1.38 * a * a), rel=1e-9)
    assert nm.percent[0] == pytest.approx(100 * 0.7 / 25.4)


def test_iso9283_by_hand():
    c = np.array([10.0, 0.0, 5.0])
    x = c + np.array([[0.1, 0, 0], [0.3, 0, 0], [0.2, 0.1, 0], [0.2, -0.1, 0]])
    m = MeasurementSet.from_arrays(["p"] * 4, ["other"] * 4, np.tile(c, (4, 1)), x)
    s = iso9283(m)["p"]
    assert s.ap_xyz == pytest.approx((0.2, 0.0, 0.0)) and s.ap == pytest.approx(0.2)
    # every l_i = 0.1 exactly: RP = 0.1 + 3 * 0
    assert s.rp == pytest.approx(0.1, abs=1e-12) and s.l_sd == pytest.approx(0.0, abs=1e-12)
    assert not s.iso_cycles


def test_tolerance_factor_against_tables():
    # NIST/SEMATECH one-sided normal tolerance factors, p = 0.99, gamma = 0.95
    assert tolerance_factor(25, 0.99, 0.95) == pytest.approx(3.158, abs=5e-4)
    assert tolerance_factor(10, 0.99, 0.95) == pytest.approx(3.981, abs=5e-4)
    assert tolerance_factor(20, 0.90, 0.95) == pytest.approx(1.926, abs=5e-4)


def test_tolerance_bound_covers_what_it_says():
    """Simulated: the bound covers 99 % of a normal population in >= 95 % of samples."""
    rng = np.random.default_rng(5)
    z99 = stats.norm.ppf(0.99)
    hits = [upper_tolerance_bound(rng.normal(0, 1, 25)).bound >= z99 for _ in range(4000)]
    assert 0.94 < np.mean(hits) < 0.96


def _regression_data(seed: int, reps: int = 3):
    rng = np.random.default_rng(seed)
    x = np.repeat(rng.uniform(-30, 30, 7), reps)
    z = np.repeat(rng.uniform(-40, 40, 7), reps)
    y = 1.0 + 0.02 * x - 0.01 * z + 0.002 * x * z + 0.05 * rng.standard_normal(x.size)
    return x, z, y


def test_regression_minitab_extras_rederived():
    """Confidence intervals, VIF, the ANOVA, lack of fit and the unusual observations, each
    recomputed from the normal equations without statsmodels."""
    from scipy import stats as st

    from kinverify.verification.stats.regression import regress

    x, z, y = _regression_data(3)
    r = regress(y, {"x": x, "z": z}, confidence=0.9)
    X = np.column_stack([np.ones_like(x), x, z])
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ beta
    n, p = X.shape
    mse = resid @ resid / (n - p)
    cov = mse * np.linalg.inv(X.T @ X)
    tq = st.t.ppf(0.95, n - p)
    for i, k in enumerate(["const", "x", "z"]):
        lo, hi = r.terms[k].ci
        assert (lo, hi) == pytest.approx((beta[i] - tq * np.sqrt(cov[i, i]),
                                          beta[i] + tq * np.sqrt(cov[i, i])), rel=1e-9)
        assert (lo > 0 or hi < 0) == (r.terms[k].p < 0.1)   # excludes 0 iff significant
    r2_xz = 1 - np.sum((x - np.polyval(np.polyfit(z, x, 1), z)) ** 2) / np.sum((x - x.mean())**2)
    assert r.terms["x"].vif == pytest.approx(1 / (1 - r2_xz), rel=1e-9)
    assert r.terms["z"].vif == pytest.approx(r.terms["x"].vif, rel=1e-9)   # two predictors
    a = r.anova
    assert a["regression"].ss + a["error"].ss == pytest.approx(a["total"].ss, rel=1e-12)
    assert a["regression"].f == pytest.approx(r.f, rel=1e-9)
    # pure error: the scatter of the 3 replicates of each of the 7 settings
    cells = y.reshape(7, 3)
    ss_pe = float(np.sum((cells - cells.mean(axis=1, keepdims=True)) ** 2))
    assert a["pure_error"].ss == pytest.approx(ss_pe, rel=1e-9) and a["pure_error"].df == 14
    assert a["lack_of_fit"].df == 7 - 3
    f_lof = ((a["error"].ss - ss_pe) / 4) / (ss_pe / 14)
    assert a["lack_of_fit"].f == pytest.approx(f_lof, rel=1e-9)
    assert a["lack_of_fit"].p == pytest.approx(st.f.sf(f_lof, 4, 14), rel=1e-9)
    assert a["lack_of_fit"].p < 0.01     # the x*z term the plane lacks
    h = np.einsum("ij,jk,ik->i", X, np.linalg.inv(X.T @ X), X)
    std = resid / np.sqrt(mse * (1 - h))
    flagged = {i for i in range(n) if abs(std[i]) > 2 or h[i] > 3 * p / n}
    assert {u.index for u in r.unusual} == flagged
    assert r.equation("error").startswith(f"error = {beta[0]:.4g} ")


def test_regression_without_replicates_has_no_lack_of_fit_and_flags_leverage():
    from kinverify.verification.stats.regression import regress

    x = np.array([0.0, 1, 2, 3, 4, 5, 6, 7, 8, 40])     # one far point: high leverage
    y = 2 * x + np.array([0.1, -0.1, 0.05, 0, -0.05, 0.1, -0.1, 0.02, 0.3, 0])
    r = regress(y, {"x": x})
    assert "lack_of_fit" not in r.anova and r.terms["x"].vif == 1.0
    far = [u for u in r.unusual if u.index == 9]
    assert far and "X" in far[0].flags


@pytest.mark.parametrize("case", ["collinear", "constant response"])
def test_regression_refuses_what_it_cannot_fit(case):
    from kinverify.verification.stats.regression import regress

    x = np.arange(10.0)
    preds = {"x": x, "z": 2 * x + 1} if case == "collinear" else {"x": x}
    y = np.ones(10) if case == "constant response" else x ** 2
    with pytest.raises(InvalidInputError, match="collinear" if case == "collinear"
                       else "does not vary"):
        regress(y, preds)


def test_the_effects_figures_draw_the_factorial_t_values():
    """The Pareto chart's bars are |t| of A, B, AB, its line t(1 - alpha/2, error df); the
    normal plot marks as significant exactly the effects beyond that line."""
    from kinverify.report.figures import effects_normal_figure, effects_pareto_figure

    m = load_measurements(example_path(COORDINATES_FILE))
    from kinverify.verification.analysis import analyze

    f = analyze(m).factorial
    assert f is not None
    fig = effects_pareto_figure(f, 0.01, {})
    ax = fig.axes[0]
    widths = sorted(b.get_width() for b in ax.patches)
    assert widths == pytest.approx(sorted(abs(f.coefficients[k].t) for k in ("A", "B", "AB")))
    crit = stats.t.ppf(0.995, f.rows["error"].df)
    assert [ln.get_xdata()[0] for ln in ax.lines] == pytest.approx([crit])
    red = [b for b in ax.patches if b.get_facecolor()[:3] == pytest.approx((0.839, 0.153, 0.157),
                                                                          abs=1e-3)]
    assert len(red) == sum(abs(f.coefficients[k].t) > crit for k in ("A", "B", "AB")) == 2
    nfig = effects_normal_figure(f, 0.01, {})
    squares = [ln for ln in nfig.axes[0].lines if ln.get_marker() == "s"]
    assert sorted(float(ln.get_xdata()[0]) for ln in squares) == pytest.approx(
        sorted(f.coefficients[k].t for k in ("A", "B")))


def test_the_normal_plot_band_by_hand():
    """The band about the fitted normal's percentile mean + z s: +/- z(0.975) s sqrt(1/n +
    z^2 / (2 (n - 1))), by hand for ten values; a confidence outside (0, 1) is refused."""
    x = np.array([1.0, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 8.0])
    nm = anderson_darling(x)
    mean, s = x.mean(), x.std(ddof=1)
    lo, hi = nm.percentile_band([0.0, 1.5])
    half = 1.959963985 * s * np.sqrt([1 / 10, 1 / 10 + 2.25 / 18])
    assert lo == pytest.approx(mean + s * np.array([0.0, 1.5]) - half, rel=1e-9)
    assert hi == pytest.approx(mean + s * np.array([0.0, 1.5]) + half, rel=1e-9)
    narrow = nm.percentile_band([1.5], 0.5)
    assert narrow[1][0] - narrow[0][0] == pytest.approx(2 * 0.6744897502 * half[1] / 1.959963985)
    with pytest.raises(InvalidInputError, match="confidence must lie in"):
        nm.percentile_band([0.0], 1.0)


@pytest.mark.parametrize(("n", "low", "high"), [(25, 0.915, 0.95), (400, 0.94, 0.96)])
def test_the_normal_plot_band_covers_about_what_it_says(n, low, high):
    """Simulated normal samples: at each percentile (the median, 95 %, 99 %, 1 %) the 95 %
    band holds the population's percentile in about 95 % of samples (the normal approximation
    for s: 93 % at n = 25, 95 % for large n)."""
    import dataclasses

    rng = np.random.default_rng(n)
    nm = anderson_darling(rng.normal(0.0, 1.0, n))
    z = np.array([0.0, 1.645, 2.326, -2.326])
    hits = np.zeros(z.size)
    for _ in range(4000):
        x = rng.normal(5.0, 2.0, n)
        lo, hi = dataclasses.replace(nm, mean=x.mean(), sd=x.std(ddof=1)).percentile_band(z)
        hits += (lo <= 5.0 + 2.0 * z) & (5.0 + 2.0 * z <= hi)
    assert np.all((low < hits / 4000) & (hits / 4000 < high)), hits / 4000


def test_the_report_draws_the_normal_probability_plot_once(paper):
    """The probability plot draws the band about its fitted line; the residual plots no longer
    hold a second normal probability plot."""
    from kinverify.report.figures import normal_probability_figure, residual_plots_figure

    m, e = paper
    r = regress(e, {"x": m.nominal[:, 0], "z": m.nominal[:, 2]})
    nm = anderson_darling(r.residuals)
    ax = normal_probability_figure(nm).axes[0]
    band = [ln for ln in ax.lines if ln.get_label().startswith("95 % confidence band")]
    assert len(band) == 1
    lo = band[0].get_xdata()
    z = band[0].get_ydata()
    assert lo == pytest.approx(nm.percentile_band(z)[0])
    hi = next(ln for ln in ax.lines if ln.get_label().startswith("_") and
              len(ln.get_xdata()) == len(z))
    assert hi.get_xdata() == pytest.approx(nm.percentile_band(z)[1])
    titles = [a.get_title() for a in residual_plots_figure(r, m.order).axes]
    assert titles == ["Versus fits", "Histogram", "Versus order"]
