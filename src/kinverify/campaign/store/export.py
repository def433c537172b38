"""A stored campaign as the measurement CSV of docs/measurements.md: what ``verify``,
``analyze`` and ``calibrate`` read. Byte-identical for the same store state (no time of
export in it; numbers in their shortest exact form)."""

from __future__ import annotations

import csv
import io

from sqlalchemy import Engine, func, select

from ...mechanism import MechanismBase
from ..files import input_cell
from .ledger import campaign_info, current_observations, planned_observations
from .schema import observations, planned

__all__ = ["export_csv"]


def export_csv(engine: Engine, campaign_id: int, mech: MechanismBase) -> tuple[str, int, int]:
    """The campaign's measured observations (current values, corrections applied) as CSV
    text, in run order; with the number exported and the number still unmeasured."""
    info = campaign_info(engine, campaign_id)
    rows = planned_observations(engine, campaign_id)
    current = current_observations(engine, campaign_id)
    with engine.connect() as conn:
        corrections = conn.execute(
            select(func.count()).select_from(observations.join(
                planned, observations.c.planned_id == planned.c.id))
            .where(planned.c.campaign_id == campaign_id,
                   observations.c.supersedes_id.is_not(None))).scalar_one()
    buf = io.StringIO()
    seed = "" if info.seed is None else f", seed {info.seed}"
    buf.write(f"# kinverify campaign {info.id}: {info.design}{seed}; device {info.device_name} "
              f"(sha256 {info.device_sha256[:16]}); started {info.created_at}\n")
    buf.write(f"# measured {len(current)} of {len(rows)} planned observations; "
              f"{corrections} correction(s) applied (the store keeps every value)\n")
    out = csv.writer(buf, lineterminator="\n")
    columns = mech.inputs if tuple(c.name for c in mech.inputs) == info.input_names else ()
    out.writerow(["run_order", "point", "role", "replicate", "nominal_x", "nominal_y",
                  "nominal_z", *(c.name for c in columns), "measured_x", "measured_y",
                  "measured_z", "frame", "description"])
    for r in rows:
        o = current.get(r.id)
        if o is None:
            continue
        out.writerow([r.run_order, r.point, r.role, r.replicate,
                      *(repr(float(v)) for v in r.nominal),
                      *(input_cell(c, r.inputs[i]) for i, c in enumerate(columns)),
                      *(repr(float(v)) for v in o.measured), info.frame, r.description])
    return buf.getvalue(), len(current), len(rows) - len(current)
