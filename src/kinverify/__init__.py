"""kinverify: kinematics and kinematics verification of a joint-cutting device, and of any
mechanism whose forward model can be written down.

The public API is re-exported here, each name imported from its module when first asked for
(``import kinverify`` alone loads no numpy: the command line starts without it); conventions
are in ``docs/conventions.md``.

- the mechanism seam: :class:`Mechanism` (the protocol), :class:`ParameterSet`,
  :class:`JointCutter`, :class:`FiveBar`, :func:`load_mechanism` (a device file of any kind);
- the joint cutter's direct kinematics: :class:`DeviceGeometry`, :func:`forward`,
  :func:`inverse` and the ``a_from_b`` conversions (more in :mod:`kinverify.joint_cutter`).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__
from .errors import (
    DeviceFileError,
    InvalidInputError,
    KinverifyError,
    SingularPostureError,
    StrokeLimitError,
    UnreachableError,
)

if TYPE_CHECKING:
    from .device_file import device_file_text, load_mechanism, write_device_file
    from .five_bar import FiveBar
    from .joint_cutter import JointCutter
    from .joint_cutter.device_file import default_geometry, load_geometry
    from .joint_cutter.frames import device_from_home, home_from_device
    from .joint_cutter.geometry import DeviceGeometry
    from .joint_cutter.kinematics import (
        Posture,
        angles_from_centre,
        angles_from_edge,
        angles_from_lengths,
        centre_from_angles,
        centre_from_counts,
        counts_from_centre,
        counts_from_lengths,
        edge_from_angles,
        forward,
        inverse,
        lengths_from_angles,
        lengths_from_counts,
    )
    from .mechanism import Coordinate, Mechanism, Parameter, ParameterSet, PlanarMechanism

__all__ = [
    "Coordinate",
    "DeviceFileError",
    "DeviceGeometry",
    "FiveBar",
    "InvalidInputError",
    "JointCutter",
    "KinverifyError",
    "Mechanism",
    "Parameter",
    "ParameterSet",
    "PlanarMechanism",
    "Posture",
    "SingularPostureError",
    "StrokeLimitError",
    "UnreachableError",
    "__version__",
    "angles_from_centre",
    "angles_from_edge",
    "angles_from_lengths",
    "centre_from_angles",
    "centre_from_counts",
    "counts_from_centre",
    "counts_from_lengths",
    "default_geometry",
    "device_file_text",
    "device_from_home",
    "edge_from_angles",
    "forward",
    "home_from_device",
    "inverse",
    "lengths_from_angles",
    "lengths_from_counts",
    "load_geometry",
    "load_mechanism",
    "write_device_file",
]

#: Where each name that needs numpy lives: imported when first asked for, so that the command
#: line's start (``kinverify --help``) and ``import kinverify`` load no numpy.
_WHERE = {
    **dict.fromkeys(("device_file_text", "load_mechanism", "write_device_file"), ".device_file"),
    "FiveBar": ".five_bar",
    "JointCutter": ".joint_cutter",
    **dict.fromkeys(("default_geometry", "load_geometry"), ".joint_cutter.device_file"),
    **dict.fromkeys(("device_from_home", "home_from_device"), ".joint_cutter.frames"),
    "DeviceGeometry": ".joint_cutter.geometry",
    **dict.fromkeys(("Posture", "angles_from_centre", "angles_from_edge", "angles_from_lengths",
                     "centre_from_angles", "centre_from_counts", "counts_from_centre",
                     "counts_from_lengths", "edge_from_angles", "forward", "inverse",
                     "lengths_from_angles", "lengths_from_counts"), ".joint_cutter.kinematics"),
    **dict.fromkeys(("Coordinate", "Mechanism", "Parameter", "ParameterSet",
                     "PlanarMechanism"), ".mechanism"),
}


def __dir__() -> list[str]:
    """What the package offers (its parts are imported when first asked for): for
    ``dir()`` and a notebook's tab completion."""
    return sorted(__all__)


def __getattr__(name: str) -> Any:
    """Import a part when it is first asked for (``from kinverify import X`` too); it is kept
    here, so the next look-up is an ordinary attribute's."""
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# `from __future__ import annotations` binds a name a user would only trip over
del annotations
