"""Device files of every mechanism: ``kinverify.load_mechanism(path) -> Mechanism``.

A device file names its mechanism in ``[mechanism] kind = "..."``; without that table it is
the joint cutter's (so every earlier file still reads). Each kind's sections are read and
written by its own module (:mod:`kinverify.joint_cutter.device_file`,
:mod:`kinverify.five_bar.device_file`); the whole file reads and writes back:
``device_file_text(load_mechanism(f))`` gives every section and value of ``f`` again.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from . import _toml
from ._io import atomic_write_text, read_input
from .errors import DeviceFileError, InvalidInputError
from .five_bar import device_file as five_bar_file
from .joint_cutter import device_file as joint_cutter_file
from .joint_cutter.geometry import DEFAULT_DEVICE_FILE
from .measuring_frame import FRAME_COMMENT, FRAME_TABLE
from .mechanism import PlanarMechanism

__all__ = ["KINDS", "device_file_text", "device_sha256", "device_source_text", "load_mechanism",
           "mechanism_from_document", "mechanism_from_text", "write_device_file"]

#: Mechanism kinds a device file may name, and the module that reads and writes each.
KINDS: dict[str, Any] = {joint_cutter_file.KIND: joint_cutter_file,
                         five_bar_file.KIND: five_bar_file}


def mechanism_from_document(doc: dict[str, Any], source: str) -> PlanarMechanism:
    """The mechanism of a parsed device file, by its ``[mechanism] kind``.

    Raises
    ------
    DeviceFileError
        An unknown kind, or any fault of the kind's own sections.
    """
    table = _toml.table(doc, "mechanism", source)
    kind = table.get("kind", joint_cutter_file.KIND)
    if not isinstance(kind, str) or kind not in KINDS:
        raise DeviceFileError(f"unknown mechanism (known: {', '.join(KINDS)})",
                              key="mechanism.kind", value=kind, source=source)
    mechanism: PlanarMechanism = KINDS[kind].from_document(doc, source)
    if "uncertainty" in doc:
        mechanism = mechanism.with_uncertainty_table(_uncertainty_table(doc["uncertainty"],
                                                                        mechanism, source))
    if "acceptance" in doc:
        mechanism = mechanism.with_acceptance_table(_acceptance_table(doc["acceptance"], source))
    mechanism.calibrated_frame  # noqa: B018 -- its campaign frame must be one of the device's
    return mechanism


def _acceptance_table(value: Any, source: str) -> dict[str, Any]:
    """The ``[acceptance]`` table, checked."""
    from .verification.acceptance import Acceptance

    if not isinstance(value, dict):
        raise DeviceFileError("must be a table, e.g. max_position_error_mm = 2.5",
                              key="acceptance", value=value, source=source)
    try:
        Acceptance.from_table(value, source)
    except InvalidInputError as e:
        text = str(e)
        key, _, detail = text.partition(": ") if text.startswith("acceptance") else (
            "acceptance", "", text)
        raise DeviceFileError(detail, key=key, value=value.get(key.split(".", 1)[-1]),
                              source=source) from None
    return dict(value)


def _uncertainty_table(value: Any, mechanism: PlanarMechanism,
                       source: str) -> dict[str, dict[str, Any]]:
    """The ``[uncertainty]`` table, checked by building the budget it declares."""
    from .uncertainty.position import position_budget
    from .uncertainty.table import apply_table

    if not isinstance(value, dict) or not all(isinstance(v, dict) for v in value.values()):
        raise DeviceFileError("must be a table of inline tables, e.g. R = { u = 0.02 }",
                              key="uncertainty", value=value, source=source)
    try:
        apply_table(position_budget(mechanism), mechanism, value)
    except InvalidInputError as e:
        text = str(e)
        if text.startswith("uncertainty."):
            key, _, detail = text.partition(": ")
        else:
            key = f"uncertainty.{e.name}" if e.name in value else "uncertainty"
            detail = text
        raise DeviceFileError(detail, key=key, value=value.get(key.split(".", 1)[-1]),
                              source=source) from None
    return value


def load_mechanism(path: str | Path | None = None) -> PlanarMechanism:
    """Read a device file of any kind; with no path, the built-in joint cutter.

    Raises
    ------
    DeviceFileError
        Naming the file, the key and the value.
    """
    doc, source = _toml.read_document(path, DEFAULT_DEVICE_FILE)
    return mechanism_from_document(doc, source)


def mechanism_from_text(text: str, source: str) -> PlanarMechanism:
    """The mechanism of a device file's text (e.g. as a campaign store keeps it).

    Raises
    ------
    DeviceFileError
        Not TOML, or any fault of its sections; naming ``source``.
    """
    import tomllib

    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise DeviceFileError(f"not a TOML file: {e}", key="", value=None,
                              source=source) from None
    return mechanism_from_document(doc, source)


def device_sha256(text: str) -> str:
    """The SHA-256 of a device file's text (UTF-8): how stores and reports name a device."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def device_source_text(path: str | Path | None) -> str:
    """The text a device file holds as the user gave it (read as UTF-8), or, with no path,
    the built-in device's; what a campaign store records and hashes."""
    if path is None:
        return device_file_text(load_mechanism(None))
    try:
        return read_input(path).decode("utf-8")
    except UnicodeDecodeError as e:
        raise DeviceFileError(f"not UTF-8 text (byte {e.start})", key="", value=None,
                              source=str(path)) from None
    except OSError as e:
        raise DeviceFileError(f"cannot read it: {e.strerror or e}", key="", value=None,
                              source=str(path)) from None


def device_file_text(mechanism: PlanarMechanism, *, header: str = "",
                     comments: dict[str, str] | None = None) -> str:
    """The device file of a mechanism, every section it holds (``header`` as comment lines;
    ``comments``: more of them, by table or dotted key)."""
    module = KINDS.get(mechanism.kind)
    if module is None:
        raise DeviceFileError(f"no device file format for kind {mechanism.kind!r}", key="",
                              value=None, source=repr(mechanism))
    doc, notes = module.to_document(mechanism)
    if mechanism.acceptance_table:
        doc["acceptance"] = mechanism.acceptance_table
        notes["acceptance"] = ("the limits kinverify verify judges the device by, mm "
                                  "(max_position_error_mm; optional ap_mm, rp_mm per point)")
    if mechanism.uncertainty_table:
        doc["uncertainty"] = mechanism.uncertainty_table
        notes["uncertainty"] = ("inputs of the uncertainty budget beyond the tolerances "
                                   "(units at the user's edge)")
    if "calibration" in doc:  # the provenance stays last
        doc["calibration"] = doc.pop("calibration")
        if FRAME_TABLE in doc["calibration"]:  # its sub-table last of all
            doc["calibration"][FRAME_TABLE] = doc["calibration"].pop(FRAME_TABLE)
            notes[f"calibration.{FRAME_TABLE}"] = FRAME_COMMENT
    return _toml.dumps(doc, notes | (comments or {}), header=header)


def write_device_file(mechanism: PlanarMechanism, path: str | Path, *,
                      header: str = "") -> Path:
    """Write a mechanism's device file, atomically."""
    return atomic_write_text(path, device_file_text(mechanism, header=header))
