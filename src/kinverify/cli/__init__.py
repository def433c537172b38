"""The ``kinverify`` command line: parses, calls the library, formats. Nothing else.

One module per domain registers its commands on the group of :mod:`._common`:
:mod:`.kinematics` (device, fk, ik, workspace), :mod:`.verify` (the main job),
:mod:`.statistics` (gauge, analyze), :mod:`.metrology` (tcp, frame, frame-check,
repeatability) and :mod:`.motion` (plan, simulate, design).
"""

from __future__ import annotations

from . import kinematics, metrology, motion, statistics, verify
from ._common import cli, main

__all__ = ["cli", "kinematics", "main", "metrology", "motion", "statistics", "verify"]
