"""The guided measuring session, without its terminal: the next planned observation, the
checks of a reading, and its commit.

A reading is three numbers, x y z (mm, the campaign's frame), separated by spaces or commas.
It is checked before it is committed: three finite numbers within +/- :data:`MAX_COORDINATE`
mm, and plausible against the prediction (the planned nominal point): farther than
``gross_mm`` from it is a *gross error*, not committed; the session asks for a repeat. A
repeat that agrees with the gross reading to within ``repeat_mm`` confirms it (committed, with
a note saying so: a real large error); one that does not replaces it and is checked again.
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Literal

import numpy as np
from sqlalchemy import Engine

from ...errors import StoreError
from .ledger import PlannedObservation, next_unmeasured, record

__all__ = ["MAX_COORDINATE", "MeasuringSession", "Outcome", "parse_reading"]

#: A coordinate beyond +/- this many mm is no measurement of a deboning line's device.
MAX_COORDINATE = 1e5


def parse_reading(text: str) -> tuple[float, float, float]:
    """Three coordinates from ``"x y z"`` or ``"x, y, z"`` (mm).

    Raises
    ------
    StoreError
        Not three numbers, not finite, or out of range; naming the value.
    """
    cells = [c for c in re.split(r"[\s,;]+", text.strip()) if c]
    if len(cells) != 3:
        raise StoreError(f"a reading is three numbers x y z (mm), got {len(cells)}: "
                         f"{text.strip()[:60]!r}")
    out: list[float] = []
    for axis, cell in zip("xyz", cells, strict=True):
        try:
            v = float(cell)
        except ValueError:
            raise StoreError(f"{axis} = {cell[:40]!r} is not a number") from None
        if not math.isfinite(v):
            raise StoreError(f"{axis} = {cell} is not a finite number")
        if abs(v) > MAX_COORDINATE:
            raise StoreError(f"{axis} = {v:g} mm is out of range (|{axis}| <= "
                             f"{MAX_COORDINATE:g} mm)")
        out.append(v)
    return out[0], out[1], out[2]


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What became of a reading: ``committed`` (``observation_id``), ``invalid`` (not a
    reading: say it again), ``gross`` (a repeat is asked for)."""

    kind: Literal["committed", "invalid", "gross"]
    message: str
    observation_id: int | None = None
    deviation: float | None = None


class MeasuringSession:
    """Offer readings one at a time; each valid one is committed at once (one transaction).

    Parameters
    ----------
    engine : Engine
        The open store.
    campaign_id : int
    operator, instrument : str or None
        Recorded with every observation.
    serial : str
        The instrument's serial number (its record is the name and serial together).
    gross_mm : float
        A reading farther than this from the prediction is a gross error.
    repeat_mm : float
        A repeat within this of a gross reading confirms it.
    """

    def __init__(self, engine: Engine, campaign_id: int, *, operator: str | None = None,
                 instrument: str | None = None, gross_mm: float = 5.0,
                 repeat_mm: float = 0.5, serial: str = "") -> None:
        for name, v in (("gross_mm", gross_mm), ("repeat_mm", repeat_mm)):
            if not (math.isfinite(v) and v > 0):
                raise StoreError(f"{name} must be a positive length, got {v}")
        self.engine = engine
        self.campaign_id = campaign_id
        self.operator = operator
        self.instrument = instrument
        self.serial = serial
        self.gross_mm = gross_mm
        self.repeat_mm = repeat_mm
        self._pending: tuple[float, float, float] | None = None
        self.current: PlannedObservation | None = next_unmeasured(engine, campaign_id)

    @property
    def awaiting_repeat(self) -> bool:
        """A gross reading waits for its repeat."""
        return self._pending is not None

    def offer(self, text: str) -> Outcome:
        """Check a reading of :attr:`current` and commit it, or say why not."""
        if self.current is None:
            raise StoreError(f"campaign {self.campaign_id} is measured completely")
        try:
            xyz = parse_reading(text)
        except StoreError as e:
            return Outcome("invalid", str(e))
        dev = float(np.linalg.norm(np.subtract(xyz, self.current.nominal)))
        note = ""
        if dev > self.gross_mm:
            first = self._pending
            if first is None or float(np.linalg.norm(np.subtract(xyz, first))) > self.repeat_mm:
                self._pending = xyz
                return Outcome("gross", f"{dev:.3f} mm from the prediction (more than "
                                        f"{self.gross_mm:g} mm): a gross error? measure it "
                                        "again", deviation=dev)
            note = (f"gross: {dev:.3f} mm from the prediction, confirmed by a repeat within "
                    f"{self.repeat_mm:g} mm")
        oid = record(self.engine, self.current.id, xyz, operator=self.operator,
                     instrument=self.instrument, note=note, serial=self.serial)
        self._pending = None
        done = self.current
        self.current = next_unmeasured(self.engine, self.campaign_id)
        return Outcome("committed", f"observation {done.run_order} committed"
                       + (f" ({note})" if note else ""), observation_id=oid, deviation=dev)
