"""The control charts of a device's history, by campaign in the order they started, each
campaign's date (and id) on the axis: the individuals and moving-range (I-MR) chart of the
campaigns' mean position errors with the tolerance and the run rules broken, and their EWMA
with its limits."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ...verification.history import CampaignSummary, DeviceHistory

__all__ = ["ewma_figure", "imr_figure"]

#: At most this many campaigns are named on an axis (evenly spaced, the last one kept).
_MOST_TICKS = 12


def _date_axis(ax: Axes, rows: list[CampaignSummary], *, labels: bool = True) -> None:
    """Campaign k at x = k (1-based), labelled by its date and id (Minitab's stamp)."""
    k = np.arange(1, len(rows) + 1)
    step = max(1, math.ceil(len(rows) / _MOST_TICKS))
    shown = sorted(set(range(len(rows) - 1, -1, -step)))
    ax.set_xticks(k[shown], [f"{rows[i].date}\n#{rows[i].campaign}" for i in shown]
                  if labels else [""] * len(shown))
    ax.set_xlim(0.5, len(rows) + 0.5)
    if labels:
        ax.tick_params(axis="x", labelsize=8)
        ax.set_xlabel("campaign: the day it was measured (UTC) and its id, in the order the "
                      "campaigns started")


def imr_figure(h: DeviceHistory) -> Figure:
    """The I chart (each campaign's mean error and largest error, mm, the centre line, the
    limits at +/- 3 sigma, the 1 and 2 sigma zones, the tolerance, each point where a run rule
    is broken ringed and numbered) above the moving-range chart (MR, MR-bar, D4 MR-bar)."""
    rows = h.charted
    fig = Figure(figsize=(8.5, 6.5), layout="constrained")
    ax_i, ax_m = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    k = np.arange(1, len(rows) + 1)
    x = np.array([c.mean_error for c in rows], dtype=np.float64)
    largest = np.array([math.nan if c.max_error is None else c.max_error for c in rows])
    ax_i.plot(k, largest, "v", color="0.6", ms=5, label="largest error")
    ax_i.plot(k, x, "o-", color="C0", ms=5, lw=1, label="mean error")
    c = h.imr
    if c is not None:
        ax_i.axhline(c.centre, color="k", lw=0.9, label=f"centre {c.centre:.4f} mm")
    if c is not None and c.sigma is not None and c.upper is not None and c.lower is not None:
        ax_i.axhline(c.upper, color="C3", lw=1, ls="--",
                     label=f"UCL {c.upper:.4f}, LCL {c.lower:.4f} mm (3 sigma)")
        ax_i.axhline(c.lower, color="C3", lw=1, ls="--")
        for zone in (1, 2):
            for side in (-1, 1):
                ax_i.axhline(c.centre + side * zone * c.sigma, color="0.75", lw=0.6, ls=":")
        for b in c.breaks:
            ax_i.plot([k[b.index]], [x[b.index]], "o", ms=12, mfc="none", mec="C3", mew=1.6)
        for i in c.flagged:
            rules = ",".join(str(b.rule) for b in c.breaks if b.index == i)
            ax_i.annotate(rules, (k[i], x[i]), textcoords="offset points", xytext=(7, 6),
                          color="C3", fontsize=8, fontweight="bold")
    if h.tolerance is not None:
        ax_i.axhline(h.tolerance, color="#cf222e", lw=1.5,
                     label=f"tolerance {h.tolerance:g} mm ({h.tolerance_from})")
    ax_i.set_ylabel("position error (mm)")
    fig.suptitle(f"{h.device}: I-MR chart of the campaigns' mean error", fontsize=11)
    ax_i.set_title("Individuals" + ("" if c is None or not c.breaks else
                                    " (ringed: run rules broken, numbered)"), fontsize=10)
    ax_i.legend(fontsize=7, loc="upper left", ncol=2)
    ax_i.grid(alpha=0.3)
    if c is not None:
        ax_m.plot(k[1:], c.moving_ranges, "o-", color="C0", ms=4, lw=1, label="moving range")
        ax_m.axhline(c.mr_bar, color="k", lw=0.9, label=f"MR-bar {c.mr_bar:.4f} mm")
        ax_m.axhline(c.mr_upper, color="C3", lw=1, ls="--",
                     label=f"UCL {c.mr_upper:.4f} mm (3.267 MR-bar)")
        for i in c.mr_beyond:
            ax_m.plot([k[i]], [c.moving_ranges[i - 1]], "o", ms=12, mfc="none", mec="C3",
                      mew=1.6)
    ax_m.set_ylim(bottom=0)
    ax_m.set_ylabel("moving range (mm)")
    ax_m.set_title("Moving range", fontsize=10)
    ax_m.legend(fontsize=7, loc="upper left")
    ax_m.grid(alpha=0.3)
    _date_axis(ax_i, rows, labels=False)
    _date_axis(ax_m, rows)
    return fig


def ewma_figure(h: DeviceHistory) -> Figure:
    """Mean error per campaign (mm), the EWMA, its centre line and control limits; campaigns
    by date."""
    fig = Figure(figsize=(8.5, 4.2), layout="constrained")
    ax = fig.add_subplot()
    rows = h.charted
    k = list(range(1, len(rows) + 1))
    ax.plot(k, [math.nan if c.mean_error is None else float(c.mean_error) for c in rows], "o",
            color="0.55", label="campaign mean error")
    if h.ewma and h.centre is not None:
        ax.plot(k, h.ewma, "-o", color="C0", ms=4, label=f"EWMA (lambda = {h.lam:g})")
        ax.step(k, h.upper, where="mid", color="C3", lw=1.0, label=f"limits (L = {h.width:g})")
        ax.step(k, h.lower, where="mid", color="C3", lw=1.0)
        ax.axhline(h.centre, color="k", lw=0.8, ls="--", label="baseline")
        d = h.drifted_at
        if d is not None:
            i = rows.index(d)
            ax.plot([k[i]], [h.ewma[i]], "s", ms=11, mfc="none", mec="C3", mew=2,
                    label=f"drift: campaign {d.campaign}")
    _date_axis(ax, rows)
    ax.set_ylabel("mean position error (mm)")
    ax.set_title(f"{h.device}: EWMA chart of the mean error")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return fig
