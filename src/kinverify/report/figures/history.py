"""The control chart of a device's history: each campaign's mean position error, its EWMA and
the EWMA's limits, by campaign."""

from __future__ import annotations

import math

from matplotlib.figure import Figure

from ...campaign.store.history import DeviceHistory

__all__ = ["ewma_figure"]


def ewma_figure(h: DeviceHistory) -> Figure:
    """Mean error per campaign (mm), the EWMA, its centre line and control limits."""
    fig = Figure(figsize=(7.5, 4.0))
    ax = fig.add_subplot()
    rows = h.charted
    k = list(range(1, len(rows) + 1))
    ax.plot(k, [math.nan if c.mean_error is None else float(c.mean_error) for c in rows], "o",
            color="0.55",
            label="campaign mean error")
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
    ax.set_xticks(k, [str(c.campaign) for c in rows])
    ax.set_xlabel("campaign (in the order they started)")
    ax.set_ylabel("mean position error (mm)")
    ax.set_title(f"{h.device}: EWMA chart of the mean error")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
