"""Minitab's statistical graphs: the residual plots of the regression (its four-in-one but the
normal probability plot, drawn once, on its own), and the Pareto chart and normal plot of the
factorial's standardized effects.

Scatter plots of large campaigns are rasterised inside their vector frame (SVG stays small;
the PNG is unchanged).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

from ...verification.stats.factorial import Factorial
from ...verification.stats.regression import Regression

__all__ = ["effects_normal_figure", "effects_pareto_figure", "residual_plots_figure"]

#: Above this many points a scatter is drawn as an image inside the vector figure.
RASTER_ABOVE = 2000
_EFFECTS = ("A", "B", "AB")


def residual_plots_figure(r: Regression, order: np.ndarray) -> Figure:
    """Minitab's four-in-one residual plots but the normal probability plot, which the report
    draws once, on its own with its confidence band (:func:`.verification.
    normal_probability_figure`): versus fits, histogram, versus observation order (``order``:
    each residual's run order, (n,))."""
    res = r.residuals
    raster = res.size > RASTER_ABOVE
    fig = Figure(figsize=(9, 6.5), layout="constrained")
    axes = fig.subplot_mosaic([["fits", "histogram"], ["order", "order"]])
    ax_f, ax_h, ax_o = axes["fits"], axes["histogram"], axes["order"]
    n = res.size
    ax_f.plot(r.fitted, res, ".", ms=3 if raster else 6, rasterized=raster)
    ax_f.axhline(0.0, color="k", lw=0.8)
    ax_f.set(title="Versus fits", xlabel="fitted error (mm)", ylabel="residual (mm)")
    ax_h.hist(res, bins=int(np.clip(np.sqrt(n), 5, 60)), color="tab:blue", ec="white")
    ax_h.set(title="Histogram", xlabel="residual (mm)", ylabel="frequency")
    by_order = np.argsort(order, kind="stable")
    if raster:
        ax_o.plot(np.asarray(order)[by_order], res[by_order], ".", ms=1.5, rasterized=True)
    else:
        ax_o.plot(np.asarray(order)[by_order], res[by_order], "o-", ms=4, lw=0.8)
    ax_o.axhline(0.0, color="k", lw=0.8)
    ax_o.set(title="Versus order", xlabel="observation order", ylabel="residual (mm)")
    for ax in (ax_f, ax_h, ax_o):
        ax.grid(alpha=0.3)
    fig.suptitle(f"Residual plots for the error (S = {r.s:.4f} mm)")
    return fig


def _standardized(f: Factorial) -> tuple[list[str], np.ndarray]:
    names = [k for k in _EFFECTS if k in f.coefficients]
    return names, np.array([f.coefficients[k].t for k in names])


def _critical_t(f: Factorial, alpha: float) -> float:
    return float(stats.t.ppf(1.0 - alpha / 2.0, f.rows["error"].df))


def effects_pareto_figure(f: Factorial, alpha: float, labels: dict[str, str]) -> Figure:
    """Pareto chart of the standardized effects |t|, largest first, with the reference line
    t(1 - alpha/2, error df) that a significant effect crosses."""
    names, t = _standardized(f)
    order = np.argsort(-np.abs(t), kind="stable")
    crit = _critical_t(f, alpha)
    fig = Figure(figsize=(6.5, 0.6 * len(names) + 1.8), layout="constrained")
    ax = fig.subplots()
    y = np.arange(len(names))[::-1]
    colors = ["tab:red" if abs(t[i]) > crit else "tab:blue" for i in order]
    ax.barh(y, np.abs(t[order]), color=colors)
    ax.set_yticks(y, [labels.get(names[i], names[i]) for i in order])
    ax.axvline(crit, color="k", ls="--", lw=1)
    ax.annotate(f"{crit:.3f}", (crit, y.max() + 0.45), ha="left", fontsize=8)
    ax.set_xlabel("standardized effect |t|")
    ax.set_title(f"Pareto chart of the standardized effects (alpha = {alpha:g})")
    ax.grid(axis="x", alpha=0.3)
    return fig


def effects_normal_figure(f: Factorial, alpha: float, labels: dict[str, str]) -> Figure:
    """Normal plot of the standardized effects: effects that are noise fall on the line
    through 0; significant ones (|t| beyond t(1 - alpha/2, error df)) are marked and named."""
    names, t = _standardized(f)
    crit = _critical_t(f, alpha)
    k = len(t)
    order = np.argsort(t, kind="stable")
    ranks = (np.arange(1, k + 1) - 0.3) / (k + 0.4)
    q = stats.norm.ppf(ranks)
    fig = Figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.subplots()
    span = max(float(np.abs(t).max()), 2.0) * 1.1
    ax.plot([-span, span], [-span, span], color="tab:gray", lw=1,
            label="effects of zero: t ~ N(0, 1)")
    ax.set_ylim(-2.2, 2.2)
    for rank, i in enumerate(order):
        sig = abs(t[i]) > crit
        ax.plot(t[i], q[rank], "s" if sig else "o", color="tab:red" if sig else "tab:blue")
        ax.annotate(labels.get(names[i], names[i]), (t[i], q[rank]), textcoords="offset points",
                    xytext=(6, -3), fontsize=8)
    ticks = np.array([5, 20, 50, 80, 95])
    ax.set_xlim(-span, span)
    ax.set_yticks(stats.norm.ppf(ticks / 100.0), [f"{p:g}" for p in ticks])
    ax.set_xlabel("standardized effect t")
    ax.set_ylabel("percent")
    ax.set_title(f"Normal plot of the standardized effects (red: significant at {alpha:g})")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    return fig
