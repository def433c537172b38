"""Measurement campaigns: nominal vs measured points, in one documented long-form CSV.

Schema (one row per observation; lines starting with ``#`` are comments and are kept
out of the data but counted in line numbers):

=============== ========= ==========================================================
column          required  meaning
=============== ========= ==========================================================
point           yes       point id (text), e.g. ``6``
role            yes       ``corner``, ``center`` (or ``centre``) or ``other``
replicate       yes       replicate number of this point, a positive whole number
nominal_x/y/z   yes       commanded point, mm, in ``frame``
measured_x/y/z  yes       measured point, mm, in ``frame``
run_order       no        the order the observations were taken in (whole numbers)
e1, e2          no        encoder counts commanded (whole or fractional)
frame           no        the frame of both points; default ``home`` (one per file)
description     no        free text
=============== ========= ==========================================================

A missing column, a non-numeric cell, NaN or infinity, an empty measured cell, a
duplicate (point, replicate), a point whose nominal changes between replicates, or
mixed frames is refused with the file, line and column. Analyses that need
replicates ask :meth:`MeasurementSet.require_replicates`, which names the point.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .csvfile import number as _number
from .csvfile import read_table as _rows
from .csvfile import whole as _whole
from .errors import DatasetError

__all__ = [
    "ROLES",
    "DatasetError",
    "GaugeStudy",
    "MeasurementSet",
    "load_gauge_study",
    "load_measurements",
]

ROLES = ("corner", "center", "other")
_ROLE_ALIASES = {"centre": "center"}
_REQUIRED = ("point", "role", "replicate", "nominal_x", "nominal_y", "nominal_z",
             "measured_x", "measured_y", "measured_z")
_OPTIONAL = ("run_order", "e1", "e2", "frame", "description")
AXES = ("x", "y", "z")


@dataclasses.dataclass(frozen=True)
class MeasurementSet:
    """A campaign of observations: nominal and measured points, mm, in one frame.

    Attributes
    ----------
    point : tuple of str
        Point id of each observation.
    role : tuple of str
        ``corner``, ``center`` or ``other`` per observation.
    replicate : ndarray of int, shape (n,)
    nominal, measured : ndarray, shape (n, 3)
        [x, y, z], mm, in ``frame``.
    run_order : ndarray of int, shape (n,), or None
        The observation order when the file gives it.
    counts : ndarray, shape (n, 2), or None
        Commanded encoder counts (NaN where a row left them empty).
    frame : str
    description : tuple of str
    source : str
        The file read, or a label.
    lines : tuple of int
        Each observation's line in the source (for messages).
    """

    point: tuple[str, ...]
    role: tuple[str, ...]
    replicate: NDArray[np.int64]
    nominal: NDArray[np.float64]
    measured: NDArray[np.float64]
    run_order: NDArray[np.int64] | None = None
    counts: NDArray[np.float64] | None = None
    frame: str = "home"
    description: tuple[str, ...] = ()
    source: str = "<memory>"
    lines: tuple[int, ...] = ()

    def __len__(self) -> int:
        return len(self.point)

    @property
    def points(self) -> list[str]:
        """Distinct point ids in order of first appearance."""
        return list(dict.fromkeys(self.point))

    def indices(self, point: str) -> NDArray[np.intp]:
        """Observation indices of one point."""
        return np.flatnonzero(np.asarray(self.point) == point)

    def role_of(self, point: str) -> str:
        """The role (corner, center, other) of a point."""
        return self.role[int(self.indices(point)[0])]

    @property
    def errors(self) -> NDArray[np.float64]:
        """measured - nominal per observation, shape (n, 3), mm."""
        return self.measured - self.nominal

    @property
    def order(self) -> NDArray[np.int64]:
        """Observation order: the run order if given, else the file's row order (1-based)."""
        return self.run_order if self.run_order is not None else np.arange(1, len(self) + 1)

    def require_replicates(self, minimum: int, analysis: str) -> None:
        """Refuse a point with fewer than ``minimum`` replicates, naming it and its line."""
        for p in self.points:
            idx = self.indices(p)
            if len(idx) < minimum:
                line = self.lines[int(idx[0])] if self.lines else None
                raise DatasetError(f"point {p} has {len(idx)} replicate(s); {analysis} needs at "
                                   f"least {minimum}", path=self.source, line=line,
                                   column="replicate")

    @classmethod
    def from_arrays(cls, point: Iterable[object], role: Iterable[str],
                    nominal: NDArray[np.float64], measured: NDArray[np.float64],
                    replicate: Iterable[int] | None = None, *, frame: str = "home",
                    source: str = "<memory>") -> MeasurementSet:
        """Build a campaign in code (synthetic studies, tests); replicates numbered if omitted."""
        pts = tuple(str(p) for p in point)
        if replicate is None:
            seen: dict[str, int] = {}
            reps = []
            for p in pts:
                seen[p] = seen.get(p, 0) + 1
                reps.append(seen[p])
        else:
            reps = list(replicate)
        nominal = np.asarray(nominal, dtype=np.float64).reshape(-1, 3)
        measured = np.asarray(measured, dtype=np.float64).reshape(-1, 3)
        return cls(point=pts, role=tuple(_ROLE_ALIASES.get(r, r) for r in role),
                   replicate=np.asarray(reps, dtype=np.int64), nominal=nominal,
                   measured=measured, frame=frame, description=("",) * len(pts), source=source,
                   lines=tuple(range(2, len(pts) + 2)))


