"""kinverify: kinematics and kinematics verification of a joint-cutting device, and of any
mechanism whose forward model can be written down.

The public API is re-exported here; conventions are in ``docs/conventions.md``.

- the mechanism seam: :class:`Mechanism` (the protocol), :class:`ParameterSet`,
  :class:`JointCutter`, :class:`FiveBar`, :func:`load_mechanism` (a device file of any kind);
- the joint cutter's direct kinematics: :class:`DeviceGeometry`, :func:`forward`,
  :func:`inverse` and the ``a_from_b`` conversions (more in :mod:`kinverify.joint_cutter`);
- the main jobs, for a script or a notebook, imported when first asked for (``import
  kinverify`` stays as fast as it was): :func:`analyze`, :func:`verify`, :func:`calibrate`
  (:mod:`kinverify.jobs`), ``uncertainty(...)`` (the package :mod:`kinverify.uncertainty`,
  callable: :func:`kinverify.uncertainty.study.uncertainty`), and the loaders
  :func:`load_measurements`, :func:`load_gauge_study`, :func:`example_path`
  (:mod:`kinverify.loaders`). Their results show a short ``repr``, an HTML table in Jupyter
  and ``to_frame()`` (pandas).
"""

from __future__ import annotations

import importlib as _importlib
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

from ._version import __version__
from .device_file import device_file_text, load_mechanism, write_device_file
from .errors import (
    DeviceFileError,
    InvalidInputError,
    KinverifyError,
    SingularPostureError,
    StrokeLimitError,
    UnreachableError,
)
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

if _TYPE_CHECKING:
    from .jobs import analyze, calibrate, verify
    from .loaders import example_path, load_gauge_study, load_measurements

#: The names imported when first asked for, and the module of each (``uncertainty``: the
#: package itself, callable).
_LAZY = {"analyze": ".jobs", "calibrate": ".jobs", "verify": ".jobs",
         "example_path": ".loaders", "load_gauge_study": ".loaders",
         "load_measurements": ".loaders", "uncertainty": None}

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
    "analyze",
    "angles_from_centre",
    "angles_from_edge",
    "angles_from_lengths",
    "calibrate",
    "centre_from_angles",
    "centre_from_counts",
    "counts_from_centre",
    "counts_from_lengths",
    "default_geometry",
    "device_file_text",
    "device_from_home",
    "edge_from_angles",
    "example_path",
    "forward",
    "home_from_device",
    "inverse",
    "lengths_from_angles",
    "lengths_from_counts",
    "load_gauge_study",
    "load_geometry",
    "load_measurements",
    "load_mechanism",
    "uncertainty",
    "verify",
    "write_device_file",
]



def __getattr__(name: str) -> _Any:
    """The main jobs and the loaders, imported when first asked for (the heavy libraries
    they use, later still: when a job runs)."""
    if name in _LAZY:
        where = _LAZY[name]
        if where is None:   # a package: importing it binds it here
            return _importlib.import_module(f".{name}", __name__)
        return getattr(_importlib.import_module(where, __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names, those imported when first asked for too, and the subpackages
    already imported: for ``dir()`` and a notebook's tab completion."""
    return sorted(set(__all__) | {k for k in globals() if not k.startswith("_")})


# `from __future__ import annotations` binds a name a user would only trip over
del annotations
