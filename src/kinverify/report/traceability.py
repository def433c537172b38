"""A report's traceability: the SHA-256 of every input, the kinverify version and the date
(``results.json``'s ``traceability``), whether the inputs came as files, from a campaign
store or in memory."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .._version import __version__
from ..device import Device
from ..mechanism import Mechanism

__all__ = ["traceability"]


def traceability(data: str | os.PathLike[str] | Any | None,
                 gauge: str | os.PathLike[str] | None,
                 device: str | os.PathLike[str] | Device | Mechanism | None,
                 date: str | None = None,
                 device_sha256: str | None = None, record: Any = None, *,
                 date_name: str = "the date argument") -> dict[str, Any]:
    """SHA-256 of every input (full), the kinverify version and the date with whence it came.

    Parameters
    ----------
    data : path, None or object
        The campaign's file; None: the embedded example (its file's hash); anything else (a
        campaign given in memory): no file, no hash, and the document says so.
    gauge : path, optional
    device : path, Device, Mechanism or None
        The device file (its text's hash, as the user gave it), a device (its
        :attr:`~kinverify.device.Device.sha256`: its file's text), a mechanism given in memory
        (the hash of the device file kinverify writes for it), or None (the built-in one's).
    date : str, optional
        ``YYYY-MM-DD``; else SOURCE_DATE_EPOCH's day, else the day of a store's last
        measurement, else none.
    device_sha256 : str, optional
        The device's hash when known already (a store's device version).
    record : CampaignRecord, optional
        A store's campaign: its data's hash is its export's.
    date_name : str
        How the caller names ``date`` (``date_from`` when it gave one: ``--date`` on the
        command line).
    """
    from ..calibration.export import calibration_date, sha256_of
    from ..device_file import device_sha256 as text_sha256
    from ..device_file import device_source_text
    from ..examples import COORDINATES_FILE, example_path

    day: str | None = None
    day_from: str | None = None
    if date is not None or "SOURCE_DATE_EPOCH" in os.environ:
        day = calibration_date(date)
        day_from = date_name if date is not None else "SOURCE_DATE_EPOCH"
    elif record is not None and record.last_day is not None:
        day, day_from = record.last_day, "the last measurement's day (UTC)"
    if device_sha256 is None and isinstance(device, Device):
        device_sha256 = (device.sha256 if device.text else
                         text_sha256(_mechanism_text(device.mechanism)))
    if device_sha256 is None and not isinstance(device, Device):
        device_sha256 = text_sha256(
            device_source_text(None if device is None else Path(device))
            if device is None or isinstance(device, str | os.PathLike) else
            _mechanism_text(device))
    in_memory = data is not None and not isinstance(data, str | os.PathLike)
    files: dict[str, str | None] = {
        "data": record.data_sha256 if record is not None else None if in_memory else sha256_of(
            Path(data) if data is not None else example_path(COORDINATES_FILE))}
    files["gauge"] = sha256_of(Path(gauge)) if gauge is not None else None
    files["device"] = device_sha256
    return {"kinverify": __version__, "date": day, "date_from": day_from,
            "data_sha256_of": ("the campaign's export (kinverify campaign export)"
                               if record is not None else
                               "no file: the campaign was given in memory" if in_memory else
                               "the data file"),
            "sha256": files}


def _mechanism_text(mech: Mechanism) -> str:
    """What names a mechanism given as an object: its device file, or, for a kind with no
    device-file format, its ``describe()`` as sorted JSON."""
    import json

    from ..device_file import device_file_text
    from ..errors import DeviceFileError

    try:
        return device_file_text(mech)  # type: ignore[arg-type]
    except DeviceFileError:
        return json.dumps(mech.describe(), sort_keys=True, default=str)
