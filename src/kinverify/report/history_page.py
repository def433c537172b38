"""A device's history as a page: ``history.html``, in the report's house style, with its I-MR
and EWMA charts (:mod:`.figures.history`), written with them as PNG beside it.

One self-contained page, as the report is (figures inlined as PNG data URIs, no script,
nothing fetched): the conclusions (EWMA drift, the run rules broken, the tolerance), the I-MR
chart with the campaigns that break a run rule listed, the EWMA chart, and every campaign's
row. Every file is written atomically.
"""

from __future__ import annotations

import base64
import dataclasses
from pathlib import Path

from .._io import atomic_write_bytes, atomic_write_text
from .._version import __version__
from ..verification.history import DeviceHistory
from ..verification.stats.control import RULES
from .html import environment

__all__ = ["HistoryFiles", "render_history", "write_history"]

_CAPTIONS = {
    "imr": ("Above, each campaign's mean position error (the individuals) with the centre "
            "line, the ±1 and ±2 sigma zones (dotted) and the limits at ±3 sigma (dashed), its "
            "largest error (triangles) and the tolerance; ringed and numbered, the points "
            "where a run rule is broken. Below, the moving ranges |x_i - x_(i-1)| with MR-bar "
            "and its upper limit."),
    "ewma": ("Each campaign's mean error (grey), its EWMA (blue) and the EWMA's limits, which "
             "widen from the first campaign to their asymptote; a square marks the campaign "
             "where the EWMA first leaves them."),
}


@dataclasses.dataclass(frozen=True)
class HistoryFiles:
    """What :func:`write_history` wrote."""

    page: Path
    figures: dict[str, Path]


def _figures(h: DeviceHistory) -> dict[str, bytes]:
    """The charts that apply, name -> PNG."""
    from .figures._save import figure_bytes
    from .figures.history import ewma_figure, imr_figure

    out = {}
    if h.imr is not None:
        out["imr"] = figure_bytes(imr_figure(h), "png")
    if h.ewma:
        out["ewma"] = figure_bytes(ewma_figure(h), "png")
    return out


def render_history(h: DeviceHistory, pngs: dict[str, bytes], *, store: str) -> str:
    """The page of a history; ``pngs`` maps a chart's name (``imr``, ``ewma``) to its PNG;
    ``store`` names the store as the user gave it."""
    from markupsafe import Markup

    images = {name: {"caption": _CAPTIONS[name],
                     "src": Markup("data:image/png;base64,"
                                   + base64.b64encode(png).decode("ascii"))}
              for name, png in pngs.items()}
    return environment().get_template("history.html.j2").render(
        h=h, images=images, store=store, version=__version__, rules=RULES)


def write_history(h: DeviceHistory, out: str | Path, *, store: str) -> HistoryFiles:
    """Write ``history.html``, ``history_imr.png`` and ``history_ewma.png`` (the charts that
    apply) into the folder ``out`` (made if missing), each file atomically."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pngs = _figures(h)
    figures = {name: atomic_write_bytes(out / f"history_{name}.png", png)
               for name, png in pngs.items()}
    page = atomic_write_text(out / "history.html", render_history(h, pngs, store=store))
    return HistoryFiles(page, figures)
