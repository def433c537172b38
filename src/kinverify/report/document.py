"""The report's document: every number of the report as plain JSON-ready data.

:func:`results_document` is the content of ``results.json``; the HTML page is rendered from it
(:mod:`.html`) and nothing else, so the page never shows a number the document lacks.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._version import __version__
from ..campaign.prediction import CampaignPoints, Prediction, campaign_points
from ..campaign.records import MeasurementSet
from ..mechanism import (
    Coordinate,
    Mechanism,
    PlanarMechanism,
    PlanarWorkspace,
    as_mechanism,
    display_unit,
)
from ..uncertainty.campaign import CampaignUncertainty
from ..verification.analysis import Analysis
from ..verification.stats.gauge import GaugeResult

if TYPE_CHECKING:
    from ..calibration import Calibration

__all__ = ["analysis_document", "calibration_document", "commands_document",
           "first_observations", "observations_table", "results_document"]


def first_observations(m: MeasurementSet) -> NDArray[np.intp]:
    """Index of each point's first observation, in the order of ``m.points``."""
    g = m.grouping
    return g.order[g.bounds[:-1]]


def observations_table(m: MeasurementSet, error: NDArray[np.float64]) -> str:
    """Every observation as CSV text: point, role, replicate, order, nominal, measured and
    their difference (x, y, z in the campaign's frame, mm) and the 3-D error (mm)."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["point", "role", "replicate", "order", "nominal_x", "nominal_y", "nominal_z",
                "measured_x", "measured_y", "measured_z", "delta_x", "delta_y", "delta_z",
                "error"])
    numbers = np.column_stack([m.nominal, m.measured, m.errors, error])
    for p, r, k, o, row in zip(m.point, m.role, m.replicate.tolist(), m.order.tolist(),
                               numbers.tolist(), strict=True):
        w.writerow([p, r, k, o, *(f"{v:.6f}" for v in row)])
    return buf.getvalue()


def _shown(c: Coordinate, shown: float) -> float | int | None:
    """An input as the report gives it, from its value in its display unit: a whole count as
    an integer, a non-finite value as None."""
    if not math.isfinite(shown):
        return None
    return round(shown) if c.unit == "count" and shown == round(shown) else shown


def commands_document(m: MeasurementSet, mech: Mechanism,
                      points: CampaignPoints | None = None) -> dict[str, Any]:
    """What to command to reach each nominal point (the inverse kinematics of the campaign's
    points, :func:`~kinverify.campaign.prediction.campaign_points`, computed once per campaign:
    ``points`` when the caller has them; then what the controller can command): inputs in
    their units at the user's edge (whole counts, degrees), and the mechanism's other
    coordinates of each posture."""
    mech = as_mechanism(mech)
    points = campaign_points(m, mech) if points is None else points
    if points.inputs is None or points.reached is None:  # a frame the device lacks: noted
        return {"frame": m.frame, "inputs": [], "details": [], "points": []}
    reached = points.reached[:, None]
    with np.errstate(invalid="ignore"):
        q = np.where(reached, mech.command(np.where(reached, points.inputs, 0.0)), np.nan)
    ok = points.reached & mech.forward(q)[1]
    details = mech.posture_details(np.where(ok[:, None], q, np.nan))
    # every column converted once (not a numpy scalar per cell)
    inputs = [[_shown(c, v) for v in c.to_display(q[:, i]).tolist()]
              for i, c in enumerate(mech.inputs)]
    extra = {key: [v if math.isfinite(v) else None for v in np.asarray(values, float).tolist()]
             for key, (values, _, _) in details.items()}
    rows = []
    for k, (name, good) in enumerate(zip(m.points, ok.tolist(), strict=True)):
        row: dict[str, Any] = {"point": name, "reachable": good, "inputs": {
            c.name: inputs[i][k] if good else None for i, c in enumerate(mech.inputs)}}
        for key, values in extra.items():
            row[key] = values[k] if good else None
        rows.append(row)
    return {"frame": m.frame,
            "inputs": [{"name": c.name, "unit": c.display_unit} for c in mech.inputs],
            "details": [{"key": key, "unit": unit, "label": label}
                        for key, (_, unit, label) in details.items()],
            "points": rows}


def device_notes(m: MeasurementSet, mech: Mechanism) -> list[str]:
    """What does not fit between a campaign and the device it is verified against: a frame the
    device lacks, points off its plane, points it cannot reach."""
    mech = as_mechanism(mech)
    notes = []
    if m.frame not in mech.frames:
        notes.append(f"the campaign's frame {m.frame!r} is not one of this device's "
                     f"({', '.join(mech.frames)}): its points are not commanded")
    if not isinstance(mech, PlanarMechanism):
        return notes
    normal = "xyz"[mech.normal_axis]
    spread = float(np.ptp(m.nominal[:, mech.normal_axis])) if len(m) else 0.0
    if spread > 1e-6:
        a, b = mech.output_names
        notes.append(f"the campaign's nominal points leave this device's {a}-{b} plane (their "
                     f"{normal} spans {spread:.3f} mm): is `device` the campaign's device?")
    return notes


def analysis_document(a: Analysis, prediction: Prediction | None,
                      calibrated_frame: dict[str, Any] | None = None) -> dict[str, Any]:
    """The analysis as JSON (the document of ``kinverify analyze --json``), with
    ``nominal_from``: whether its nominal points are the device's prediction from the
    commanded inputs or the file's nominal columns, and ``calibrated_frame``: the errors in the
    device's calibrated measuring frame (:mod:`kinverify.verification.calibrated_frame`)."""
    nominal_from = (prediction.as_dict() if prediction is not None else
                    {"source": "file", "note": "nominal points: the file's nominal columns",
                     "planned_difference_mm": None})
    return a.as_dict() | {"nominal_from": nominal_from,
                          "data_notes": list(a.measurements.notes),
                          "calibrated_frame": calibrated_frame}


