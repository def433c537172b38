"""The main job: a verification report of a measurement campaign.

:func:`build_report` runs the gauge study and every analysis of :mod:`kinverify.analysis`,
draws the figures, and writes into one folder:

- ``results.json``: every number of the report (the analysis part is exactly the document of
  ``kinverify analyze --json``), byte-identical for the same inputs;
- ``report.html``: one self-contained page (figures inlined as PNG, no script, no fetch);
- ``figures/*.png`` and ``figures/*.svg``.

Every file is written atomically.
"""

from __future__ import annotations

import base64
import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from jinja2 import Environment, PackageLoader, StrictUndefined

from . import __version__
from ._io import atomic_write_bytes, atomic_write_text
from .analysis import Analysis, analyze
from .geometry import DeviceGeometry
from .measurements import GaugeStudy, MeasurementSet
from .stats.gauge import GaugeResult, gauge_study
from .workspace import Workspace, workspace

__all__ = ["Report", "build_report", "results_document"]

Progress = Callable[[str], None]


@dataclasses.dataclass(frozen=True)
class Report:
    """What :func:`build_report` wrote and computed."""

    out: Path
    html: Path
    results: Path
    figures: dict[str, Path]
    document: dict[str, Any]
    analysis: Analysis


def _outline_in_frame(ws: Workspace, g: DeviceGeometry, frame: str) -> np.ndarray | None:
    if frame == "home":
        return ws.boundary - np.array(g.centre_home)
    if frame == "device":
        return ws.boundary
    return None


def _commands(m: MeasurementSet, g: DeviceGeometry) -> list[dict[str, Any]] | None:
    """Encoder counts commanding each nominal point (inverse kinematics), in a device frame."""
    from .kinematics import inverse

    if m.frame not in ("home", "device"):
        return None
    first = [int(m.indices(p)[0]) for p in m.points]
    nom = m.nominal[first]
    p = inverse(g, nom[:, 0], nom[:, 2], frame=m.frame, on_invalid="nan")  # type: ignore[arg-type]
    rows = []
    for k, name in enumerate(m.points):
        ok = bool(p.valid[k])
        rows.append({"point": name, "reachable": ok,
                     "theta1_deg": float(p.theta1_deg[k]) if ok else None,
                     "theta2_deg": float(p.theta2_deg[k]) if ok else None,
                     "r1_mm": float(p.r1[k]) if ok else None,
                     "r2_mm": float(p.r2[k]) if ok else None,
                     "e1_whole": int(p.e1_whole[k]) if ok else None,
                     "e2_whole": int(p.e2_whole[k]) if ok else None})
    return rows


def results_document(a: Analysis, g: DeviceGeometry, ws: Workspace, gauge: GaugeResult | None,
                     *, data_label: str, gauge_label: str | None,
                     device_label: str) -> dict[str, Any]:
    """Every number of the report, JSON-ready."""
    analysis = a.as_dict()
    wp, wr, we = a.worst
    sig = []
    if a.factorial is not None:
        fa, fb = a.factorial.design.factors
        names = {"A": f"A ({fa})", "B": f"B ({fb})", "AB": f"AB ({fa} x {fb})",
                 "curvature": "curvature"}
        sig = [names[k] for k in ("A", "B", "AB", "curvature")
               if k in a.factorial.rows and (a.factorial.rows[k].p or 1.0) < a.alpha]
    elif a.regression is not None:
        sig = [k for k in a.predictors if a.regression.terms[k].p < a.alpha]
    summary = {
        "largest_error": {"error": we, "point": wp, "replicate": wr},
        "mean_error": a.error_stats.mean,
        "significant": sig,
        "frame_share": a.registration.explained_share if a.registration else None,
        "residual_rms_after_frame_fit": (float(np.sqrt(np.mean(a.registration.after**2)))
                                         if a.registration else None),
        "tolerance_bound": a.tolerance.bound,
    }
    return {
        "kinverify": __version__,
        "commands": _commands(a.measurements, g),
        "inputs": {"data": data_label, "gauge": gauge_label, "device": device_label},
        "summary": summary,
        "device": g.as_dict(),
        "workspace": {"area_mm2": ws.area, "bbox_device": [list(ws.bbox[0]), list(ws.bbox[1])],
                      "condition_lengths": [float(np.nanmin(ws.condition)),
                                            float(np.nanmax(ws.condition))],
                      "fold_free": ws.fold_free},
        "gauge": gauge.as_dict() if gauge is not None else None,
        "analysis": analysis,
    }


