"""Reading CSV tables with comments, reporting every problem by file, line and column."""

from __future__ import annotations

import contextlib
import csv
import difflib
import gc
import math
from collections.abc import Iterator, Sequence
from pathlib import Path

from ._io import read_input
from .errors import DatasetError

__all__ = ["MAX_COORDINATE", "collector_paused", "coordinate", "iter_table",
           "missing_column_hint", "number", "read_table", "refuse_unknown_columns",
           "unknown_columns", "whole"]


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector paused while a large table is read.

    A reader makes a few container objects per row (a row's list of cells) and frees them
    again, with no reference cycles; each 700 of them start a collection that walks every
    container still alive, which made reading 500,000 rows 5 times slower than the parsing.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def iter_table(path: Path) -> tuple[list[str], Iterator[tuple[int, list[str]]], str]:
    """Header and a stream of data rows with their 1-based line numbers (comments and blank
    lines skipped, cells stripped): a large file is never held as rows of strings at once.

    Raises
    ------
    DatasetError
        The file cannot be read, is not UTF-8 text, has no header, a header with an empty or
        repeated column name; while streaming, a row whose cell count differs from the
        header's.
    """
    source = str(path)
    try:
        data = read_input(path)
    except OSError as e:
        raise DatasetError(f"cannot read: {e.strerror}", path=source) from None
    if b"\x00" in data[:65536]:
        raise DatasetError("not a text file (it holds NUL bytes: binary, or UTF-16/32 text); "
                           "save it as UTF-8 (plain CSV)", path=source,
                           line=data[:data.index(b"\x00")].count(b"\n") + 1)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise DatasetError(f"not UTF-8 text (byte {e.start} is {data[e.start]:#04x}); save the "
                           "file as UTF-8 (plain CSV)", path=source, line=line) from None
    del data
    lines = text.splitlines()
    del text
    numbered = ((i + 1, line) for i, line in enumerate(lines)
                if line.strip() and not line.lstrip().startswith("#"))
    first = next(numbered, None)
    if first is None:
        raise DatasetError("no header row and no data", path=source)
    header = [h.strip() for h in _cells(first[1], source, first[0])]
    for k, name in enumerate(header):
        if not name:
            raise DatasetError(f"column {k + 1} of the header has no name", path=source,
                               line=first[0])
        if name in header[:k]:
            raise DatasetError(f"column '{name}' appears twice in the header (columns "
                               f"{header.index(name) + 1} and {k + 1})", path=source,
                               line=first[0], column=name)

    def rows() -> Iterator[tuple[int, list[str]]]:
        for lineno, line in numbered:
            # a line without quotes, NUL or an overlong field is split as csv would split it
            plain = '"' not in line and "\x00" not in line and len(line) <= _FIELD_LIMIT
            cells = list(map(str.strip, line.split(",") if plain
                             else _cells(line, source, lineno)))
            if len(cells) != len(header):
                raise DatasetError(f"{len(cells)} cells, the header has {len(header)}",
                                   path=source, line=lineno)
            yield lineno, cells

    return header, rows(), source


#: csv's field size limit (131,072 characters): a longer field is refused by csv's parser.
_FIELD_LIMIT = csv.field_size_limit()


def _cells(line: str, source: str, lineno: int) -> list[str]:
    """One line's cells (csv's own parsing), a cell beyond csv's field limit refused."""
    try:
        return next(csv.reader([line]))
    except csv.Error as e:
        raise DatasetError(f"not a CSV line ({e})", path=source, line=lineno) from None


def refuse_unknown_columns(header: Sequence[str], known: Sequence[str], source: str) -> None:
    """DatasetError for the first column a strict format (one kinverify defines) does not
    have, with the known name it likely misspells."""
    for name in header:
        if name not in known:
            near = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
            hint = f"did you mean '{near[0]}'? " if near else ""
            raise DatasetError(f"column '{name}' is not one of this file's ({hint}the columns "
                               f"are {', '.join(known)})", path=source, line=None,
                               column=name)


def read_table(path: Path) -> tuple[list[str], list[tuple[int, list[str]]], str]:
    """Header and data rows with their 1-based line numbers (:func:`iter_table`, all rows
    read): for small tables."""
    header, rows, source = iter_table(path)
    return header, list(rows), source


def unknown_columns(header: Sequence[str], known: Sequence[str], source: str) -> list[str]:
    """A note for every column the reader does not know (it is ignored), with the known name
    it most likely misspells."""
    notes = []
    for name in header:
        if name not in known:
            near = difflib.get_close_matches(name, known, n=1, cutoff=0.75)
            notes.append(f"{Path(source).name}: column '{name}' is not one kinverify reads: "
                         "ignored" + (f" (did you mean '{near[0]}'?)" if near else ""))
    return notes


def number(cell: str, *, path: str, line: int, column: str) -> float:
    """A finite float from a cell; DatasetError with file, line and column otherwise."""
    if cell == "":
        raise DatasetError("empty cell (not measured yet?)", path=path, line=line, column=column)
    try:
        if "_" in cell:   # Python's float() reads "2_6.443" as 26.443: a typo, not a number
            raise ValueError(cell)
        v = float(cell)
    except ValueError:
        shown = cell if len(cell) <= 40 else cell[:40] + "..."
        raise DatasetError(f"'{shown}' is not a number", path=path, line=line,
                           column=column) from None
    if not math.isfinite(v):
        raise DatasetError(f"'{cell}' is not a finite number", path=path, line=line,
                           column=column)
    return v


#: The largest coordinate any reader accepts, mm (a kilometre: beyond it a cell holds no
#: measured point, and squares of it would overflow the statistics).
MAX_COORDINATE = 1e6


def coordinate(cell: str, *, path: str, line: int, column: str) -> float:
    """A coordinate from a cell, mm: a finite number within +-MAX_COORDINATE; DatasetError
    otherwise."""
    v = number(cell, path=path, line=line, column=column)
    if abs(v) > MAX_COORDINATE:
        raise DatasetError(f"'{cell}' mm is beyond +-{MAX_COORDINATE:g} mm (a kilometre): not "
                           "a coordinate of a measuring cell", path=path, line=line,
                           column=column)
    return v


def missing_column_hint(name: str, header: Sequence[str]) -> str:
    """``"; the header has 'X': misspelt?"`` when a header column likely misspells ``name``."""
    near = difflib.get_close_matches(name, header, n=1, cutoff=0.75)
    return f"; the header has '{near[0]}': misspelt?" if near else ""


def whole(cell: str, *, path: str, line: int, column: str, positive: bool,
          maximum: int | None = None) -> int:
    """A whole number (positive if asked, at most ``maximum`` if given) from a cell;
    DatasetError otherwise."""
    v = number(cell, path=path, line=line, column=column)
    if v != int(v) or (positive and v < 1):
        kind = "a positive whole number" if positive else "a whole number"
        raise DatasetError(f"'{cell}' is not {kind}", path=path, line=line, column=column)
    if maximum is not None and abs(v) > maximum:
        raise DatasetError(f"'{cell}' is beyond {maximum:,}", path=path, line=line,
                           column=column)
    return int(v)
