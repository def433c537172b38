"""The embedded example: the seed paper's measurement tables, shipped inside the package.

- ``paper_coordinate_measurements.csv``: Table 3 in long form (home frame, mm).
- ``paper_gauge_study.csv``: Table 1 (gauge distances, mm).
- ``joint_cut.toml``: a joint-cut path template for the default device (ours, not the paper's).

Their provenance comments (lines starting with ``#``) are kept in the files.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["COORDINATES_FILE", "GAUGE_FILE", "JOINT_CUT_FILE", "example_path"]

COORDINATES_FILE = "paper_coordinate_measurements.csv"
GAUGE_FILE = "paper_gauge_study.csv"
#: A joint-cut path template for the default device (not from the paper).
JOINT_CUT_FILE = "joint_cut.toml"


def example_path(name: str) -> Path:
    """Path of an embedded example file (inside the installed package)."""
    return Path(str(resources.files("kinverify.data").joinpath(name)))
