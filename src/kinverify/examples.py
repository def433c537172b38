"""The embedded example: the seed paper's measurement tables, shipped inside the package.

- ``paper_coordinate_measurements.csv``: Table 3 in long form (home frame, mm).
- ``paper_gauge_study.csv``: Table 1 (gauge distances, mm).
- ``joint_cut.toml``: a joint-cut path template for the default device (ours, not the paper's).

Their provenance comments (lines starting with ``#``) are kept in the files.
"""

from __future__ import annotations

import csv
import dataclasses
from importlib import resources
from pathlib import Path

__all__ = ["COORDINATES_FILE", "GAUGE_FILE", "JOINT_CUT_FILE", "Target", "example_path",
           "paper_targets"]

COORDINATES_FILE = "paper_coordinate_measurements.csv"
GAUGE_FILE = "paper_gauge_study.csv"
#: A joint-cut path template for the default device (not from the paper).
JOINT_CUT_FILE = "joint_cut.toml"


def example_path(name: str) -> Path:
    """Path of an embedded example file (inside the installed package)."""
    return Path(str(resources.files("kinverify.data").joinpath(name)))


@dataclasses.dataclass(frozen=True)
class Target:
    """One commanded point of the paper's campaign, (x, z) mm in the home frame."""

    point: str
    role: str
    description: str
    x: float
    z: float


def paper_targets() -> list[Target]:
    """The five distinct commanded points of the paper's Table 3, in table order."""
    with example_path(COORDINATES_FILE).open(encoding="utf-8", newline="") as fh:
        rows = csv.DictReader(line for line in fh if not line.startswith("#"))
        seen: dict[str, Target] = {}
        for row in rows:
            seen.setdefault(row["point"], Target(row["point"], row["role"], row["description"],
                                                 float(row["nominal_x"]), float(row["nominal_z"])))
    return list(seen.values())