def results_document(a: Analysis, mech: Mechanism, ws: PlanarWorkspace | None,
                     gauge: GaugeResult | None, *, data_label: str, gauge_label: str | None,
                     device_label: str, prediction: Prediction | None = None,
                     calibration: Calibration | None = None,
                     uncertainty: CampaignUncertainty | None = None,
                     calibrated_frame: dict[str, Any] | None = None,
                     points: CampaignPoints | None = None) -> dict[str, Any]:
    """Every number of the report, JSON-ready (``prediction``: where the nominal points the
    analysis used come from; ``calibrated_frame``: the errors in the device's calibrated
    frame, also in the summary without the per-observation list; see
    :func:`analysis_document`; ``points``: the campaign's points, computed once)."""
    mech = as_mechanism(mech)
    analysis = analysis_document(a, prediction, calibrated_frame)
    wp, wr, we = a.worst
    summary = {
        "largest_error": {"error": we, "point": wp, "replicate": wr},
        "mean_error": a.error_stats.mean,
        "significant": a.significant_terms(),
        "frame_share": a.registration.explained_share if a.registration else None,
        "residual_rms_after_frame_fit": (float(np.sqrt(np.mean(a.registration.after**2)))
                                         if a.registration else None),
        "tolerance_bound": None if a.tolerance is None else a.tolerance.bound,
        "calibrated_frame": (None if calibrated_frame is None else
                             {k: v for k, v in calibrated_frame.items() if k != "errors"}),
    }
    return {
        "kinverify": __version__,
        "commands": commands_document(a.measurements, mech, points),
        "device_notes": device_notes(a.measurements, mech),
        "data_notes": list(a.measurements.notes),
        "inputs": {"data": data_label, "gauge": gauge_label, "device": device_label},
        "summary": summary,
        "device": mech.describe(),
        "workspace": ws.as_dict() if ws is not None else None,
        "gauge": gauge.as_dict() if gauge is not None else None,
        "analysis": analysis,
        "calibration": calibration_document(calibration) if calibration is not None else None,
        "uncertainty": uncertainty.as_dict() if uncertainty is not None else None,
    }


def calibration_document(cal: Calibration) -> dict[str, Any]:
    """A calibration for the report: ``calibrate --json``'s document, with each parameter's
    values also in its unit at the user's edge (``display``: degrees for angles)."""
    doc = cal.as_dict()
    for p in doc["parameters"].values():
        unit, factor = display_unit(p["unit"])
        p["display"] = {"unit": unit} | {
            k: (None if p[k] is None else p[k] * factor)
            for k in ("nominal", "estimate", "change", "std_error")}
    return doc
