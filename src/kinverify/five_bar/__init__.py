"""The planar five-bar (5R) parallel mechanism, the closed loop of DexTAR-type robots.

- :mod:`.kinematics`: FK by circle intersection, IK per leg, both Jacobians, singularities;
- :mod:`.linkage`: :class:`~.linkage.FiveBarLinkage`, the closed chain at the seam (its
  dimensions, modes and strokes; forward, inverse, Jacobians, singularities);
- :mod:`.mechanism`: :class:`FiveBar`, the mechanism behind the seam: the linkage as a device;
- :mod:`.workspace`: the region P reaches in its working mode;
- :mod:`.device_file`: its device file, read and written.

Conventions (modes, angles, offsets): ``docs/conventions.md``.
"""

from __future__ import annotations

from .linkage import FiveBarSingularity
from .mechanism import FiveBar

__all__ = ["FiveBar", "FiveBarSingularity"]
