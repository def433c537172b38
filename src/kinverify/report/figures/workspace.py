"""The workspace figure of any planar mechanism: its linkage, its workspace and its
conditioning."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import PathPatch
from matplotlib.path import Path as MplPath
from numpy.typing import ArrayLike, NDArray

from ..._listing import each_point
from ...mechanism import PlanarMechanism, PlanarWorkspace

__all__ = ["workspace_figure"]

_STYLE: dict[str, dict[str, Any]] = {
    "link": {"color": "0.25", "lw": 2, "marker": "o", "ms": 4, "ls": "-"},
    "actuator": {"color": "tab:orange", "lw": 1.5, "ls": "--"},
    "base": {"color": "0.55", "lw": 4, "ls": "-", "solid_capstyle": "round"}}


def _region(ws: PlanarWorkspace, origin: NDArray[np.float64]) -> MplPath:
    """Every outline as one compound path, filled even-odd (holes stay holes), shifted so
    that ``origin`` (device frame, mm) is the plot's (0, 0)."""
    return MplPath.make_compound_path(*(MplPath(np.vstack([o, o[:1]]) - origin, closed=True)
                                        for o in ws.outlines))


def _draw_linkage(ax: Axes, mech: PlanarMechanism, origin: NDArray[np.float64]) -> None:
    """The linkage at its reference posture, in the frame whose origin (device frame, mm) is
    ``origin``."""
    for piece in mech.sketch():
        pts = piece.points - origin
        ax.plot(pts[:, 0], pts[:, 1], label=piece.label or None, **_STYLE[piece.role])
        for name, (a, b) in zip(piece.vertex_labels, pts, strict=False):
            if name:
                ax.annotate(name, (a, b), textcoords="offset points", xytext=(4, -10),
                            fontsize=8)


def workspace_figure(ws: PlanarWorkspace, mech: PlanarMechanism, *,
                     points: ArrayLike | None = None, points_label: str = "points",
                     frame: str = "device") -> Figure:
    """Workspace of the placed point (left) and the condition number of d(point)/d(inputs)
    over it (right), drawn in ``frame``.

    Parameters
    ----------
    ws : PlanarWorkspace
    mech : PlanarMechanism
    points : array_like, shape (N, 2), optional
        Extra points, mm, in ``frame`` (e.g. the measured campaign's targets).
    points_label : str
        Their legend entry.
    frame : str
        One of the mechanism's named frames: every coordinate of the figure is in it (a
        report draws all its figures in the campaign's frame).
    """
    a, b = mech.output_names
    origin = mech.frame_origin(frame)
    fig = Figure(figsize=(11, 5), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    region = _region(ws, origin)
    ax1.add_patch(PathPatch(region, facecolor="tab:blue", alpha=0.15, edgecolor="tab:blue",
                            lw=1.5, label="workspace"))
    _draw_linkage(ax1, mech, origin)
    for name, (ox, oy) in mech.frames.items():
        if name != frame:
            ax1.plot(ox - origin[0], oy - origin[1], "k+", ms=12, mew=2,
                     label=f"{name} frame origin ({ox - origin[0]:g}, {oy - origin[1]:g})")
    if points is not None:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if each_point(len(pts)):
            ax1.plot(pts[:, 0], pts[:, 1], "s", color="tab:red", ms=5, label=points_label)
        else:   # many: small squares, drawn as an image in the SVG
            ax1.plot(pts[:, 0], pts[:, 1], "s", color="tab:red", ms=1.5, mew=0,
                     label=points_label, rasterized=True)
    ax1.autoscale_view()
    for ax in (ax1, ax2):
        ax.set_aspect("equal")
        ax.set_xlabel(f"{a} ({frame} frame, mm)")
        ax.set_ylabel(f"{b} ({frame} frame, mm)")
        ax.grid(alpha=0.3)
    ax1.set_title(f"Workspace: {ws.area:.0f} mm²\n{ws.label}", fontsize=9)
    ax1.legend(fontsize=8, loc="lower left")

    cond = np.ma.masked_invalid(ws.condition)
    lo, hi = float(cond.min()), float(cond.max())
    norm: Normalize = (LogNorm(lo, min(hi, 1e3 * lo)) if hi > 10 * lo else Normalize(lo, hi))
    shading = "gouraud" if not np.ma.is_masked(cond) else "nearest"
    mesh = ax2.pcolormesh(ws.grid[..., 0] - origin[0], ws.grid[..., 1] - origin[1], cond,
                          shading=shading, cmap="viridis", norm=norm,
                          rasterized=True)  # vector formats stay small
    for outline in ws.outlines:
        closed = np.vstack([outline, outline[:1]]) - origin
        ax2.plot(closed[:, 0], closed[:, 1], color="k", lw=1)
    fig.colorbar(mesh, ax=ax2, extend="max" if hi > norm.vmax else "neither",  # type: ignore[operator]
                 label=f"condition number of d({a}, {b})/d(inputs)"
                 + (" (log scale)" if isinstance(norm, LogNorm) else ""))
    ax2.set_title(f"Conditioning: {lo:.2f} to {hi:.4g}", fontsize=10)
    fig.suptitle(f"Device: {mech.name} ({mech.kind_label})", fontsize=11)
    return fig
