"""Figures of a verification campaign: the paper's Figs. 12 and 13, and what it lacked.

Coordinates are those of the campaign's frame (the home frame for the paper's data), mm.
The workspace outline, when given, is (N, 2) [x, z] in that same frame.

A campaign of more points than :data:`kinverify._listing.EACH_POINT_UP_TO` is not drawn point
by point (one colour, arrow, box or label per point is a black square at 2,000): each
per-point figure draws an aggregate instead, a density over cells, an envelope over the points
ranked by their error, with the worst :data:`~kinverify._listing.WORST_NAMED` labelled, in a
number of artists that does not grow with the campaign (:func:`caption_of_many` words it).
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..._listing import each_point, worst
from ..._sampling import evenly_spaced
from ...campaign.records import AXES
from ...verification.analysis import Analysis
from ...verification.stats.factorial import Factorial
from ...verification.stats.normality import Normality
from ._aggregate import aggregated, cell_means, group_quantiles
from .statistics import RASTER_ABOVE
from .uncertainty import ELLIPSE_CELLS

__all__ = [
    "caption_of_many",
    "effects_figure",
    "error_map_figure",
    "error_order_figure",
    "error_vectors_figure",
    "measured_hull",
    "normal_probability_figure",
    "point_spread_figure",
]

_COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:gray", "tab:olive", "tab:cyan"]


def _point_colors(points: list[str]) -> dict[str, str]:
    return {p: _COLORS[i % len(_COLORS)] for i, p in enumerate(points)}


#: The colour of each ISO 14253-1 decision, as the report's tables colour it.
DECISION_COLORS = {"conforms": "#1a7f37", "not decided": "#bf8700",
                   "does not conform": "#cf222e"}


def error_order_figure(a: Analysis, *, tolerance: float | None = None,
                       U: NDArray[np.float64] | None = None,
                       decisions: tuple[str, ...] | None = None) -> Figure:
    """Position error against observation order (the paper's Fig. 12), coloured by point;
    with a ``tolerance`` (mm), its line, each error's expanded uncertainty ``U`` (mm, bars)
    and the observations coloured by their ``decisions`` instead."""
    if tolerance is not None and decisions is not None:
        return _judged_order_figure(a, tolerance, U, decisions)
    if not each_point(len(a.measurements.points)):
        return _order_of_many(a)
    m = a.measurements
    order = m.order
    idx = np.argsort(order)
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    many = len(m) > RASTER_ABOVE     # a large campaign: dots, drawn as an image in the SVG
    if not many:
        ax.plot(order[idx], a.error[idx], "-", color="0.7", lw=1, zorder=1)
    colors = _point_colors(m.points)
    for p in m.points:
        i = m.indices(p)
        ax.plot(order[i], a.error[i], "." if many else "o", ms=1.5 if many else 6,
                color=colors[p], label=f"point {p}", zorder=2, rasterized=many)
    _order_axes(ax, a)
    ax.legend(fontsize=8, ncol=3)
    return fig


def _order_axes(ax: Axes, a: Analysis) -> None:
    """The error-by-order axes' mean line, labels, title and grid."""
    ax.axhline(a.error.mean(), color="k", ls="--", lw=1,
               label=f"mean {a.error.mean():.3f} mm")
    ax.set_xlabel("observation order" + ("" if a.measurements.run_order is not None else
                                         " (file order: no run order recorded)"))
    ax.set_ylabel("position error |measured - nominal| (mm)")
    ax.set_title("Position error by observation order")
    ax.grid(alpha=0.3)


def _order_of_many(a: Analysis) -> Figure:
    """The errors by observation order in one colour (a colour and a legend entry per point
    are not read at many points), the worst observations ringed and named."""
    m = a.measurements
    order = m.order
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    many = len(m) > RASTER_ABOVE
    ax.plot(order, a.error, ".", ms=1.5 if many else 4, color="tab:blue", zorder=2,
            label=f"{len(m):,} observations of {len(m.points):,} points", rasterized=many)
    w = worst(a.error)
    ax.plot(order[w], a.error[w], "o", mfc="none", mec="tab:red", ms=7, zorder=3,
            label=f"the {w.size} largest errors (their points named)")
    for r, k in enumerate(w[np.argsort(order[w], kind="stable")]):   # neighbours alternate
        ax.annotate(m.point[k], (order[k], a.error[k]), textcoords="offset points",
                    xytext=(3, (5, -11, 14)[r % 3]), fontsize=7, color="tab:red")
    _order_axes(ax, a)
    ax.legend(fontsize=8, loc="lower right")
    ax.margins(y=0.12)
    return fig


def _judged_order_figure(a: Analysis, tolerance: float, U: NDArray[np.float64] | None,
                         decisions: tuple[str, ...]) -> Figure:
    m = a.measurements
    order = m.order
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    many = len(m) > RASTER_ABOVE
    idx = np.argsort(order)
    if not many:
        ax.plot(order[idx], a.error[idx], "-", color="0.8", lw=1, zorder=1)
    dec = np.asarray(decisions)
    for name, colour in DECISION_COLORS.items():
        k = np.flatnonzero(dec == name)
        if k.size == 0:
            continue
        if U is not None and not many:
            ax.errorbar(order[k], a.error[k], yerr=U[k], fmt="none", ecolor=colour, lw=1,
                        capsize=2, zorder=2)
        ax.plot(order[k], a.error[k], "." if many else "o", ms=1.5 if many else 6,
                color=colour, label=f"{name} ({k.size})", zorder=3, rasterized=many)
    ax.axhline(tolerance, color="#cf222e", ls="-", lw=1.5,
               label=f"tolerance {tolerance:g} mm")
    ax.axhline(a.error.mean(), color="k", ls="--", lw=1,
               label=f"mean {a.error.mean():.3f} mm")
    ax.set_ylim(bottom=0, top=max(float(a.error.max() + (0 if U is None else U.max())),
                                  tolerance) * 1.08)
    ax.set_xlabel("observation order" + ("" if m.run_order is not None else
                                         " (file order: no run order recorded)"))
    ax.set_ylabel("position error |measured - nominal| (mm)")
    ax.set_title("Position error by observation order, against the tolerance"
                 + ("" if U is not None else " (U unknown: not decided)"))
    ax.legend(fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    return fig


#: The confidence of the normal probability plot's band (Minitab's default).
BAND_CONFIDENCE = 0.95


def _percentile_band(ax: Axes, nm: Normality, z_lo: float, z_hi: float) -> None:
    """The fitted normal's pointwise confidence band (:meth:`Normality.percentile_band`), as
    Minitab's probability plot draws it: two curves about the line."""
    z = np.linspace(z_lo, z_hi, 121)
    lo, hi = nm.percentile_band(z, BAND_CONFIDENCE)
    label = f"{BAND_CONFIDENCE:.0%} confidence band (pointwise)".replace("%", " %")
    ax.plot(lo, z, "-", color="tab:red", lw=0.8, alpha=0.7, label=label)
    ax.plot(hi, z, "-", color="tab:red", lw=0.8, alpha=0.7)


def normal_probability_figure(nm: Normality) -> Figure:
    """Normal probability plot of residuals, with the fitted normal, its pointwise 95 %
    confidence band and the Anderson-Darling result (paper Fig. 13, Minitab's probability
    plot)."""
    fig = Figure(figsize=(6, 4.5), layout="constrained")
    ax = fig.subplots()
    k = nm.plotted()
    ax.plot(nm.sorted_values[k], nm.theoretical[k], "o", color="tab:blue",
            ms=6 if k.size == nm.n else 3,
            label="residuals" if k.size == nm.n else f"residuals ({k.size} of {nm.n} ranks)")
    z = np.array([nm.theoretical.min() - 0.3, nm.theoretical.max() + 0.3])
    ax.plot(nm.mean + nm.sd * z, z, "-", color="tab:red", label="fitted normal")
    _percentile_band(ax, nm, float(z[0]), float(z[1]))
    ticks = np.array([1, 5, 10, 20, 30, 50, 70, 80, 90, 95, 99])
    from scipy import stats

    ax.set_yticks(stats.norm.ppf(ticks / 100.0), [f"{t:g}" for t in ticks])
    ax.set_xlabel("residual (mm)")
    ax.set_ylabel("percent")
    ax.set_title("Normal probability plot of the regression residuals")
    ax.text(0.03, 0.97, f"Anderson-Darling\nA² = {nm.a2:.3f}\np = {nm.p:.3f}\nN = {nm.n}",
            transform=ax.transAxes, va="top", fontsize=9,
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _plane_axes(a: Analysis) -> tuple[int, int]:
    preds = [AXES.index(p) for p in a.predictors]
    return (preds[0], preds[1]) if len(preds) >= 2 else (0, 2)


def _outline(ax: Axes, outline: NDArray[np.float64] | None) -> None:
    if outline is not None:
        closed = np.vstack([outline, outline[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color="0.4", lw=1.2, label="workspace")


def error_vectors_figure(a: Analysis, outline: NDArray[np.float64] | None = None) -> Figure:
    """Error vectors nominal -> measured of every observation, in the plane, scaled (of
    many points: their mean over the cells of a grid, the worst points' own)."""
    if not each_point(len(a.measurements.points)):
        return _vectors_of_many(a, outline)
    m = a.measurements
    i, j = _plane_axes(a)
    d = m.errors
    span = np.ptp(m.nominal[:, [i, j]], axis=0).max() if len(m) > 1 else 1.0
    span = span if span > 0 else 1.0
    # the longest arrow a quarter of the points' span
    scale = _arrow_scale(float(np.hypot(d[:, i], d[:, j]).max()), 0.25 * span)
    fig = Figure(figsize=(7, 6), layout="constrained")
    ax = fig.subplots()
    _outline(ax, outline)
    colors = _point_colors(m.points)
    shown = max(1, RASTER_ABOVE // max(1, len(m.points)))   # arrows drawn per point, at most
    for p in m.points:
        every = m.indices(p)
        k = every[evenly_spaced(every.size, shown)]
        x0, z0 = m.nominal[k[0], i], m.nominal[k[0], j]
        ax.plot(x0, z0, "s", color=colors[p], ms=6)
        ax.quiver(m.nominal[k, i], m.nominal[k, j], d[k, i], d[k, j], angles="xy",
                  scale_units="xy", scale=1.0 / scale, color=colors[p], width=0.004,
                  alpha=1.0 if k.size == every.size else 0.3)
        out = d[k, 3 - i - j].mean()
        ax.annotate(f"{p}: Δ{AXES[3 - i - j]} {out:+.2f} mm", (x0, z0),
                    textcoords="offset points", xytext=(8, 8), fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel(f"nominal {AXES[i]} ({m.frame} frame, mm)")
    ax.set_ylabel(f"nominal {AXES[j]} ({m.frame} frame, mm)")
    ax.set_title(f"Error vectors in the {AXES[i]}-{AXES[j]} plane (arrows x{scale:g}; "
                 f"labels: mean out-of-plane error)", fontsize=10)
    ax.plot([], [], color="k", label=f"arrow = error x{scale:g}: 1 mm drawn as {scale:g} mm")
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    return fig


def _arrow_scale(longest: float, room: float) -> float:
    """The arrows' magnification: 1, 2 or 5 times a power of ten, the longest arrow
    (``longest`` mm) drawn at most ``room`` mm long."""
    longest = longest if longest > 0 else 1.0   # no error at all: any scale draws nothing
    want = room / longest
    decade = 10 ** np.floor(np.log10(want))
    return float(max(k * decade for k in (1, 2, 5) if k * decade <= want))


def _cells(points: int) -> int:
    """The grid's cells per side for a density of ``points`` points: about four points a
    cell, 4 to 16 a side."""
    return int(np.clip(round(np.sqrt(points / 4.0)), 4, 16))


def _vectors_of_many(a: Analysis, outline: NDArray[np.float64] | None) -> Figure:
    """Many points' error vectors: each point's mean vector averaged over the cells of a
    grid (arrows; colour: the mean out-of-plane error), the worst points' own vectors in red
    and named."""
    m = a.measurements
    i, j = _plane_axes(a)
    o = 3 - i - j
    g = m.grouping
    nominal = m.nominal[g.order[g.bounds[:-1]]]                 # (k, 3): each point's
    mean_d = g.means(m.errors)                                  # (k, 3), mm
    mean_e = g.means(a.error)                                   # (k,)
    bins = _cells(len(g.names))
    xe, ye, cm, count = cell_means(nominal[:, [i, j]], mean_d, bins)
    full = count > 0
    cx, cy = np.meshgrid(0.5 * (xe[1:] + xe[:-1]), 0.5 * (ye[1:] + ye[:-1]), indexing="ij")
    w = worst(mean_e)
    cell = float(min(np.diff(xe)[0], np.diff(ye)[0]))
    # the longest mean arrow fits its cell (a worst point's may reach beyond)
    scale = _arrow_scale(float(np.hypot(cm[..., i], cm[..., j])[full].max(initial=0.0)),
                         cell)
    fig = Figure(figsize=(7.5, 6), layout="constrained")
    ax = fig.subplots()
    _outline(ax, outline)
    out_of_plane = np.ma.masked_invalid(cm[..., o].T)
    top = float(np.nanmax(np.abs(cm[..., o]))) if full.any() else 1.0
    top = top if top > 0 else 1.0
    mesh = ax.pcolormesh(xe, ye, out_of_plane, cmap="RdBu_r", vmin=-top, vmax=top,
                         alpha=0.5, rasterized=True)
    fig.colorbar(mesh, ax=ax, label=f"mean out-of-plane error Δ{AXES[o]} per cell (mm)")
    ax.quiver(cx[full], cy[full], cm[..., i][full], cm[..., j][full], angles="xy",
              scale_units="xy", scale=1.0 / scale, color="k", width=0.004, zorder=3)
    ax.quiver(nominal[w, i], nominal[w, j], mean_d[w, i], mean_d[w, j], angles="xy",
              scale_units="xy", scale=1.0 / scale, color="tab:red", width=0.004, zorder=4)
    for r, k in enumerate(w):
        ax.annotate(g.names[k], (nominal[k, i], nominal[k, j]), textcoords="offset points",
                    xytext=(4, 4 if r % 2 == 0 else -10), fontsize=7, color="darkred",
                    zorder=5, bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none",
                                    "alpha": 0.7})
    ax.set_aspect("equal")
    ax.set_xlabel(f"nominal {AXES[i]} ({m.frame} frame, mm)")
    ax.set_ylabel(f"nominal {AXES[j]} ({m.frame} frame, mm)")
    ax.set_title(f"Error vectors in the {AXES[i]}-{AXES[j]} plane, the mean of each of "
                 f"{bins} \N{MULTIPLICATION SIGN} {bins} cells (arrows x{scale:g})",
                 fontsize=10)
    ax.plot([], [], color="k", label=f"arrow = error x{scale:g}: 1 mm drawn as {scale:g} mm")
    ax.plot([], [], color="tab:red", label=f"the {w.size} points of largest mean error")
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    return fig


def caption_of_many(name: str, points: int) -> str | None:
    """What the figure ``name`` shows of a campaign of ``points`` points when it does not
    draw them one by one (None when it does, or when it draws no point by point)."""
    if each_point(points):
        return None
    shows = {
        "error_order": "the observations in one colour (no colour per point), the {worst} "
                       "largest errors ringed and their points named",
        "error_vectors": "each point's mean error vector averaged over the cells of a grid "
                         "(arrows; colour: the mean out-of-plane error), the {worst} points "
                         "of largest mean error drawn in red and named",
        "point_spread": "each point's errors from the smallest to the largest, their middle "
                        "half and median, over the points ranked by their median error "
                        f"(past {SPREAD_BINS} points the bands are means over neighbouring "
                        "ranks; left); the {worst} points of largest error ringed, and as "
                        "box plots, named (right)",
        "error_map": "the campaign's points as dots, the {worst} of largest mean error "
                     "labelled",
        "uncertainty_ellipses": "every point's centre (+); in each of "
                                f"{ELLIPSE_CELLS} \N{MULTIPLICATION SIGN} {ELLIPSE_CELLS} "
                                "cells over them, the ellipse of the point "
                                "where the device is least certain, labelled",
        "calibration_points": "each point's rms error over the points ranked by it (left); "
                              "the {worst} of largest rms error before the calibration as "
                              "bars, named (right)",
    }.get(name)
    return None if shows is None else aggregated(points, shows)


def point_spread_figure(a: Analysis) -> Figure:
    """Per-point spread of the error, with ISO 9283 AP and RP when computed (of many points:
    the envelope of their quantiles, the worst points' box plots)."""
    if not each_point(len(a.measurements.points)):
        return _spread_of_many(a)
    m = a.measurements
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    data = [a.error[m.indices(p)] for p in m.points]
    many = len(m) > RASTER_ABOVE
    ax.boxplot(data, tick_labels=m.points, widths=0.5, showfliers=not many)
    colors = _point_colors(m.points)
    for k, (p, v) in enumerate(zip(m.points, data, strict=True)):
        dots = v[evenly_spaced(v.size, RASTER_ABOVE)] if many else v
        ax.plot(np.full(len(dots), k + 1.0), dots, "o", color=colors[p],
                alpha=0.7 if not many else 0.2, ms=6 if not many else 2, rasterized=many)
        if a.iso is not None:
            s = a.iso[p]
            ax.annotate(f"AP {s.ap:.2f}\nRP {s.rp:.2f}", (k + 1, v.max()),
                        textcoords="offset points", xytext=(0, 6), ha="center", fontsize=8)
    ax.set_xlabel("point")
    ax.set_ylabel("position error (mm)")
    ax.set_title("Spread of the error per point" + (" (ISO 9283 AP, RP in mm)"
                                                    if a.iso is not None else ""))
    ax.grid(alpha=0.3, axis="y")
    ax.margins(y=0.2)
    return fig


#: Of many points, the spread figure's bands are each point's up to this many points, else
#: means over this many runs of neighbouring ranks.
SPREAD_BINS = 400


def _spread_of_many(a: Analysis) -> Figure:
    """Many points' spread: over the points ranked by their median error, the band from each
    one's smallest to its largest error, its middle half and its median (left), the worst
    points' largest errors ringed; their box plots, named (right)."""
    m = a.measurements
    g = m.grouping
    k = len(g.names)
    qs = group_quantiles(g, a.error, (0.0, 0.25, 0.5, 0.75, 1.0))
    rank = np.argsort(qs[:, 2], kind="stable")      # by the median: one smooth curve
    place = np.empty(k, dtype=np.intp)
    place[rank] = np.arange(1, k + 1)
    x = np.arange(1, k + 1)
    # the bands: each point's own up to SPREAD_BINS points, else the mean over runs of
    # neighbouring ranks (one point's extremes jitter from its neighbour's: a faint comb)
    cuts = np.unique(np.linspace(0, k, min(k, SPREAD_BINS) + 1).astype(np.intp))
    sizes = np.diff(cuts)
    bands = np.add.reduceat(qs[rank], cuts[:-1], axis=0) / sizes[:, None]
    xb = x[cuts[:-1]] + 0.5 * (sizes - 1)
    runs = "" if sizes.max() == 1 else f" (mean of {int(np.median(sizes))} neighbouring points)"
    fig = Figure(figsize=(10, 4.5), layout="constrained")
    ax, ax_w = fig.subplots(1, 2, width_ratios=(3, 2), sharey=True)
    ax.fill_between(xb, bands[:, 0], bands[:, 4], color="tab:blue", alpha=0.2, lw=0,
                    label=f"smallest to largest error{runs}")
    ax.fill_between(xb, bands[:, 1], bands[:, 3], color="tab:blue", alpha=0.45, lw=0,
                    label="middle half (25 % to 75 %)")
    ax.plot(x, qs[rank, 2], color="tab:blue", lw=1, label="median")
    w = worst(qs[:, 4])
    ax.plot(place[w], qs[w, 4], "o", mfc="none", mec="tab:red", ms=6,
            label=f"the {w.size} of largest error (right)")
    ax.set_xlabel(f"points ranked by their median error (1 to {k:,})")
    ax.set_ylabel("position error (mm)")
    ax.set_title(f"Spread of the error over {k:,} points", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3, axis="y")
    many = len(m) > RASTER_ABOVE
    data = [a.error[g.order[g.bounds[p]:g.bounds[p + 1]]] for p in w]
    ax_w.boxplot(data, tick_labels=[g.names[p] for p in w], widths=0.5,
                 flierprops={"rasterized": many, "markersize": 3})
    ax_w.tick_params(axis="x", labelrotation=90, labelsize=7)
    ax_w.set_title(f"The {w.size} points of largest error", fontsize=10)
    ax_w.grid(alpha=0.3, axis="y")
    ax.margins(y=0.15)
    return fig


def effects_figure(f: Factorial) -> Figure:
    """Main effects (with the centre point) and the interaction plot of a 2^2 design."""
    fa, fb = f.design.factors
    cm = f.cell_means
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(1, 3, sharey=True)
    for ax, name, level in ((ax1, f"A ({fa})", 0), (ax2, f"B ({fb})", 1)):
        lo = np.mean([v for k, v in cm.items() if k[level] < 0])
        hi = np.mean([v for k, v in cm.items() if k[level] > 0])
        ax.plot([-1, 1], [lo, hi], "o-", color="tab:blue", label="factorial points")
        if f.center_mean is not None:
            ax.plot([0], [f.center_mean], "D", color="tab:red", label="centre point")
        ax.set_xticks([-1, 0, 1], [f"low\n{f.design.low[level]:.1f}", "centre",
                                   f"high\n{f.design.high[level]:.1f}"])
        ax.set_xlabel(f"{name}, mm")
        ax.set_title(f"Main effect of {name}")
        ax.grid(alpha=0.3)
    ax1.set_ylabel("mean position error (mm)")
    ax1.legend(fontsize=8)
    for b, color in ((-1, "tab:green"), (1, "tab:purple")):
        ax3.plot([-1, 1], [cm[(-1, b)], cm[(1, b)]], "o-", color=color,
                 label=f"B ({fb}) {'low' if b < 0 else 'high'}")
    ax3.set_xticks([-1, 1], ["A low", "A high"])
    ax3.set_title("Interaction A x B")
    ax3.legend(fontsize=8)
    ax3.grid(alpha=0.3)
    return fig


def measured_hull(a: Analysis) -> NDArray[np.float64] | None:
    """The convex hull of the campaign's nominal points in its plane, (K, 2) counter-clockwise
    in the campaign's frame, mm; None when the points do not span an area (fewer than three,
    or all on one line), where a map of the regression would be all extrapolation."""
    from scipy.spatial import ConvexHull, QhullError

    i, j = _plane_axes(a)
    pts = np.unique(a.measurements.nominal[:, [i, j]], axis=0)
    if len(pts) < 3:
        return None
    try:
        hull = ConvexHull(pts)
    except QhullError:
        return None
    span = float(np.ptp(pts, axis=0).max())
    if hull.volume <= 1e-9 * span**2:
        return None
    return np.asarray(pts[hull.vertices], dtype=np.float64)


def error_map_figure(a: Analysis, outline: NDArray[np.float64] | None = None) -> Figure:
    """The regression's predicted error over the measured region only (the convex hull of the
    campaign's points, edges drawn smooth by clipping, not by masking a grid), floored at 0
    (an error is a length: a negative prediction is the model's, not the device's); the
    workspace outline, if given, for context."""
    from matplotlib.patches import Polygon

    r = a.regression
    hull = measured_hull(a)
    assert r is not None and len(a.predictors) >= 2 and hull is not None
    m = a.measurements
    i, j = _plane_axes(a)
    lo, hi = hull.min(axis=0), hull.max(axis=0)
    gx, gz = np.meshgrid(np.linspace(lo[0], hi[0], 160), np.linspace(lo[1], hi[1], 160))
    names = list(a.predictors)
    values = {names[0]: gx, names[1]: gz}
    for extra in names[2:]:
        values[extra] = np.full_like(gx, m.nominal[:, AXES.index(extra)].mean())
    pred = np.maximum(r.predict(**values), 0.0)
    fig = Figure(figsize=(7, 6), layout="constrained")
    ax = fig.subplots()
    region = Polygon(hull, closed=True, fill=False, ec="k", lw=1.0, label="measured region")
    ax.add_patch(region)
    cs = ax.contourf(gx, gz, pred, levels=14, cmap="viridis")
    lines = ax.contour(gx, gz, pred, levels=cs.levels, colors="k", linewidths=0.3)
    cs.set_clip_path(region)
    lines.set_clip_path(region)
    fig.colorbar(cs, ax=ax, label="predicted position error (mm, floored at 0)")
    _outline(ax, outline)
    if each_point(len(m.points)):
        for p in m.points:
            k = m.indices(p)
            ax.plot(m.nominal[k[0], i], m.nominal[k[0], j], "wo", mec="k")
            ax.annotate(f"{p}: {a.error[k].mean():.2f}",
                        (m.nominal[k[0], i], m.nominal[k[0], j]), textcoords="offset points",
                        xytext=(6, 6), fontsize=8, color="white",
                        bbox={"boxstyle": "round", "fc": "0.2", "alpha": 0.6})
        title = "Regression's predicted error (labels: measured mean error, mm)"
    else:
        g = m.grouping
        first = m.nominal[g.order[g.bounds[:-1]]]
        mean_e = g.means(a.error)
        ax.plot(first[:, i], first[:, j], ".", color="white", mec="k", mew=0.3, ms=3,
                rasterized=len(first) > RASTER_ABOVE)
        w = worst(mean_e)
        for k in w:
            ax.annotate(f"{g.names[k]}: {mean_e[k]:.2f}", (first[k, i], first[k, j]),
                        textcoords="offset points", xytext=(6, 6), fontsize=7, color="white",
                        bbox={"boxstyle": "round", "fc": "0.2", "alpha": 0.6})
        title = (f"Regression's predicted error (labels: the {w.size} largest measured mean "
                 "errors, mm)")
    ax.set_aspect("equal")
    ax.set_xlabel(f"{AXES[i]} ({m.frame} frame, mm)")
    ax.set_ylabel(f"{AXES[j]} ({m.frame} frame, mm)")
    if each_point(len(m.points)):
        ax.set_title(title)
    else:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    return fig