def _figures(a: Analysis, g: DeviceGeometry, ws: Workspace) -> dict[str, tuple[str, Any]]:
    """name -> (caption, Figure) for every figure that applies."""
    from . import figures as fg

    outline = _outline_in_frame(ws, g, a.measurements.frame)
    m = a.measurements
    hx, hz = g.centre_home
    pts = None
    if m.frame in ("home", "device"):
        off = np.array([hx, hz]) if m.frame == "home" else np.zeros(2)
        pts = np.array([m.nominal[m.indices(p)[0]][[0, 2]] for p in m.points]) + off
    out: dict[str, tuple[str, Any]] = {
        "workspace": ("The device (home posture), the workspace of C within the strokes, and the "
                      "condition number of d(x, z)/d(r1, r2) over it. Squares: the campaign's "
                      "points.", fg.workspace_figure(ws, g, points=pts,
                                                    points_label="campaign points")),
        "error_order": ("Position error against observation order (the paper's Fig. 12).",
                        fg.error_order_figure(a)),
    }
    if a.normality is not None:
        out["normal_probability"] = ("Normal probability plot of the regression residuals with "
                                     "the Anderson-Darling test (the paper's Fig. 13).",
                                     fg.normal_probability_figure(a.normality))
    if a.regression is not None:
        out["residuals_vs_fits"] = ("Residuals of the regression against its fitted values.",
                                    fg.residuals_vs_fits_figure(a.regression))
    out["error_vectors"] = ("Error vector of every observation, nominal to measured, in the "
                            "mechanism's plane (scaled as shown), with the mean out-of-plane "
                            "error per point.", fg.error_vectors_figure(a, outline))
    out["point_spread"] = ("Spread of the error at each point.", fg.point_spread_figure(a))
    if a.factorial is not None:
        out["effects"] = ("Main effects (with the centre point) and the interaction plot.",
                          fg.effects_figure(a.factorial))
    if a.regression is not None and len(a.predictors) >= 2:
        out["error_map"] = ("The regression's predicted error over the workspace.",
                            fg.error_map_figure(a, outline))
    return out


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        if v != 0 and abs(v) < 10 ** (-digits):
            return f"{v:.{digits}g}"
        return f"{v:.{digits}f}"
    return str(v)


def _p(v: float | None) -> str:
    return "-" if v is None else ("< 0.001" if v < 0.001 else f"{v:.3f}")


def build_report(m: MeasurementSet, g: DeviceGeometry, out: str | Path, *,
                 gauge: GaugeStudy | None = None, data_label: str, gauge_label: str | None,
                 device_label: str, alpha: float = 0.01, progress: Progress | None = None,
                 ) -> Report:
    """Analyse a campaign and write the report folder.

    Parameters
    ----------
    m : MeasurementSet
    g : DeviceGeometry
    out : path
        Folder to write into (created if missing).
    gauge : GaugeStudy, optional
    data_label, gauge_label, device_label : str
        How the inputs are named in the report.
    alpha : float
        Significance level.
    progress : callable, optional
        Called with the name of each step as it starts.
    """
    step = progress or (lambda _s: None)
    out = Path(out)
    step("gauge study")
    gres = gauge_study(gauge) if gauge is not None else None
    step("statistics")
    a = analyze(m, alpha=alpha)
    step("workspace")
    ws = workspace(g)
    doc = results_document(a, g, ws, gres, data_label=data_label, gauge_label=gauge_label,
                           device_label=device_label)
    from .figures._save import figure_bytes

    figs = {}
    images = {}
    for name, (caption, fig) in _figures(a, g, ws).items():
        step(f"figure {name}")
        png = figure_bytes(fig, "png")
        figs[name] = atomic_write_bytes(out / "figures" / f"{name}.png", png)
        atomic_write_bytes(out / "figures" / f"{name}.svg", figure_bytes(fig, "svg"))
        images[name] = {"caption": caption, "src": "data:image/png;base64,"
                        + base64.b64encode(png).decode("ascii")}
    doc["figures"] = {k: f"figures/{k}.png" for k in figs}
    step("report")
    results = atomic_write_text(out / "results.json",
                                json.dumps(doc, indent=2, allow_nan=False) + "\n")
    env = Environment(loader=PackageLoader("kinverify", "templates"), autoescape=True,
                      undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.filters["f"] = _fmt
    env.filters["p"] = _p
    env.filters["sentence"] = lambda t: t[:1].upper() + t[1:]
    env.filters["pct"] = lambda v: "-" if v is None else f"{100 * v:.1f} %"
    html = env.get_template("report.html.j2").render(doc=doc, a=doc["analysis"],
                                                     images=images)
    page = atomic_write_text(out / "report.html", html)
    return Report(out, page, results, figs, doc, a)
