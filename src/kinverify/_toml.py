"""Device files as TOML: reading (with errors that name the file and key), writing, and the
tables every mechanism's file shares.

Shared tables:

- the top-level ``name`` and ``description``, ``[mechanism] kind = "..."`` and the tables
  :data:`GENERIC_SECTIONS` (read by :mod:`kinverify.device_file`, the seam: a kind reads only
  its own sections, :func:`kind_sections`);
- ``[frames]``: named frames as translations of the device frame, ``home = [a, b]`` mm;
- ``[parameters]``: each kinematic parameter's tolerance and whether a calibration may adjust
  it, e.g. ``R = { tolerance = 0.1 }`` (a +/- band), ``L = { uncertainty = 0.05 }`` (a standard
  uncertainty), ``Rc = { tolerance = 0.2, fixed = true }``; values in the parameter's unit at
  the user's edge (degrees for angles);
- ``[calibration]``: where the parameter values come from, written by ``kinverify calibrate
  --out`` (the campaign's SHA-256, the date, the held-out errors, ...), kept as read, and its
  ``[calibration.frame]``: the measuring frame the calibration estimated, a named frame that
  ``verify`` and ``analyze`` apply (:mod:`kinverify.calibration_record`,
  :mod:`kinverify.measuring_frame`).

The writer knows just what device files hold: strings, booleans, numbers, lists of them,
tables, and inline tables for ``[parameters]`` entries. Floats are written with ``repr``, so
lengths read back to the same bits; angles, stored in radians and written in degrees, to 12
significant digits (:func:`degrees`). A calibrated value is rounded before it gets here, by its
uncertainty (:mod:`kinverify.calibration.export`).
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ._io import read_input
from .errors import DeviceFileError, InvalidInputError
from .mechanism import Parameter, ParameterSet, display_unit, frame_name

__all__ = [
    "GENERIC_SECTIONS",
    "TOP_LEVEL",
    "degrees",
    "dumps",
    "frames_from_table",
    "kind_sections",
    "number",
    "pair",
    "parameters_from_table",
    "parameters_table",
    "parse",
    "read_document",
    "read_text",
    "table",
]


def read_text(path: str | Path | None, default: str) -> tuple[str, str]:
    """A device file's text (the packaged ``default`` when ``path`` is None): (text, source).

    Raises
    ------
    DeviceFileError
        Unreadable, or not UTF-8 text; naming the file.
    """
    if path is None:
        data = resources.files("kinverify.data").joinpath(default).read_bytes()
        source = f"<built-in {default}>"
    else:
        source = str(path)
        try:
            data = read_input(path)
        except OSError as e:
            raise DeviceFileError(f"cannot read device file: {e.strerror}", key="", value=None,
                                  source=source) from None
    try:
        return data.decode("utf-8-sig"), source
    except UnicodeDecodeError as e:
        raise DeviceFileError(f"not UTF-8 text (byte {e.start} is {data[e.start]:#04x}); a "
                              "device file is TOML in UTF-8", key="", value=None,
                              source=source) from None


def parse(text: str, source: str) -> dict[str, Any]:
    """The TOML document of a device file's text.

    Raises
    ------
    DeviceFileError
        Not valid TOML, naming ``source``.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise DeviceFileError(f"not valid TOML: {e}", key="", value=None, source=source) from None


def read_document(path: str | Path | None, default: str) -> tuple[dict[str, Any], str]:
    """Parse a device file (the packaged ``default`` when ``path`` is None): (document, source).

    Raises
    ------
    DeviceFileError
        Unreadable, not UTF-8 text, or not valid TOML; naming the file.
    """
    text, source = read_text(path, default)
    return parse(text, source), source


#: The top-level keys of every device file (text), read by the seam.
TOP_LEVEL = ("name", "description")
#: The tables every device file may hold whatever its kind, read by the seam
#: (:mod:`kinverify.device_file`) and checked by their owners.
GENERIC_SECTIONS = ("acceptance", "uncertainty", "calibration")


