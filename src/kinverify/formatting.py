"""How numbers are written for people: one module for the terminal, the report and sentences.

The JSON documents carry full-precision numbers; these functions only decide how a number is
shown. A p-value below 0.001 is written ``< 0.001``, never ``0``, and one above 0.999
``> 0.999``, never ``1``; a missing value is ``-``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "column_decimals",
    "fixed",
    "name_parameters",
    "named_throughout",
    "number",
    "p_clause",
    "p_value",
    "percent",
    "plus_minus",
    "shown_path",
    "significant",
    "typeset",
    "uncertainty_decimals",
    "with_uncertainty",
]

#: p-values below this are written as "< P_FLOOR"; those that would round to 1 as "> 0.999".
P_FLOOR = 0.001
_P_CEILING = 0.9995


def number(v: Any, digits: int = 3) -> str:
    """A value as text: ``digits`` decimals, or ``digits`` significant digits when that would
    show a non-zero value as zero; ``-`` for None or NaN; ``yes``/``no`` for booleans."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        if v != 0 and abs(v) < 10 ** (-digits):
            return f"{v:.{digits}g}"
        return f"{v:.{digits}f}"
    return str(v)


def significant(v: Any, digits: int = 4) -> str:
    """A value to ``digits`` significant digits (``0.00574``, ``1.25e-06``, ``119.682``), as
    the terminal tables write parameters; ``-`` for None or NaN."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, bool) or not isinstance(v, int | float):
        return str(v)
    return f"{v:.{digits}g}"


def fixed(v: float, digits: int) -> str:
    """``digits`` decimals for an everyday magnitude; a huge one (|v| >= 1e9) in exponent form,
    so that 1e200 is not written with two hundred digits."""
    v = float(v)
    return f"{v:.{digits}f}" if abs(v) < 1e9 or not math.isfinite(v) else f"{v:.{digits}g}"


def p_value(p: float | None) -> str:
    """A p-value for a table cell: ``< 0.001``, ``0.123``, or ``-`` when there is none."""
    if p is None or math.isnan(p):
        return "-"
    if p < P_FLOOR:
        return f"< {P_FLOOR:g}"
    return f"> {1.0 - P_FLOOR:g}" if p >= _P_CEILING else f"{p:.3f}"


def p_clause(p: float | None) -> str:
    """A p-value inside a sentence: ``p < 0.001``, ``p = 0.123``, ``p > 0.999``, or ``p not
    defined`` (no spread to test against)."""
    if p is None or math.isnan(p):
        return "p not defined"
    return "p " + (p_value(p) if p < P_FLOOR or p >= _P_CEILING else f"= {p:.3f}")


def percent(v: float | None, digits: int = 1) -> str:
    """A share (0.899) as ``89.9%`` (as Python's ``:.1%`` writes it in every sentence of the
    report); ``-`` when there is none."""
    return "-" if v is None else f"{v:.{digits}%}"


def uncertainty_decimals(U: float, digits: int = 2) -> int:
    """The decimals that write ``U`` to ``digits`` significant digits (GUM 7.2.6): 2 for
    0.036, 3 for 0.0036, 0 for 36 (never fewer than 0)."""
    if not (math.isfinite(U) and U > 0):
        raise ValueError(f"an uncertainty is a positive finite number, got {U!r}")
    return max(0, digits - 1 - math.floor(math.log10(U) + 1e-12))


def with_uncertainty(value: float, U: float | None, digits: int = 3) -> tuple[str, str | None]:
    """A result and its uncertainty as text, rounded as GUM 7.2.6 rounds them: U to two
    significant digits (rounded up, so as not to understate it) and the value to the same
    decimal; without a (positive) U, the value to ``digits`` decimals and None."""
    if U is None or not (math.isfinite(U) and U > 0):
        return number(value, digits), None
    n = uncertainty_decimals(U)
    up = math.ceil(U * 10**n - 1e-9) / 10**n
    if up >= 10 ** (2 - n):   # 0.0996 -> 0.10: now one digit fewer
        n = max(0, n - 1)
        up = math.ceil(U * 10**n - 1e-9) / 10**n
    return f"{value:.{n}f}", f"{up:.{n}f}"


def plus_minus(value: float, U: float | None, digits: int = 3) -> str:
    """``value ± U`` rounded by :func:`with_uncertainty` (the value alone without U)."""
    v, u = with_uncertainty(value, U, digits)
    return v if u is None else f"{v} ± {u}"


def column_decimals(us: Iterable[float | None], default: int = 3) -> int:
    """The decimals of a table column of results with their uncertainties: those that write
    the column's smallest positive U to two significant digits (so that every row's U has at
    least two), ``default`` when no U is known. One column, one number of decimals."""
    known = [float(u) for u in us if u is not None and math.isfinite(u) and u > 0]
    return uncertainty_decimals(min(known)) if known else default


#: ASCII stand-ins and the characters kinverify writes for people (report and terminal).
_TYPESET = ((re.compile(r"\s->\s"), " → "), (re.compile(r"\+/-"), "±"),
            (re.compile(r"(?<![-\w])alpha\b"), "\N{GREEK SMALL LETTER ALPHA}"),
            (re.compile(r"\^2\b"), "²"), (re.compile(r"\^3\b"), "³"),
            (re.compile(r"(?<=\s)<=(?=\s)"), "≤"), (re.compile(r"(?<=\s)>=(?=\s)"), "≥"),
            (re.compile(r"(?<=\s)\+-(?=\s)"), "±"),
            # an interaction's name: AB (x \N{MULTIPLICATION SIGN} z)
            (re.compile(r"\((\w+) x (\w+)\)"), "(\\1 \N{MULTIPLICATION SIGN} \\2)"),
            (re.compile(r"(\d)%"), r"\1 %"))


def typeset(text: str) -> str:
    """One typography for text shown to people: ``→`` for ``->``, ``±`` for ``+/-`` and
    ``+-``, ``α`` for ``alpha`` (not an option such as ``--alpha``), ``²`` and ``³`` for ``^2``
    and ``^3`` (``A²``, ``mm²``, ``2²``), ``≤`` and ``≥`` for ``<=`` and ``>=``, the
    multiplication sign in an interaction's name (``AB (x x z)`` written with it), and a space
    between a number and its per cent sign (``99 %``, as SI writes it). The JSON documents keep
    the words their code writes; only what is shown is typeset."""
    for pattern, replacement in _TYPESET:
        text = pattern.sub(replacement, text)
    return text


def shown_path(label: str) -> str:
    """A path as a report (``results.json``, the page) may show it: relative to the working
    folder when inside it, else its name (never an absolute path: a report is shared)."""
    p = Path(label)
    if not p.is_absolute():
        return label
    try:
        return str(p.relative_to(Path.cwd()))
    except ValueError:
        return p.name


#: A parameter named in a library text: between backquotes (`instrument_sigma`), as numpy and
#: scipy write them.
PARAMETER = re.compile(r"`([A-Za-z_][A-Za-z0-9_]*)`")


def name_parameters(text: str, names: Mapping[str, str]) -> str:
    """A library text as a caller names its parameters: each backquoted parameter that
    ``names`` knows replaced by its name there (the command line's ``--instrument-sigma``),
    any other without its quotes."""
    return PARAMETER.sub(lambda m: names.get(m[1], m[1]), text)


def named_throughout(value: Any, names: Mapping[str, str]) -> Any:
    """``value`` (a JSON-ready document) with :func:`name_parameters` applied to every text in
    it, keys left as they are."""
    if isinstance(value, str):
        return name_parameters(value, names) if "`" in value else value
    if isinstance(value, dict):
        return {k: named_throughout(v, names) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [named_throughout(v, names) for v in value]
    return value
