"""Recorded positions from CSV files or RAPID modules, for the metrology commands.

CSV (``.csv``): a header, ``#`` comments allowed. Points: ``x, y, z`` (mm) and optionally
``name``. Poses add ``q1, q2, q3, q4`` (RAPID order, q1 scalar). Anything else is read as
RAPID: every initialized robtarget, in declaration order.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ..csvfile import MAX_COORDINATE, coordinate, number, read_table, refuse_unknown_columns
from ..errors import DatasetError, InvalidInputError
from ..rotations import rotation_from_rapid_quaternion
from .rapid import RobTarget, load_rapid

__all__ = ["Recorded", "is_csv", "read_points", "read_poses"]


@dataclasses.dataclass(frozen=True)
class Recorded:
    """Named recorded positions (mm) and, for poses, orientations."""

    names: tuple[str, ...]
    positions: NDArray[np.float64]
    rotations: Rotation | None
    source: str

    @property
    def orientations(self) -> Rotation:
        """The recorded orientations (poses only).

        Raises
        ------
        DatasetError
            The file recorded positions only.
        """
        if self.rotations is None:
            raise DatasetError("the file records positions only, no orientations",
                               path=self.source)
        return self.rotations

    def position(self, name: str) -> NDArray[np.float64]:
        """The position named ``name`` (case-insensitive), mm."""
        for n, p in zip(self.names, self.positions, strict=True):
            if n.lower() == name.lower():
                return p
        raise DatasetError(f"no position named '{name}' (found: {', '.join(self.names)})",
                           path=self.source)


def is_csv(path: Path) -> bool:
    """Whether a file is read as CSV (by its suffix); anything else is RAPID."""
    return path.suffix.lower() == ".csv"


def _read_csv(path: Path, with_rotation: bool) -> Recorded:
    header, rows, src = read_table(path)
    needed = ["x", "y", "z"] + (["q1", "q2", "q3", "q4"] if with_rotation else [])
    for c in needed:
        if c not in header:
            raise DatasetError(f"missing column '{c}' (needed: {', '.join(needed)})", path=src,
                               column=c)
    refuse_unknown_columns(header, ["name", *needed] if with_rotation else
                           ["name", *needed, "q1", "q2", "q3", "q4"], src)
    if not rows:
        raise DatasetError("no rows after the header", path=src)
    names, pos, quats = [], [], []
    for i, (line, cells) in enumerate(rows):
        get = dict(zip(header, cells, strict=True))
        names.append(get.get("name") or str(i + 1))
        pos.append([coordinate(get[c], path=src, line=line, column=c) for c in "xyz"])
        if with_rotation:
            q = [number(get[c], path=src, line=line, column=c) for c in ("q1", "q2", "q3", "q4")]
            try:
                rotation_from_rapid_quaternion(q)
            except InvalidInputError as e:
                raise DatasetError(str(e), path=src, line=line, column="q1") from None
            quats.append(q)
    if "name" in header:
        first: dict[str, int] = {}
        for (line, _), name in zip(rows, names, strict=True):
            if name.lower() in first:
                raise DatasetError(f"name '{name}' is also on line {first[name.lower()]}: each "
                                   "recorded position needs its own name", path=src, line=line,
                                   column="name")
            first[name.lower()] = line
    rot = rotation_from_rapid_quaternion(np.array(quats)) if with_rotation else None
    return Recorded(tuple(names), np.array(pos), rot, src)


def _robtargets(p: Path) -> tuple[RobTarget, ...]:
    module = load_rapid(p)
    if not module.robtargets:
        raise DatasetError("no initialized robtarget declarations", path=str(p))
    seen: dict[str, RobTarget] = {}
    for r in module.robtargets:
        if r.name.lower() in seen:
            raise DatasetError(f"robtarget {r.name} is declared twice (also on line "
                               f"{seen[r.name.lower()].line}): RAPID refuses that, and so does "
                               "kinverify", path=str(p), line=r.line)
        seen[r.name.lower()] = r
        if np.abs(r.trans).max() > MAX_COORDINATE:
            raise DatasetError(f"robtarget {r.name}'s position {r.trans.tolist()} is beyond "
                               f"+-{MAX_COORDINATE:g} mm: not a position in a robot cell",
                               path=str(p), line=r.line)
    return module.robtargets


def read_points(path: str | Path) -> Recorded:
    """Recorded points (TCP positions), mm, from CSV or RAPID."""
    p = Path(path)
    if is_csv(p):
        return _read_csv(p, with_rotation=False)
    targets = _robtargets(p)
    return Recorded(tuple(r.name for r in targets), np.array([r.trans for r in targets]), None,
                    str(p))


def read_poses(path: str | Path, *, require_tool0: bool = True) -> Recorded:
    """Recorded flange poses (position mm, orientation) from CSV or RAPID.

    A robtarget that a Move instruction uses with a tool other than ``tool0`` holds the TCP's
    pose, not the flange's: it is refused when ``require_tool0``.
    """
    p = Path(path)
    if is_csv(p):
        return _read_csv(p, with_rotation=True)
    targets = _robtargets(p)
    if require_tool0:
        for r in targets:
            if r.tool is not None and r.tool.lower() != "tool0":
                raise DatasetError(f"robtarget {r.name} is used with tool {r.tool}, not tool0: "
                                   "its pose is that tool's TCP, not the flange (record the "
                                   "calibration poses with tool0)", path=str(p), line=r.line)
    return Recorded(tuple(r.name for r in targets), np.array([r.trans for r in targets]),
                    rotation_from_rapid_quaternion(np.array([r.rot for r in targets])), str(p))