def kind_sections(doc: Mapping[str, Any], source: str, sections: Sequence[str],
                  mechanism_keys: Sequence[str] = ()) -> dict[str, Any]:
    """The part of a device file its kind reads: the top-level ``name`` and ``description``
    (checked to be text), the kind's own ``sections``, and its keys of the ``[mechanism]``
    table (``mechanism_keys``; ``kind`` is the seam's).

    Raises
    ------
    DeviceFileError
        A key that is neither the seam's nor the kind's (naming those known), a name or a
        description that is not text, a ``[mechanism]`` that is not a table or holds a key
        the kind does not know.
    """
    known = (*TOP_LEVEL, "mechanism", *sections, *GENERIC_SECTIONS)
    for key, value in doc.items():
        if key not in known:
            raise DeviceFileError(f"unknown key (expected one of: {', '.join(known)})", key=key,
                                  value=value, source=source)
    for key in TOP_LEVEL:
        if key in doc and not isinstance(doc[key], str):
            raise DeviceFileError("must be text", key=key, value=doc[key], source=source)
    mechanism = table(doc, "mechanism", source, known=("kind", *mechanism_keys))
    own = {k: doc[k] for k in (*TOP_LEVEL, *sections) if k in doc}
    rest = {k: v for k, v in mechanism.items() if k != "kind"}
    if rest:
        own["mechanism"] = rest
    return own


def table(doc: Mapping[str, Any], key: str, source: str, *,
          known: Sequence[str] | None = None) -> dict[str, Any]:
    """The table ``doc[key]`` ({} when absent), refusing a non-table and unknown keys."""
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise DeviceFileError(f"must be a table [{key}]", key=key, value=value, source=source)
    if known is not None:
        for sub, v in value.items():
            if sub not in known:
                raise DeviceFileError(f"unknown key (expected one of: {', '.join(known)})",
                                      key=f"{key}.{sub}", value=v, source=source)
    return value


