"""Cutting paths: chains of line and circular-arc segments in a mechanism's plane.

A point of a path is two coordinates, in the order of the mechanism's outputs: (x, z) for the
joint cutter, (x, y) for the five-bar. A path lives in the **device** or **home** frame (mm).
A *template* is written relative to a reference point (the bird's shoulder joint);
:meth:`CuttingPath.adapted` places it on one bird from the joint location the vision station
reports and a size scale: ``p = joint + scale * (p_template - reference)``.

File formats
------------
TOML::

    frame = "home"            # frame of the coordinates (and of the joint when adapted)
    template = true           # coordinates are relative to `reference`
    reference = [0.0, 0.0]    # the template's reference point, mm
    start = [-20.0, 30.0]     # where the path starts, mm
    [[segments]]
    type = "line"
    to = [-10.0, 12.0]
    [[segments]]
    type = "arc"
    to = [12.0, -6.0]
    center = [0.0, 0.0]
    direction = "cw"          # "cw" or "ccw", seen with the first axis right, the second up

CSV: columns ``type,x,z,cx,cz,direction`` (``type,x,y,cx,cy,direction`` for a mechanism in
the x-y plane); the first row is ``start``; the centre and direction only for arcs. The frame
is given by the caller (``--frame``), the reference is (0, 0).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._io import read_input
from ..csvfile import MAX_COORDINATE, coordinate, read_table, refuse_unknown_columns
from ..errors import DatasetError, InvalidInputError, PathFileError

__all__ = ["Arc", "CuttingPath", "Line", "PathFileError", "load_path"]

Array = NDArray[np.float64]
#: An arc's end must lie on its circle within this, mm.
ARC_TOLERANCE = 1e-6
#: The size scales a template is adapted by: a bird from a hundredth to a hundred times the
#: template's size (nothing physical lies beyond).
SCALE_RANGE = (0.01, 100.0)


@dataclasses.dataclass(frozen=True)
class Line:
    """A straight segment from ``start`` to ``end``, (a, b) mm in the plane."""

    start: tuple[float, float]
    end: tuple[float, float]

    @property
    def length(self) -> float:
        """Length, mm."""
        return math.dist(self.start, self.end)

    def points(self, u: Array) -> tuple[Array, Array, Array, Array]:
        """(a, b, ta, tb) at arc lengths ``u`` (mm) from the start: position and unit tangent."""
        (x0, z0), (x1, z1) = self.start, self.end
        length = self.length
        tx, tz = (x1 - x0) / length, (z1 - z0) / length
        return x0 + tx * u, z0 + tz * u, np.full_like(u, tx), np.full_like(u, tz)

    def transformed(self, offset: Array, scale: float) -> Line:
        """The segment scaled by ``scale`` about the origin, then moved by ``offset`` (mm)."""
        return Line(_move(self.start, offset, scale), _move(self.end, offset, scale))


@dataclasses.dataclass(frozen=True)
class Arc:
    """A circular arc: centre, radius, start angle and sweep (rad, positive counter-clockwise)."""

    center: tuple[float, float]
    radius: float
    start_angle: float
    sweep: float

    @property
    def length(self) -> float:
        """Length, mm."""
        return abs(self.sweep) * self.radius

    @property
    def start(self) -> tuple[float, float]:
        """Start point [x, z], mm."""
        return self._at(self.start_angle)

    @property
    def end(self) -> tuple[float, float]:
        """End point [x, z], mm."""
        return self._at(self.start_angle + self.sweep)

    def _at(self, angle: float) -> tuple[float, float]:
        return (self.center[0] + self.radius * math.cos(angle),
                self.center[1] + self.radius * math.sin(angle))

    def points(self, u: Array) -> tuple[Array, Array, Array, Array]:
        """(a, b, ta, tb) at arc lengths ``u`` (mm) from the start: position and unit tangent."""
        sign = 1.0 if self.sweep >= 0 else -1.0
        phi = self.start_angle + sign * u / self.radius
        c, s = np.cos(phi), np.sin(phi)
        return (self.center[0] + self.radius * c, self.center[1] + self.radius * s,
                -sign * s, sign * c)

    def transformed(self, offset: Array, scale: float) -> Arc:
        """The arc scaled by ``scale`` about the origin, then moved by ``offset`` (mm)."""
        return Arc(_move(self.center, offset, scale), self.radius * scale, self.start_angle,
                   self.sweep)

    @classmethod
    def through(cls, start: tuple[float, float], end: tuple[float, float],
                center: tuple[float, float], direction: str) -> Arc:
        """The arc from ``start`` to ``end`` around ``center``, ``"cw"`` or ``"ccw"``."""
        r0 = math.dist(start, center)
        r1 = math.dist(end, center)
        if r0 == 0:
            raise InvalidInputError("an arc's start coincides with its centre", name="center")
        if abs(r1 - r0) > ARC_TOLERANCE * max(1.0, r0):
            raise InvalidInputError(f"the arc's end is {r1:.6f} mm from the centre but its start "
                                    f"{r0:.6f} mm: not on one circle", name="to")
        a0 = math.atan2(start[1] - center[1], start[0] - center[0])
        a1 = math.atan2(end[1] - center[1], end[0] - center[0])
        sweep = a1 - a0
        if direction == "ccw":
            sweep = sweep % (2 * math.pi) or 2 * math.pi
        elif direction == "cw":
            sweep = -((-sweep) % (2 * math.pi) or 2 * math.pi)
        else:
            raise InvalidInputError(f"direction must be 'cw' or 'ccw', got {direction!r}",
                                    name="direction")
        return cls(center, r0, a0, sweep)


def _move(p: tuple[float, float], offset: Array, scale: float) -> tuple[float, float]:
    return (float(offset[0] + scale * p[0]), float(offset[1] + scale * p[1]))


Segment = Line | Arc


@dataclasses.dataclass(frozen=True)
class CuttingPath:
    """A chain of segments in one frame.

    Attributes
    ----------
    segments : tuple of Line | Arc
    frame : str
        ``"device"`` or ``"home"``.
    reference : tuple of float
        The template's reference point, (a, b) mm in the plane (the joint when adapted).
    template : bool
    source : str
    """

    segments: tuple[Segment, ...]
    frame: str = "home"
    reference: tuple[float, float] = (0.0, 0.0)
    template: bool = False
    source: str = "<memory>"

    def __post_init__(self) -> None:
        if not self.segments:
            raise InvalidInputError("a path needs at least one segment", name="segments")
        if self.frame not in ("device", "home"):
            raise InvalidInputError(f"frame must be 'device' or 'home', got {self.frame!r}",
                                    name="frame")
        for k, seg in enumerate(self.segments):
            if seg.length <= 0:
                raise InvalidInputError(f"segment {k + 1} has zero length", name="segments")

    @property
    def lengths(self) -> Array:
        """Length of every segment, mm."""
        return np.array([s.length for s in self.segments])

    @property
    def length(self) -> float:
        """Total length, mm."""
        return float(self.lengths.sum())

    @property
    def start(self) -> tuple[float, float]:
        """Where the path starts, (a, b) mm in the plane."""
        return self.segments[0].start

    def corners(self, *, tolerance_deg: float = 0.5) -> Array:
        """Arc lengths (mm) of the joints where the tangent turns by more than ``tolerance_deg``.

        The blade must stop at these: a direction change at speed needs infinite acceleration.
        """
        edges = np.cumsum(self.lengths)[:-1]
        out = []
        for k, s in enumerate(edges):
            _, _, tx0, tz0 = self.segments[k].points(np.array([self.segments[k].length]))
            _, _, tx1, tz1 = self.segments[k + 1].points(np.array([0.0]))
            turn = np.degrees(np.arccos(np.clip(tx0[0] * tx1[0] + tz0[0] * tz1[0], -1.0, 1.0)))
            if turn > tolerance_deg:
                out.append(s)
        return np.array(out)

    def pieces(self, *, tolerance_deg: float = 0.5) -> Array:
        """Lengths (mm) of the smooth pieces between corners (the profile's rest-to-rest moves)."""
        cuts = np.concatenate([[0.0], self.corners(tolerance_deg=tolerance_deg), [self.length]])
        return np.diff(cuts)

    def segment_of(self, s: ArrayLike) -> NDArray[np.intp]:
        """0-based index of the segment holding each arc length ``s`` (mm)."""
        edges = np.cumsum(self.lengths)
        return np.minimum(np.searchsorted(edges, np.asarray(s, float), side="right"),
                          len(self.segments) - 1)

    def evaluate(self, s: ArrayLike) -> tuple[Array, Array, Array, Array]:
        """(a, b, ta, tb) at arc lengths ``s`` (mm, clipped to the path): point and unit tangent.

        One vectorized evaluation per segment, none per point.
        """
        sv = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        idx = self.segment_of(sv)
        starts = np.concatenate([[0.0], np.cumsum(self.lengths)[:-1]])
        out = [np.empty_like(sv) for _ in range(4)]
        for k, seg in enumerate(self.segments):
            mask = idx == k
            if mask.any():
                u = np.minimum(sv[mask] - starts[k], seg.length)
                for o, v in zip(out, seg.points(u), strict=True):
                    o[mask] = v
        return out[0], out[1], out[2], out[3]

    def adapted(self, joint: ArrayLike, scale: float = 1.0) -> CuttingPath:
        """This template placed on one bird: joint location (a, b) mm in the plane (the path's
        frame), and a size scale."""
        if not (SCALE_RANGE[0] <= scale <= SCALE_RANGE[1]):
            raise InvalidInputError(f"scale must lie in [{SCALE_RANGE[0]:g}, {SCALE_RANGE[1]:g}] "
                                    f"(a bird's size relative to the template's), got {scale:g}",
                                    name="scale")
        j = np.asarray(joint, dtype=np.float64).reshape(2)
        offset = j - scale * np.asarray(self.reference)
        return dataclasses.replace(self, segments=tuple(s.transformed(offset, scale)
                                                        for s in self.segments),
                                   reference=(float(j[0]), float(j[1])), template=False)


def _pair(v: Any, where: str, source: str) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2 and all(
            isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c)
            and abs(c) <= MAX_COORDINATE for c in v)):
        raise PathFileError(f"{source}, {where}: expected [x, z] in mm (each within "
                            f"+-{MAX_COORDINATE:g}), got {v!r}")
    return (float(v[0]), float(v[1]))


