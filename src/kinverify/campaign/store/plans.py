"""A plan for the store, from a plan file: every planned point reachable, its commanded inputs
known (the file's, or the inverse kinematics of its nominal point)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import DatasetError, UnreachableError
from ...mechanism import MechanismBase
from ..files import load_measurements
from ..records import Plan

__all__ = ["PLAN_GAP_MM", "load_plan"]

#: The largest distance, mm, between a plan's nominal point and its commanded inputs'
#: prediction (a plan file writes the nominal to 4 decimals).
PLAN_GAP_MM = 0.01


def load_plan(path: str | Path, mech: MechanismBase) -> Plan:
    """Read a plan CSV (the measurement schema, measured cells empty; ``kinverify design``
    writes one) for ``mech``.

    The commanded inputs are the file's columns (``e1, e2`` / ``q1, q2``) when present, else
    the inverse kinematics of the nominal points (mm, the file's frame) with the nominal
    parameters.

    Raises
    ------
    DatasetError
        A malformed file, a row already measured, a frame the device does not have, or a
        point (or commanded input) out of the device's workspace, naming the line.
    """
    m = load_measurements(path, inputs=mech.inputs, unmeasured=True)
    done = np.isfinite(m.measured).all(axis=1)
    if done.any():
        k = int(np.argmax(done))
        raise DatasetError("a plan's measured cells are empty: this row is measured already "
                           "(verify or calibrate a measured file directly)", path=m.source,
                           line=m.lines[k] if m.lines else None, column="measured_x")
    if m.frame not in mech.frames:
        raise DatasetError(f"frame {m.frame!r} is not one of the device's "
                           f"({', '.join(mech.frames)})", path=m.source, column="frame")
    order = m.order
    if (order < 1).any():
        k = int(np.argmax(order < 1))
        raise DatasetError(f"run_order {int(order[k])}: a run order is a whole number >= 1",
                           path=m.source, line=m.lines[k] if m.lines else None,
                           column="run_order")
    given = m.inputs is not None and np.isfinite(m.inputs).all()
    if given:
        q = np.asarray(m.inputs, dtype=np.float64)
        for i, c in enumerate(mech.inputs):
            frac = (c.unit == "count") & (q[:, i] != np.round(q[:, i]))
            if frac.any():
                k = int(np.argmax(frac))
                raise DatasetError(f"{c.name} = {q[k, i]:g}: an encoder is commanded in whole "
                                   "counts", path=m.source,
                                   line=m.lines[k] if m.lines else None, column=c.name)
        _, ok = mech.forward(q)
        bad = ~ok
    else:
        q, ok = mech.solve_inputs(mech.to_device(mech.project(m.nominal), m.frame))
        bad = ~ok
    if bad.any():
        k = int(np.argmax(bad))
        try:
            if m.inputs is not None and np.isfinite(m.inputs).all():
                mech.checked_forward(q[k])
            else:
                mech.checked_inverse(mech.project(m.nominal[k]), m.frame)
            detail = "the linkage cannot be assembled there"
        except UnreachableError as e:
            detail = str(e)
        raise DatasetError(f"point {m.point[k]} is out of the device's workspace: {detail}",
                           path=m.source, line=m.lines[k] if m.lines else None,
                           column="nominal_x")
    if given:   # the nominal columns must be where these inputs put the point
        placed, _ = mech.forward(q)
        predicted = mech.embed(placed - mech.frame_origin(m.frame))
        gap = np.linalg.norm(predicted - m.nominal, axis=1)
        if (gap > PLAN_GAP_MM).any():
            k = int(np.argmax(gap))
            raise DatasetError(f"point {m.point[k]}: the nominal point is {gap[k]:.3f} mm from "
                               f"where its commanded inputs put it ({m.frame} frame; more than "
                               f"{PLAN_GAP_MM:g} mm): a plan of another device, or another "
                               "frame?", path=m.source, line=m.lines[k] if m.lines else None,
                               column="nominal_x")
    levels: dict[str, tuple[float, float]] = {}
    return Plan(run_order=m.order, point=m.point, role=m.role, description=m.description,
                replicate=m.replicate, nominal=m.nominal, inputs=q,
                input_columns=tuple(mech.inputs), levels=levels, frame=m.frame,
                seed=None, kind=f"plan file {Path(path).name}")