def load_measurements(path: str | Path) -> MeasurementSet:
    """Read and validate a measurement CSV (schema in this module's docstring).

    Raises
    ------
    DatasetError
        With the file, line and column of the first problem.
    """
    header, rows, src = _rows(Path(path))
    for col in _REQUIRED:
        if col not in header:
            raise DatasetError(f"missing column '{col}' (required: {', '.join(_REQUIRED)})",
                               path=src, line=None, column=col)
    col = {name: header.index(name) for name in header}
    if not rows:
        raise DatasetError("no observations after the header", path=src)
    has_counts = "e1" in col and "e2" in col
    points, roles, reps, nominal, measured, order, counts, frames, desc, lines = (
        [], [], [], [], [], [], [], [], [], [])
    first_seen: dict[tuple[str, int], int] = {}
    nominal_of: dict[str, tuple[int, list[float]]] = {}
    for lineno, cells in rows:
        def cell(name: str, cells: list[str] = cells) -> str:
            return cells[col[name]]

        p = cell("point")
        if p == "":
            raise DatasetError("empty point id", path=src, line=lineno, column="point")
        role = _ROLE_ALIASES.get(cell("role").lower(), cell("role").lower())
        if role not in ROLES:
            raise DatasetError(f"role '{cell('role')}' is not one of {', '.join(ROLES)}",
                               path=src, line=lineno, column="role")
        rep = _whole(cell("replicate"), path=src, line=lineno, column="replicate", positive=True)
        if (p, rep) in first_seen:
            raise DatasetError(f"duplicate observation: point {p} replicate {rep} is also on "
                               f"line {first_seen[p, rep]}", path=src, line=lineno,
                               column="replicate")
        first_seen[p, rep] = lineno
        nom = [_number(cell(f"nominal_{a}"), path=src, line=lineno, column=f"nominal_{a}")
               for a in AXES]
        mea = [_number(cell(f"measured_{a}"), path=src, line=lineno, column=f"measured_{a}")
               for a in AXES]
        if p in nominal_of:
            first_line, first_nom = nominal_of[p]
            for a, u, v in zip(AXES, first_nom, nom, strict=True):
                if abs(u - v) > 1e-9:
                    raise DatasetError(f"point {p} has nominal_{a} = {v:g} here but {u:g} on "
                                       f"line {first_line}", path=src, line=lineno,
                                       column=f"nominal_{a}")
        else:
            nominal_of[p] = (lineno, nom)
        if "run_order" in col:
            order.append(_whole(cell("run_order"), path=src, line=lineno, column="run_order",
                                positive=False))
        if has_counts:
            counts.append([_number(cell(c), path=src, line=lineno, column=c)
                           if cell(c) != "" else math.nan for c in ("e1", "e2")])
        frame = cell("frame") if "frame" in col and cell("frame") else "home"
        if frames and frame != frames[0]:
            raise DatasetError(f"frame '{frame}' differs from '{frames[0]}' of line {lines[0]} "
                               "(one frame per file)", path=src, line=lineno, column="frame")
        points.append(p)
        roles.append(role)
        reps.append(rep)
        nominal.append(nom)
        measured.append(mea)
        frames.append(frame)
        desc.append(cell("description") if "description" in col else "")
        lines.append(lineno)
    if order and len(set(order)) != len(order):
        dup = next(o for o in order if order.count(o) > 1)
        raise DatasetError(f"run_order {dup} appears more than once", path=src,
                           line=lines[order.index(dup)], column="run_order")
    return MeasurementSet(
        point=tuple(points), role=tuple(roles), replicate=np.array(reps, dtype=np.int64),
        nominal=np.array(nominal), measured=np.array(measured),
        run_order=np.array(order, dtype=np.int64) if order else None,
        counts=np.array(counts) if has_counts else None, frame=frames[0],
        description=tuple(desc), source=src, lines=tuple(lines))