def _from_toml(path: Path) -> CuttingPath:
    src = str(path)
    try:
        doc = tomllib.loads(read_input(path).decode("utf-8"))
    except OSError as e:
        raise PathFileError(f"{src}: cannot read: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise PathFileError(f"{src}: not UTF-8 text (byte {e.start}); a path file is TOML in "
                            "UTF-8") from None
    except tomllib.TOMLDecodeError as e:
        raise PathFileError(f"{src}: not valid TOML: {e}") from None
    known = {"frame", "template", "reference", "start", "segments", "name", "description"}
    for key in doc:
        if key not in known:
            raise PathFileError(f"{src}: unknown key '{key}' (expected one of: "
                                f"{', '.join(sorted(known))})")
    for key in ("frame", "name", "description"):
        if key in doc and not isinstance(doc[key], str):
            raise PathFileError(f"{src}: '{key}' must be a text (a quoted string), got "
                                f"{_shown(doc[key])}")
    if not isinstance(doc.get("template", False), bool):
        raise PathFileError(f"{src}: 'template' must be true or false, got "
                            f"{_shown(doc['template'])}")
    current = _pair(doc.get("start"), "start", src)
    segs: list[Segment] = []
    for k, seg in enumerate(_segment_tables(doc.get("segments", []), src)):
        where = f"segment {k + 1}"
        kind = seg.get("type")
        keys = _SEGMENT_KEYS.get(kind) if isinstance(kind, str) else None
        if keys is None:
            raise PathFileError(f"{src}, {where}: type must be 'line' or 'arc', got "
                                f"{_shown(kind)}")
        for key in seg:
            if key not in keys:
                raise PathFileError(f"{src}, {where}: unknown key '{key}' ({kind} segments have: "
                                    f"{', '.join(keys)})")
        to = _pair(seg.get("to"), f"{where} 'to'", src)
        try:
            if kind == "line":
                segs.append(Line(current, to))
            else:
                direction = seg.get("direction", "")
                if not isinstance(direction, str):
                    raise PathFileError(f"{src}, {where}: 'direction' must be \"cw\" or "
                                        f"\"ccw\", got {_shown(direction)}")
                segs.append(Arc.through(current, to, _pair(seg.get("center"),
                                                          f"{where} 'center'", src),
                                        direction))
        except InvalidInputError as e:
            raise PathFileError(f"{src}, {where}: {e}") from None
        current = to
    try:
        return CuttingPath(tuple(segs), frame=doc.get("frame", "home"),
                           reference=_pair(doc.get("reference", [0.0, 0.0]), "reference", src),
                           template=doc.get("template", False), source=src)
    except InvalidInputError as e:
        raise PathFileError(f"{src}: {e}") from None


