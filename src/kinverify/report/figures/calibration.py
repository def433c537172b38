"""Figures of a calibration: the estimates' correlations, the singular values that say what a
campaign can identify, and each point's error before and after.

Errors are |measured - predicted| in mm; the Jacobian's singular values are those of each
unknown scaled by its uncertainty (mm per uncertainty unit), as :mod:`kinverify.calibration`
analyses them.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..._listing import each_point, worst
from ...calibration import Calibration
from ...calibration.identifiability import RANK_TOLERANCE

__all__ = ["correlation_figure", "point_errors_figure", "singular_values_figure"]


def correlation_figure(cal: Calibration) -> Figure:
    """Heat map of the correlations of every unknown, the frame's six DOFs first (|r| > 0.9 in
    bold)."""
    names = list(cal.unknowns)
    k = len(names)
    size = max(4.0, 0.5 * k + 2.0)
    fig = Figure(figsize=(size + 1.0, size), layout="constrained")
    ax = fig.subplots()
    corr = np.nan_to_num(np.asarray(cal.correlation, dtype=float), nan=0.0)
    image = ax.imshow(corr, cmap="RdBu_r", vmin=-1.0, vmax=1.0)
    ax.set_xticks(range(k), names, rotation=45, ha="right")
    ax.set_yticks(range(k), names)
    for i in range(k):
        for j in range(k):
            r = corr[i, j]
            ax.text(j, i, f"{r:+.2f}", ha="center", va="center", fontsize=7,
                    color="white" if abs(r) > 0.6 else "black",
                    fontweight="bold" if i != j and abs(r) > 0.9 else "normal")
    fig.colorbar(image, ax=ax, shrink=0.8, label="correlation")
    ax.axhline(5.5, color="k", lw=0.8)
    ax.axvline(5.5, color="k", lw=0.8)
    ax.set_title("Correlation of the estimates (frame | parameters)")
    return fig


def singular_values_figure(cal: Calibration) -> Figure:
    """The scaled Jacobian's singular values (every candidate unknown), log scale, with the
    rank threshold."""
    sv = np.asarray(cal.identifiability.singular_values, dtype=float)
    fig = Figure(figsize=(7, 3.8), layout="constrained")
    ax = fig.subplots()
    if sv.size == 0 or not sv[0] > 0:
        ax.text(0.5, 0.5, "no singular values", ha="center", va="center")
        ax.set_axis_off()
        return fig
    floor = sv[0] * 1e-17
    shown = np.maximum(sv, floor)
    rank = cal.identifiability.rank
    colors = ["tab:blue" if i < rank else "tab:red" for i in range(sv.size)]
    ax.bar(np.arange(1, sv.size + 1), shown, color=colors)
    ax.set_yscale("log")
    ax.axhline(sv[0] * RANK_TOLERANCE, color="tab:red", ls="--", lw=1,
               label=f"rank threshold ({RANK_TOLERANCE:g} of the largest)")
    ax.axhline(cal.instrument_sigma, color="0.4", ls=":", lw=1,
               label=f"instrument sigma {cal.instrument_sigma:.3g} mm")
    ax.set_xlabel(f"singular value (rank {rank} of {sv.size} unknowns)")
    ax.set_ylabel("mm per uncertainty unit")
    ax.set_title("Singular values of the scaled parameter Jacobian")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    return fig


def point_errors_figure(cal: Calibration) -> Figure:
    """Each point's rms error, nominal parameters with a best-fit frame against calibrated
    (in-sample), with the held-out ones where the validation ran. Of more points than
    :data:`kinverify._listing.EACH_POINT_UP_TO`: each series over the points ranked by the
    first one's (left), the worst :data:`~kinverify._listing.WORST_NAMED` as bars (right)."""
    ids = list(cal.point_ids)
    points = list(dict.fromkeys(ids))
    place = {p: k for k, p in enumerate(points)}
    index = np.fromiter(map(place.__getitem__, ids), dtype=np.intp, count=len(ids))

    def per_point(e: np.ndarray) -> np.ndarray:
        return np.sqrt(np.bincount(index, weights=np.asarray(e) ** 2, minlength=len(points))
                       / np.bincount(index, minlength=len(points)))

    series = [("nominal + best-fit frame", per_point(cal.before), "tab:gray")]
    if cal.estimated:   # nothing estimated: one model, no pair
        series.append(("calibrated (in-sample)", per_point(cal.after), "tab:blue"))
    v = cal.validation
    if v is not None and v.holdout is not None and cal.estimated:
        series.append((f"calibrated, held out ({v.holdout.method})",
                       per_point(v.holdout.calibrated), "tab:orange"))
    if not each_point(len(points)):
        return _point_errors_of_many(cal, points, series)
    fig = Figure(figsize=(max(7.0, 0.22 * len(points) + 3.0), 4), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / len(series)
    x = np.arange(len(points))
    for k, (label, values, color) in enumerate(series):
        ax.bar(x + (k - (len(series) - 1) / 2) * width, values, width, label=label, color=color)
    ax.set_xticks(x, points, rotation=90 if len(points) > 12 else 0, fontsize=8)
    ax.set_xlabel("point")
    ax.set_ylabel("rms error (mm)")
    ax.set_title("Error per point before and after the calibration" if cal.estimated else
                 "Error per point of the nominal device with its best-fit frame (nothing "
                 "estimated)")
    top = max(float(np.max(values)) for _, values, _ in series)
    ax.set_ylim(0.0, 1.3 * top if top > 0 else 1.0)  # room for the legend above the bars
    ax.legend(fontsize=8, ncol=len(series), loc="upper center")
    ax.grid(alpha=0.3, axis="y")
    return fig


def _point_errors_of_many(cal: Calibration, points: list[str],
                          series: list[tuple[str, np.ndarray, str]]) -> Figure:
    fig = Figure(figsize=(10, 4.5), layout="constrained")
    ax, ax_w = fig.subplots(1, 2, width_ratios=(3, 2), sharey=True)
    rank = np.argsort(series[0][1], kind="stable")
    x = np.arange(1, len(points) + 1)
    for label, values, color in series:
        ax.plot(x, values[rank], ".", ms=2, color=color, label=label,
                rasterized=len(points) > 2000)
    ax.set_xlabel(f"points ranked by their rms error with the nominal parameters (1 to "
                  f"{len(points):,})")
    ax.set_ylabel("rms error (mm)")
    ax.legend(fontsize=8, loc="upper left", markerscale=4)
    ax.grid(alpha=0.3, axis="y")
    w = worst(series[0][1])
    width = 0.8 / len(series)
    xw = np.arange(w.size)
    for k, (_, values, color) in enumerate(series):
        ax_w.bar(xw + (k - (len(series) - 1) / 2) * width, values[w], width, color=color)
    ax_w.set_xticks(xw, [points[i] for i in w], rotation=90, fontsize=7)
    ax_w.set_title(f"The {w.size} points of largest error", fontsize=10)
    ax_w.grid(alpha=0.3, axis="y")
    fig.suptitle("Error per point before and after the calibration" if cal.estimated else
                 "Error per point of the nominal device with its best-fit frame (nothing "
                 "estimated)", fontsize=11)
    top = max(float(np.max(values)) for _, values, _ in series)
    ax.set_ylim(0.0, 1.3 * top if top > 0 else 1.0)
    return fig
