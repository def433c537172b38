"""The measuring frame a calibration estimated, as a corrected device file carries it.

``kinverify calibrate`` estimates, with the parameters, the rigid motion from the campaign's
frame to the measuring instrument's (:mod:`kinverify.calibration.problem`)::

    measured = R p + t,    R = Rz(rz) Ry(ry) Rx(rx)  (fixed-axis x-y-z, scipy's extrinsic "xyz")

with ``p`` the device's point in the campaign's frame (embedded in 3-D, mm), ``t`` in mm. The
corrected device file keeps it as a named frame, the ``[calibration.frame]`` table::

    [calibration.frame]
    name = "calibrated"            # how verify and analyze name the errors in it
    campaign_frame = "home"        # the campaign frame it maps (a frame of the device)
    rotation_deg = [rx, ry, rz]    # degrees, fixed-axis x-y-z
    translation_mm = [tx, ty, tz]
    rotation_std_deg = [...]       # optional: the estimates' standard uncertainties
    translation_std_mm = [...]

``verify`` and ``analyze`` then show, beside the errors as measured, the errors of the measured
points mapped back through it, ``R^T (measured - t)``, in the campaign's frame: what the device
owes once the instrument's placement, as the calibration found it, is taken out. It is the
instrument's frame, not the device's: it holds while the instrument and the work object stay
where they were for the calibration's campaign.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DeviceFileError

__all__ = ["FRAME_COMMENT", "FRAME_TABLE", "MeasuringFrame"]

#: The key of the ``[calibration]`` table that holds the measuring frame.
FRAME_TABLE = "frame"
#: The comment a device file gives that table.
FRAME_COMMENT = ("the measuring frame calibrate estimated: measured = R p + t, p in the "
                 "campaign frame, R = Rz Ry Rx (degrees), t mm")

_KEYS = ("name", "campaign_frame", "rotation_deg", "translation_mm", "rotation_std_deg",
         "translation_std_mm")


@dataclasses.dataclass(frozen=True)
class MeasuringFrame:
    """A measuring instrument's frame relative to a campaign frame of a device.

    Attributes
    ----------
    name : str
        How the frame is named (``calibrated``).
    campaign_frame : str
        The device's frame the campaign's points were given in (``home``, ``device``, ...).
    rotation_deg : (float, float, float)
        rx, ry, rz, degrees, fixed-axis x-y-z: R = Rz(rz) Ry(ry) Rx(rx).
    translation : (float, float, float)
        t, mm, in the instrument's frame.
    rotation_std_deg, translation_std : tuple of float, or None
        The standard uncertainties of the estimates (degrees, mm), when known.
    """

    name: str
    campaign_frame: str
    rotation_deg: tuple[float, float, float]
    translation: tuple[float, float, float]
    rotation_std_deg: tuple[float, float, float] | None = None
    translation_std: tuple[float, float, float] | None = None

    @property
    def rotation(self) -> NDArray[np.float64]:
        """R, shape (3, 3): campaign frame -> instrument."""
        a, b, c = (math.radians(v) for v in self.rotation_deg)
        rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
        ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
        rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
        return np.asarray(rz @ ry @ rx, dtype=np.float64)

    def to_campaign(self, measured: ArrayLike) -> NDArray[np.float64]:
        """Measured points (..., 3), mm in the instrument's frame, mapped into the campaign's
        frame: ``R^T (measured - t)``."""
        p = np.asarray(measured, dtype=np.float64)
        return np.asarray((p - np.asarray(self.translation)) @ self.rotation, dtype=np.float64)

    def from_campaign(self, points: ArrayLike) -> NDArray[np.float64]:
        """Points (..., 3), mm in the campaign's frame, where the instrument sees them:
        ``R p + t``."""
        p = np.asarray(points, dtype=np.float64)
        return np.asarray(p @ self.rotation.T + np.asarray(self.translation), dtype=np.float64)

    def as_table(self) -> dict[str, Any]:
        """The ``[calibration.frame]`` table (numbers as they are: round them before)."""
        table: dict[str, Any] = {"name": self.name, "campaign_frame": self.campaign_frame,
                                 "rotation_deg": list(self.rotation_deg),
                                 "translation_mm": list(self.translation)}
        if self.rotation_std_deg is not None:
            table["rotation_std_deg"] = list(self.rotation_std_deg)
        if self.translation_std is not None:
            table["translation_std_mm"] = list(self.translation_std)
        return table

    @classmethod
    def from_table(cls, table: Any, source: str,
                   frames: Sequence[str] | Mapping[str, Any] | None = None) -> MeasuringFrame:
        """The frame of a ``[calibration.frame]`` table, checked (``frames``: the device's
        frames, one of which ``campaign_frame`` must name).

        Raises
        ------
        DeviceFileError
            Not a table, an unknown or missing key, a value of the wrong kind, naming the key.
        """
        where = f"calibration.{FRAME_TABLE}"
        if not isinstance(table, dict):
            raise DeviceFileError("must be a table [calibration.frame]", key=where, value=table,
                                  source=source)
        for key, value in table.items():
            if key not in _KEYS:
                raise DeviceFileError(f"unknown key (expected one of: {', '.join(_KEYS)})",
                                      key=f"{where}.{key}", value=value, source=source)
        for key in _KEYS[:4]:
            if key not in table:
                raise DeviceFileError("missing key", key=f"{where}.{key}", value=None,
                                      source=source)
        for key in _KEYS[:2]:
            if not isinstance(table[key], str) or not table[key].isidentifier():
                raise DeviceFileError("must be a frame's name (a word)", key=f"{where}.{key}",
                                      value=table[key], source=source)
        if frames is not None and table["name"] in frames:
            raise DeviceFileError(f"must not name one of the device's frames "
                                  f"({', '.join(frames)}): the points it maps are not in that "
                                  "frame (e.g. \"calibrated\")", key=f"{where}.name",
                                  value=table["name"], source=source)
        if frames is not None and table["campaign_frame"] not in frames:
            raise DeviceFileError(f"must be one of the device's frames ({', '.join(frames)})",
                                  key=f"{where}.campaign_frame", value=table["campaign_frame"],
                                  source=source)

        def triple(key: str) -> tuple[float, float, float] | None:
            if key not in table:
                return None
            v = table[key]
            if (not isinstance(v, list) or len(v) != 3
                    or not all(isinstance(x, int | float) and not isinstance(x, bool)
                               and math.isfinite(x) for x in v)):
                raise DeviceFileError("must be three finite numbers [x, y, z]",
                                      key=f"{where}.{key}", value=v, source=source)
            if "_std_" in key and any(x < 0 for x in v):
                raise DeviceFileError("must be >= 0 (standard uncertainties)",
                                      key=f"{where}.{key}", value=v, source=source)
            return float(v[0]), float(v[1]), float(v[2])

        rotation, translation = triple("rotation_deg"), triple("translation_mm")
        assert rotation is not None and translation is not None
        if any(abs(x) > 180.0 for x in rotation):
            raise DeviceFileError("must be angles in degrees within [-180, 180]",
                                  key=f"{where}.rotation_deg", value=table["rotation_deg"],
                                  source=source)
        return cls(table["name"], table["campaign_frame"], rotation, translation,
                   triple("rotation_std_deg"), triple("translation_std_mm"))