@dataclasses.dataclass(frozen=True)
class GaugeStudy:
    """Repeated measurements of known distances (the paper's Table 1).

    Attributes
    ----------
    names : tuple of str
        The distance columns, e.g. ``("P1_P2", "P1_P3", "P2_P3")``.
    actual : ndarray, shape (k,)
        The gauge's known distances, mm.
    measured : ndarray, shape (n, k)
        Measured distances, mm, one row per replicate.
    source : str
    """

    names: tuple[str, ...]
    actual: NDArray[np.float64]
    measured: NDArray[np.float64]
    source: str = "<memory>"

    @property
    def deviations(self) -> NDArray[np.float64]:
        """measured - actual, shape (n, k), mm."""
        return self.measured - self.actual


def load_gauge_study(path: str | Path) -> GaugeStudy:
    """Read a gauge CSV: columns ``kind`` (``actual`` once, then ``measured``), ``replicate``,
    and one column per distance (mm).

    Raises
    ------
    DatasetError
        A missing ``kind`` column, no or two ``actual`` rows, fewer than two ``measured`` rows,
        a non-numeric or non-finite cell; with file, line and column.
    """
    header, rows, src = _rows(Path(path))
    if "kind" not in header:
        raise DatasetError("missing column 'kind'", path=src, column="kind")
    names = [h for h in header if h not in ("kind", "replicate")]
    if not names:
        raise DatasetError("no distance columns besides 'kind' and 'replicate'", path=src)
    actual: list[float] | None = None
    measured: list[list[float]] = []
    for lineno, cells in rows:
        kind = cells[header.index("kind")].lower()
        values = [_number(cells[header.index(n)], path=src, line=lineno, column=n)
                  for n in names]
        if kind == "actual":
            if actual is not None:
                raise DatasetError("a second 'actual' row", path=src, line=lineno,
                                   column="kind")
            actual = values
        elif kind == "measured":
            measured.append(values)
        else:
            raise DatasetError(f"kind '{kind}' is not 'actual' or 'measured'", path=src,
                               line=lineno, column="kind")
    if actual is None:
        raise DatasetError("no 'actual' row with the gauge's known distances", path=src,
                           column="kind")
    if len(measured) < 2:
        raise DatasetError(f"{len(measured)} 'measured' row(s); a gauge study needs at least 2",
                           path=src, column="kind")
    return GaugeStudy(tuple(names), np.array(actual), np.array(measured), src)
