"""A stored campaign's whole record, as a report states it (ISO/IEC 17025 7.8): who measured,
with what (name, serial, certificate, standard uncertainty), when (every observation's time,
UTC), under what conditions (temperature, notes), on which device version and plan, and what
was corrected and why.

:func:`campaign_record` reads it in one transaction; :meth:`CampaignRecord.as_dict` is
``results.json``'s ``record``. The data's SHA-256 is that of the CSV ``kinverify campaign
export`` writes for the same store state (:func:`.export.export_csv`): anyone can re-export
the campaign and check it.
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import Any

from sqlalchemy import Engine, select

from .ledger import CampaignInfo, campaign_info
from .schema import instruments, observations, operators, planned

__all__ = ["CampaignRecord", "InstrumentRecord", "ObservationRecord", "campaign_record"]


@dataclasses.dataclass(frozen=True)
class InstrumentRecord:
    """A measuring instrument as the store knows it (``u``: its standard uncertainty per
    coordinate, mm, if recorded)."""

    name: str
    serial: str
    certificate: str
    u: float | None
    observations: int

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "serial": self.serial, "certificate": self.certificate,
                "standard_uncertainty_mm": self.u, "observations": self.observations}


@dataclasses.dataclass(frozen=True)
class ObservationRecord:
    """One measurement (current or superseded): when (UTC, ISO 8601), by whom, with what."""

    run_order: int
    point: str
    replicate: int
    measured: tuple[float, float, float]
    measured_at: str
    operator: str | None
    instrument: str | None
    serial: str | None
    note: str
    reason: str | None
    current: bool

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self) | {"measured": list(self.measured)}


@dataclasses.dataclass(frozen=True)
class CampaignRecord:
    """A stored campaign's record (see the module)."""

    info: CampaignInfo
    observations: tuple[ObservationRecord, ...]   # every measurement, run order, then time
    instruments: tuple[InstrumentRecord, ...]
    data_sha256: str

    @property
    def current(self) -> tuple[ObservationRecord, ...]:
        """The observations the report uses (corrections applied), in run order."""
        return tuple(o for o in self.observations if o.current)

    @property
    def corrections(self) -> tuple[ObservationRecord, ...]:
        """The measurements that supersede another, with their reason."""
        return tuple(o for o in self.observations if o.reason is not None)

    @property
    def measured_from(self) -> str | None:
        """The first measurement's time (UTC, ISO 8601)."""
        return min((o.measured_at for o in self.observations), default=None)

    @property
    def measured_to(self) -> str | None:
        """The last measurement's time, corrections apart (UTC, ISO 8601)."""
        return max((o.measured_at for o in self.observations if o.reason is None),
                   default=None)

    @property
    def corrected_to(self) -> str | None:
        """The last correction's time (UTC, ISO 8601), or None without one."""
        return max((o.measured_at for o in self.corrections), default=None)

    @property
    def last_day(self) -> str | None:
        """The UTC day (YYYY-MM-DD) of the last measurement, a correction included: the
        report's date by default."""
        last = max(filter(None, (self.measured_to, self.corrected_to)), default=None)
        return None if last is None else last[:10]

    @property
    def operators(self) -> dict[str, int]:
        """Each operator's name -> observations (current) measured; ``-`` for none named."""
        out: dict[str, int] = {}
        for o in self.current:
            out[o.operator or "-"] = out.get(o.operator or "-", 0) + 1
        return out

    @property
    def instrument_sigma(self) -> float | None:
        """The largest standard uncertainty recorded for the instruments of the current
        observations, mm, when every one of them has an instrument with one (else None)."""
        if not self.current or any(o.instrument is None for o in self.current):
            return None
        by = {(i.name, i.serial): i.u for i in self.instruments}
        us = [by.get((o.instrument or "", o.serial or "")) for o in self.current]
        return None if any(u is None for u in us) else max(u for u in us if u is not None)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (``results.json``'s ``record``)."""
        return {
            "campaign": self.info.as_dict(),
            "measured_from": self.measured_from, "measured_to": self.measured_to,
            "corrected_to": self.corrected_to,
            "operators": self.operators,
            "instruments": [i.as_dict() for i in self.instruments],
            "instrument_sigma": self.instrument_sigma,
            "data_sha256": self.data_sha256,
            "observations": [o.as_dict() for o in self.current],
            "corrections": [o.as_dict() for o in self.corrections],
            "superseded": [o.as_dict() for o in self.observations if not o.current],
        }


def campaign_record(engine: Engine, campaign_id: int, export_text: str) -> CampaignRecord:
    """The campaign's record; ``export_text`` is its export (:func:`.export.export_csv`),
    whose SHA-256 identifies the data.

    Raises
    ------
    StoreError
        No campaign of that id.
    """
    info = campaign_info(engine, campaign_id)
    with engine.connect() as conn:
        rows = conn.execute(
            select(planned.c.run_order, planned.c.point, planned.c.replicate,
                   observations.c.id, observations.c.supersedes_id,
                   observations.c.measured_x, observations.c.measured_y,
                   observations.c.measured_z, observations.c.measured_at,
                   observations.c.note, observations.c.reason,
                   operators.c.name.label("operator"), instruments.c.name.label("instrument"),
                   instruments.c.serial, instruments.c.certificate,
                   instruments.c.standard_uncertainty_mm)
            .join(planned, observations.c.planned_id == planned.c.id)
            .outerjoin(operators, observations.c.operator_id == operators.c.id)
            .outerjoin(instruments, observations.c.instrument_id == instruments.c.id)
            .where(planned.c.campaign_id == campaign_id)
            .order_by(planned.c.run_order, observations.c.measured_at, observations.c.id)
        ).mappings().all()
    superseded = {int(r["supersedes_id"]) for r in rows if r["supersedes_id"] is not None}
    obs = []
    used: dict[tuple[str, str], list[Any]] = {}
    for r in rows:
        current = int(r["id"]) not in superseded
        obs.append(ObservationRecord(
            int(r["run_order"]), r["point"], int(r["replicate"]),
            (float(r["measured_x"]), float(r["measured_y"]), float(r["measured_z"])),
            r["measured_at"], r["operator"], r["instrument"],
            None if r["instrument"] is None else r["serial"], r["note"] or "", r["reason"],
            current))
        if r["instrument"] is not None:
            key = (r["instrument"], r["serial"])
            entry = used.setdefault(key, [r["certificate"], r["standard_uncertainty_mm"], 0])
            entry[2] += int(current)
    kit = tuple(InstrumentRecord(name, serial, cert, None if u is None else float(u), n)
                for (name, serial), (cert, u, n) in sorted(used.items()))
    return CampaignRecord(info, tuple(obs), kit,
                          hashlib.sha256(export_text.encode("utf-8")).hexdigest())
