"""The joint-cutting device: a planar two-link cutter driven by two linear actuators.

- :mod:`.geometry`: :class:`DeviceGeometry`, the immutable validated value of its dimensions;
- :mod:`.mechanism`: :class:`JointCutter`, the device behind the mechanism seam;
- :mod:`.device_file`: the whole device file (geometry, encoders, strokes, frames, parameters,
  limits, servo), read and written;
- :mod:`.drive`: the actuators' servo parameters;
- :mod:`.kinematics`: vectorized FK/IK between counts, lengths, angles and the blade's C and E
  (the posture, forward, inverse), over :mod:`.encoders` (counts <-> lengths, the strokes),
  :mod:`.joint_angles` (lengths <-> angles), :mod:`.blade_points` (angles <-> C, E) and
  :mod:`._evaluation` (broadcasting, blocks, the invalid elements);
- :mod:`._kernels`: the trig-free closed forms, one source for arrays and floats;
- :mod:`._validity`: the slow path that words why a posture is invalid;
- :mod:`.scalar`: the single-point fast path;
- :mod:`.velocity`: Jacobians, rates, singularity measures;
- :mod:`.workspace`: the workspace of C within the strokes;
- :mod:`.frames`: device frame <-> home frame.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from .device_file import default_geometry, load_device, load_geometry
from .geometry import DeviceGeometry
from .mechanism import JointCutter

__all__ = ["DeviceGeometry", "JointCutter", "default_geometry", "load_device", "load_geometry"]
