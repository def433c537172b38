"""Static-posture files of other tools made into kinverify's sessions of postures
(:mod:`kinverify.campaign.postures`), saying what was taken and how its units were changed.

``figaroh``: FIGAROH's static-posture CSV (its ``examples/*/data/calibration`` files): one row
per posture, the measured points as ``x1, y1, z1``, ``x2, ...`` in metres, the joints in
radians (a prismatic joint in metres) under the robot's joint names; any other column (time
stamps, spreads) is left out and named. The device says which joints to take and which marker
each measured point is (default: its first marker is ``x1, y1, z1``, FIGAROH's own choice).

Refused with the file, line and column: a column the device needs that is missing or appears
twice, a cell that is not a finite number, a posture beyond the device's joint limits (as a
session of postures refuses it, :mod:`kinverify.campaign.postures`), a point beyond
+-:data:`~kinverify.csvfile.MAX_COORDINATE` mm.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._io import read_input
from ..csvfile import MAX_COORDINATE, number
from ..errors import DatasetError, InvalidInputError
from ..mechanism import Coordinate, MechanismBase
from .postures import marker_names, posture_cell

__all__ = ["FORMATS", "PostureImport", "import_static_postures"]

#: The formats :func:`import_static_postures` reads.
FORMATS = ("figaroh",)
#: Metres to millimetres.
_MM = 1000.0


@dataclasses.dataclass(frozen=True)
class PostureImport:
    """A file made into a session of postures.

    Attributes
    ----------
    text : str
        The session's CSV (joints in degrees, mm if prismatic; points in mm).
    rows, observations : int
        Rows of the source, and observations written (a row per marker taken).
    taken : mapping
        Each column written from the source's column(s), with its unit change.
    left : tuple of str
        The source's columns not taken.
    source, sha256 : str
        The file and the SHA-256 of its bytes.
    """

    text: str
    rows: int
    observations: int
    taken: Mapping[str, str]
    left: tuple[str, ...]
    source: str
    sha256: str
    #: What else the reader noticed: none (the instruments' importers' result has them).
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, object]:
        return {"source": self.source, "sha256": self.sha256, "rows": self.rows,
                "observations": self.observations, "taken": dict(self.taken),
                "left_out": list(self.left)}


def _markers_of(mech: MechanismBase) -> tuple[str, ...]:
    names = marker_names(mech)
    if not names:
        raise InvalidInputError(f"{mech.name} carries no markers: a static-posture file is "
                                "imported for a robot (a device file of kind urdf)",
                                name="device")
    return names


def import_static_postures(path: str | Path, mech: MechanismBase, *, fmt: str = "figaroh",
                           markers: Mapping[str, Sequence[str]] | None = None
                           ) -> PostureImport:
    """Read a static-posture file of another tool (see the module) for the robot ``mech``.

    Parameters
    ----------
    path : path
    mech : MechanismBase
        The robot measured (its joint names and units, its markers).
    fmt : {"figaroh"}
    markers : mapping, optional
        ``{marker: (x column, y column, z column)}``; default the robot's first marker from
        ``x1, y1, z1``.

    Raises
    ------
    DatasetError
        A missing column, a cell that is not a number (file, line, column).
    InvalidInputError
        An unknown format, a marker the robot lacks, a mechanism without markers.
    """
    if fmt not in FORMATS:
        raise InvalidInputError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}",
                                name="format")
    known = _markers_of(mech)
    chosen = dict(markers) if markers else {known[0]: ("x1", "y1", "z1")}
    for m, cols in chosen.items():
        if m not in known:
            raise InvalidInputError(f"marker {m!r} is not one of {mech.name}'s "
                                    f"({', '.join(known)})", name="marker")
        if len(cols) != 3:
            raise InvalidInputError(f"marker {m} needs three columns (x, y, z), got "
                                    f"{', '.join(cols)}", name="marker")
    src = str(path)
    try:
        data = read_input(path)
        text = data.decode("utf-8-sig")
    except OSError as e:
        raise DatasetError(f"cannot read it: {e.strerror or e}", path=src) from None
    except UnicodeDecodeError as e:
        raise DatasetError(f"not UTF-8 text (byte {e.start})", path=src) from None
    reader = _rows(csv.reader(io.StringIO(text, newline="")), src)
    header = [h.strip() for h in next(reader, (1, []))[1]]
    joints = [c for c in mech.inputs if c.name != "marker"]
    needed = [*(c.name for c in joints), *(c for cols in chosen.values() for c in cols)]
    for name in needed:
        if name not in header:
            raise DatasetError(f"missing column '{name}' (a {fmt} file of {mech.name} has its "
                               f"joints {', '.join(c.name for c in joints)} and the points' "
                               "columns)", path=src, column=name)
        if header.count(name) > 1:
            at = [str(i + 1) for i, h in enumerate(header) if h == name]
            raise DatasetError(f"column '{name}' appears {len(at)} times in the header "
                               f"(columns {', '.join(at)}): which is the measurement?",
                               path=src, line=1, column=name)
    col = {h: i for i, h in enumerate(header)}
    bounds = np.asarray(mech.input_bounds, dtype=np.float64)
    several = len(known) > 1
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    digest = hashlib.sha256(data).hexdigest()
    taken = {c.name: (f"{c.name} x 1000 (m -> mm)" if c.unit == "mm" else
                      f"{c.name} in degrees (rad -> deg)") for c in joints}
    for m, cols in chosen.items():
        for axis, c in zip("xyz", cols, strict=True):
            taken[f"measured_{axis}" + (f" ({m})" if several else "")] = f"{c} x 1000 (m -> mm)"
    left = tuple(h for h in header if h not in needed)
    out.write(f"# kinverify session of postures of {mech.name}, imported from {fmt} file "
              f"{Path(src).name}\n# sha256 {digest}\n")
    for k, v in taken.items():
        out.write(f"# {k} <- {v}\n")
    if left:
        out.write(f"# left out: {', '.join(left)}\n")
    w.writerow(["point", *(c.name for c in joints), *(["marker"] if several else []),
                "measured_x", "measured_y", "measured_z"])
    rows = 0
    for line, cells in reader:
        if not any(c.strip() for c in cells):
            continue
        rows += 1

        def cell(name: str, cells: list[str] = cells, line: int = line) -> float:
            i = col[name]
            return number(cells[i].strip() if i < len(cells) else "", path=src, line=line,
                          column=name)

        q = [posture_cell(_joint(c, cell(c.name), bounds[k], src, line))
             for k, c in enumerate(joints)]
        for m, cols in chosen.items():
            p = [posture_cell(_point(cell(c), src, line, c)) for c in cols]
            w.writerow([f"P{rows}.{m}" if several else f"P{rows}", *q,
                        *([m] if several else []), *p])
    if rows == 0:
        raise DatasetError("no postures", path=src)
    return PostureImport(out.getvalue(), rows, rows * len(chosen), taken, left, src, digest)


def _rows(reader: Any, src: str) -> Iterator[tuple[int, list[str]]]:
    """A ``csv.reader``'s rows with their line numbers (1: the header; a row's last line), a
    malformed row (a NUL, a carriage return inside a cell) refused with its line."""
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as e:
            raise DatasetError(f"not a readable CSV row ({e})", path=src,
                               line=reader.line_num) from None
        yield reader.line_num, cells


def _joint(c: Coordinate, value: float, bounds: NDArray[np.float64], src: str,
           line: int) -> float:
    """A joint's value (rad, m in the file) at the session's edge (degrees, mm), refused
    beyond the device's limits (widened as a session's reader widens them)."""
    inside = value * _MM if c.unit == "mm" else value   # the device's units: rad, mm
    if not bounds[0] <= inside <= bounds[1]:
        unit = "m" if c.unit == "mm" else "rad"
        scale = 1.0 / _MM if c.unit == "mm" else 1.0
        raise DatasetError(f"posture beyond the device's limits: {c.name} = {value:.6g} {unit}, "
                           f"outside [{bounds[0] * scale:.6g}, {bounds[1] * scale:.6g}] {unit} "
                           "(the URDF's limits and 1 % of the range)", path=src, line=line,
                           column=c.name)
    return inside if c.unit == "mm" else float(c.to_display(inside))


def _point(value: float, src: str, line: int, column: str) -> float:
    """A measured coordinate (m in the file) in mm, refused beyond +-MAX_COORDINATE."""
    if not abs(value) <= MAX_COORDINATE / _MM:
        raise DatasetError(f"{value:.6g} m is beyond +-{MAX_COORDINATE / _MM:g} m (a "
                           "kilometre): not a coordinate of a measuring cell", path=src,
                           line=line, column=column)
    return value * _MM