def number(value: Any, key: str, source: str, *, minimum: float | None = None,
           open_minimum: bool = False) -> float:
    """A finite number from a file, >= (or >) ``minimum`` when given."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise DeviceFileError("must be a finite number", key=key, value=value, source=source)
    if minimum is not None and (value <= minimum if open_minimum else value < minimum):
        raise DeviceFileError(f"must be {'>' if open_minimum else '>='} {minimum:g}", key=key,
                              value=value, source=source)
    return float(value)


def pair(value: Any, key: str, source: str, what: str = "[a, b]") -> tuple[float, float]:
    """Two finite numbers from a file."""
    if not isinstance(value, list) or len(value) != 2:
        raise DeviceFileError(f"must be {what}", key=key, value=value, source=source)
    return number(value[0], key, source), number(value[1], key, source)


def frames_from_table(doc: Mapping[str, Any], source: str,
                      names: Sequence[str] | None) -> dict[str, tuple[float, float]]:
    """The ``[frames]`` table: ``{name: (a, b)}``, origins in the device frame, mm; ``names``
    limits the frames a kind knows (None: any name a frame may have)."""
    frames = table(doc, "frames", source, known=names)
    out = {}
    for k, v in frames.items():
        try:
            frame_name(k)
        except InvalidInputError as e:
            raise DeviceFileError(str(e), key=f"frames.{k}", value=v, source=source) from None
        out[k] = pair(v, f"frames.{k}", source, "[a, b] in mm (the origin in the device frame)")
    return out


def parameters_from_table(doc: Mapping[str, Any], source: str,
                          nominal: ParameterSet) -> ParameterSet:
    """The ``[parameters]`` table applied to a parameter set (tolerances and fixed flags)."""
    entries = table(doc, "parameters", source, known=nominal.names)
    out = []
    for p in nominal:
        entry = entries.get(p.name)
        if entry is None:
            out.append(p)
            continue
        key = f"parameters.{p.name}"
        if not isinstance(entry, dict):
            raise DeviceFileError("must be an inline table, e.g. { tolerance = 0.1 } (a +/- "
                                  "band), { uncertainty = 0.05 } (a standard uncertainty), "
                                  "{ fixed = true }", key=key, value=entry, source=source)
        for sub, v in entry.items():
            if sub not in ("tolerance", "uncertainty", "fixed"):
                raise DeviceFileError("unknown key (expected one of: tolerance, uncertainty, "
                                      "fixed)", key=f"{key}.{sub}", value=v, source=source)
        if "tolerance" in entry and "uncertainty" in entry:
            raise DeviceFileError("give tolerance (a +/- band) or uncertainty (a standard "
                                  "uncertainty), not both", key=key, value=entry, source=source)
        kind: Literal["band", "standard"] = "standard" if "uncertainty" in entry else "band"
        raw = entry.get("uncertainty", entry.get("tolerance"))
        tol = None
        if raw is not None:
            sub = "uncertainty" if kind == "standard" else "tolerance"
            tol = number(raw, f"{key}.{sub}", source, minimum=0.0) / display_unit(p.unit)[1]
        fixed = entry.get("fixed", False)
        if not isinstance(fixed, bool):
            raise DeviceFileError("must be true or false", key=f"{key}.fixed", value=fixed,
                                  source=source)
        try:
            out.append(Parameter(p.name, p.unit, p.nominal, tolerance=tol, tolerance_kind=kind,
                                 fixed=fixed, description=p.description))
        except InvalidInputError as e:
            raise DeviceFileError(str(e), key=key, value=entry, source=source) from None
    return ParameterSet(tuple(out))


def parameters_table(parameters: ParameterSet) -> dict[str, dict[str, Any]]:
    """The ``[parameters]`` entries of a parameter set: those with a tolerance or held fixed."""
    out: dict[str, dict[str, Any]] = {}
    for p in parameters:
        entry: dict[str, Any] = {}
        if p.tolerance is not None:
            key = "uncertainty" if p.tolerance_kind == "standard" else "tolerance"
            factor = display_unit(p.unit)[1]
            entry[key] = (float(f"{p.tolerance * factor:.12g}") if factor != 1.0
                          else p.tolerance)
        if p.fixed:
            entry["fixed"] = True
        if entry:
            out[p.name] = entry
    return out


# ------------------------------------------------------------------ writing
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    """A TOML key: bare when it can be, else quoted."""
    return k if _BARE_KEY.fullmatch(k) else json.dumps(k, ensure_ascii=False)


def degrees(radians: float) -> float:
    """An angle for a file, in degrees to 12 significant digits: what was typed in degrees
    (0.041) comes back as typed, not as its radians' round trip (0.04100000000000001)."""
    return float(f"{math.degrees(radians):.12g}")


def _value(v: Any) -> str:
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"a device file holds finite numbers, got {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to a device file")


def dumps(doc: Mapping[str, Any], comments: Mapping[str, str] | None = None, *,
          header: str = "") -> str:
    """TOML text of a device-file document.

    Top-level keys that are not tables first, then each table (a table's sub-tables after its
    keys, as ``[a.b]``). ``comments`` maps a table name or a dotted key to a comment written
    beside it; ``header`` is written first, each line as a comment.
    """
    notes = comments or {}
    lines = [f"# {h}" if h else "#" for h in header.splitlines()]

    def note(key: str) -> str:
        return f"  # {notes[key]}" if key in notes else ""

    plain = {k: v for k, v in doc.items() if not isinstance(v, dict)}
    for k, v in plain.items():
        lines.append(f"{_key(k)} = {_value(v)}{note(k)}")

    def emit(name: str, body: Mapping[str, Any]) -> None:
        if lines:
            lines.append("")
        lines.append(f"[{name}]{note(name)}")
        subtables = {}
        for k, v in body.items():
            if isinstance(v, dict) and name not in ("parameters", "uncertainty"):
                subtables[k] = v
            else:
                lines.append(f"{_key(k)} = {_value(v)}{note(f'{name}.{k}')}")
        for k, v in subtables.items():
            emit(f"{name}.{k}", v)

    for k, v in doc.items():
        if isinstance(v, dict):
            emit(k, v)
    return "\n".join(lines) + "\n"
