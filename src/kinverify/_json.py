"""The JSON text of a document as a person reads it, in time linear in its size.

:func:`dumps` writes what ``json.dumps(doc, indent=2, allow_nan=False)`` writes, but a list
(or an object) of more than :data:`ROWS_INLINE_ABOVE` items whose items are themselves lists
or objects, a table of a large campaign's points, has each item compact on a line of its own:
one row per line, written by json's C encoder (the indented encoder is pure Python: 78 MB of a
40,000-point campaign took 14 s, and each row on 20 lines is not read either). A document
without such a list is written byte for byte as ``json.dumps(..., indent=2)`` writes it.
"""

from __future__ import annotations

import json
import math
from json.encoder import encode_basestring_ascii
from typing import Any

__all__ = ["ROWS_INLINE_ABOVE", "dumps"]

#: A list or object of more items than this, each a list or an object, is written one
#: compact item per line.
ROWS_INLINE_ABOVE = 50

_COMPACT = json.JSONEncoder(allow_nan=False)   # ", " and ": ", json's C encoder
_INDENT = "  "


def _float(v: float) -> str:
    if not math.isfinite(v):
        raise ValueError(f"Out of range float values are not JSON compliant: {v!r}")
    return float.__repr__(v)


def _scalar(v: Any) -> str:
    """A string, number, boolean or null as json writes it (ensure_ascii)."""
    if isinstance(v, str):
        return encode_basestring_ascii(v)
    if v is None:
        return "null"
    if v is True:
        return "true"
    if v is False:
        return "false"
    if isinstance(v, int):
        return int.__repr__(v)
    if isinstance(v, float):
        return _float(v)
    raise TypeError(f"Object of type {type(v).__name__} is not JSON serializable")


def _key(k: Any) -> str:
    """An object's key as json writes it (numbers, booleans and null as strings)."""
    if isinstance(k, str):
        return encode_basestring_ascii(k)
    if isinstance(k, float):
        return encode_basestring_ascii(_float(k))
    if k is True or k is False or k is None:
        return encode_basestring_ascii(_scalar(k))
    if isinstance(k, int):
        return encode_basestring_ascii(int.__repr__(k))
    raise TypeError(f"keys must be str, int, float, bool or None, not {type(k).__name__}")


def _container(v: Any) -> bool:
    return isinstance(v, (list, tuple, dict))


def _encode(v: Any, level: int, out: list[str]) -> None:
    if isinstance(v, dict):
        if not v:
            out.append("{}")
            return
        inner = "\n" + _INDENT * (level + 1)
        rows = len(v) > ROWS_INLINE_ABOVE and all(map(_container, v.values()))
        out.append("{")
        first = True
        for k, item in v.items():
            out.append(inner if first else "," + inner)
            first = False
            out.append(_key(k))
            out.append(": ")
            if rows:
                out.append(_COMPACT.encode(item))
            elif _container(item):
                _encode(item, level + 1, out)
            else:
                out.append(_scalar(item))
        out.append("\n" + _INDENT * level + "}")
        return
    if isinstance(v, (list, tuple)):
        if not v:
            out.append("[]")
            return
        inner = "\n" + _INDENT * (level + 1)
        out.append("[" + inner)
        if not any(map(_container, v)):
            out.append(("," + inner).join(map(_scalar, v)))
        elif len(v) > ROWS_INLINE_ABOVE and all(map(_container, v)):
            out.append(("," + inner).join(map(_COMPACT.encode, v)))
        else:
            for k, item in enumerate(v):
                if k:
                    out.append("," + inner)
                if _container(item):
                    _encode(item, level + 1, out)
                else:
                    out.append(_scalar(item))
        out.append("\n" + _INDENT * level + "]")
        return
    out.append(_scalar(v))


def dumps(doc: Any) -> str:
    """The document's JSON text: ``json.dumps(doc, indent=2, allow_nan=False)``'s, a long
    table one compact row per line (see the module).

    Raises
    ------
    ValueError
        A NaN or an infinity anywhere (JSON has none).
    TypeError
        A value JSON cannot hold.
    """
    out: list[str] = []
    _encode(doc, 0, out)
    return "".join(out)