#: The keys of each kind of segment table.
_SEGMENT_KEYS = {"line": ("type", "to"), "arc": ("type", "to", "center", "direction")}


def _shown(value: Any) -> str:
    """A TOML value in a message: its repr (cut to 60 characters) and its TOML type."""
    kind = {str: "a string", int: "an integer", float: "a number", bool: "a boolean",
            list: "an array", dict: "a table"}.get(type(value), type(value).__name__)
    text = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
    return f"{kind}, {text}"


def _segment_tables(segments: Any, src: str) -> list[dict[str, Any]]:
    """``segments`` as the list of tables it must be (``[[segments]]`` blocks).

    Raises
    ------
    PathFileError
        A string, a number, one table or a list of anything but tables, named.
    """
    how = ("an array of tables: one [[segments]] block per segment, each with type = "
           "\"line\" or \"arc\" and to = [a, b]")
    if not isinstance(segments, list):
        raise PathFileError(f"{src}: 'segments' must be {how}; got {_shown(segments)}")
    for k, seg in enumerate(segments):
        if not isinstance(seg, dict):
            raise PathFileError(f"{src}: 'segments' must be {how}; its item {k + 1} is "
                                f"{_shown(seg)}")
    return segments


def _from_csv(path: Path, frame: str, axes: tuple[str, str]) -> CuttingPath:
    header, rows, src = read_table(path)
    a, b = axes
    for c in ("type", a, b):
        if c not in header:
            raise DatasetError(f"missing column '{c}'", path=src, column=c)
    refuse_unknown_columns(header, ("type", a, b, f"c{a}", f"c{b}", "direction"), src)
    segs: list[Segment] = []
    current: tuple[float, float] | None = None
    for line, cells in rows:
        get = dict(zip(header, cells, strict=True))
        row_kind = get["type"].lower()
        row_to = (coordinate(get[a], path=src, line=line, column=a),
                  coordinate(get[b], path=src, line=line, column=b))
        if current is None:
            if row_kind != "start":
                raise DatasetError("the first row must be 'start'", path=src, line=line,
                                   column="type")
        elif row_kind == "line":
            segs.append(Line(current, row_to))
        elif row_kind == "arc":
            centre = (coordinate(get.get(f"c{a}", ""), path=src, line=line, column=f"c{a}"),
                      coordinate(get.get(f"c{b}", ""), path=src, line=line, column=f"c{b}"))
            try:
                segs.append(Arc.through(current, row_to, centre,
                                        get.get("direction", "").lower()))
            except InvalidInputError as e:
                raise DatasetError(str(e), path=src, line=line, column="direction") from None
        else:
            raise DatasetError(f"type '{row_kind}' is not start, line or arc", path=src,
                               line=line, column="type")
        current = row_to
    try:
        return CuttingPath(tuple(segs), frame=frame, source=src)
    except InvalidInputError as e:
        raise DatasetError(str(e), path=src) from None


def load_path(path: str | Path, *, frame: str = "home",
              axes: tuple[str, str] = ("x", "z")) -> CuttingPath:
    """Read a path from TOML (``.toml``) or CSV; ``frame`` applies to CSV files, whose
    coordinate columns are named ``axes`` (the mechanism's outputs)."""
    p = Path(path)
    if p.suffix.lower() == ".toml":
        return _from_toml(p)
    if not p.exists():
        raise DatasetError("cannot read: No such file or directory", path=str(p))
    return _from_csv(p, frame, axes)
