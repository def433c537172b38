"""kinverify: kinematics and kinematics verification of a joint-cutting device, and of any
mechanism whose forward model can be written down.

The public API is re-exported here, each name imported from its module when first asked for
(``import kinverify`` alone loads no numpy: the command line starts without it); conventions
are in ``docs/conventions.md``.

- the mechanism seam: :class:`Mechanism` (the protocol), :class:`ParameterSet`,
  :class:`JointCutter`, :class:`FiveBar`, :func:`load_mechanism` (the kinematics of a device
  file of any kind);
- the device: :func:`load_device` gives a :class:`Device`, the mechanism with what its file
  says about it (acceptance, uncertainty table, a :class:`CalibrationRecord`, text, SHA-256);
- the joint cutter's direct kinematics: :class:`DeviceGeometry`, :func:`forward`,
  :func:`inverse` and the ``a_from_b`` conversions (more in :mod:`kinverify.joint_cutter`);
- the main jobs, for a script or a notebook, imported when first asked for (``import
  kinverify`` stays fast): :func:`analyze`, :func:`verify`, :func:`calibrate`
  (:mod:`kinverify.jobs`), :func:`verify_campaign` (:mod:`kinverify.verifying`: a campaign
  from a file, in memory or in a store, with its traceability), ``uncertainty(...)`` (the
  package :mod:`kinverify.uncertainty`, callable:
  :func:`kinverify.uncertainty.study.uncertainty`), and the loaders
  :func:`load_measurements`, :func:`load_gauge_study`, :func:`example_path`
  (:mod:`kinverify.loaders`). Their results show a short ``repr``, an HTML table in Jupyter
  and ``to_frame()`` (pandas).
"""

from __future__ import annotations

import importlib as _importlib
from importlib.util import find_spec as _find_spec
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

from ._version import __version__
from .errors import (
    DeviceFileError,
    InvalidInputError,
    KinverifyError,
    SingularPostureError,
    StrokeLimitError,
    UnreachableError,
)

if _TYPE_CHECKING:
    from .calibration_record import CalibrationRecord
    from .device import Device, load_device
    from .device_file import device_file_text, load_mechanism, write_device_file
    from .five_bar import FiveBar
    from .jobs import analyze, calibrate, verify
    from .joint_cutter import JointCutter
    from .joint_cutter.blade_points import (
        angles_from_centre,
        angles_from_edge,
        centre_from_angles,
        edge_from_angles,
    )
    from .joint_cutter.device_file import default_geometry, load_geometry
    from .joint_cutter.encoders import counts_from_lengths, lengths_from_counts
    from .joint_cutter.frames import device_from_home, home_from_device
    from .joint_cutter.geometry import DeviceGeometry
    from .joint_cutter.joint_angles import angles_from_lengths, lengths_from_angles
    from .joint_cutter.kinematics import (
        Posture,
        centre_from_counts,
        counts_from_centre,
        forward,
        inverse,
    )
    from .loaders import example_path, load_gauge_study, load_measurements
    from .mechanism import (
        Coordinate,
        Mechanism,
        MechanismBase,
        Parameter,
        ParameterSet,
        PlanarMechanism,
        as_mechanism,
    )
    from .verifying import StoredCampaign, VerifiedCampaign, verify_campaign

#: The names imported when first asked for, and the module of each (``uncertainty``: the
#: package itself, callable): every name that needs numpy, so that the command line's start
#: (``kinverify --help``) and ``import kinverify`` load none.
_LAZY = {
    "CalibrationRecord": ".calibration_record",
    "Device": ".device", "load_device": ".device",
    **dict.fromkeys(("device_file_text", "load_mechanism", "write_device_file"), ".device_file"),
    "FiveBar": ".five_bar",
    "JointCutter": ".joint_cutter",
    **dict.fromkeys(("default_geometry", "load_geometry"), ".joint_cutter.device_file"),
    **dict.fromkeys(("device_from_home", "home_from_device"), ".joint_cutter.frames"),
    "DeviceGeometry": ".joint_cutter.geometry",
    **dict.fromkeys(("angles_from_centre", "angles_from_edge", "centre_from_angles",
                     "edge_from_angles"), ".joint_cutter.blade_points"),
    **dict.fromkeys(("counts_from_lengths", "lengths_from_counts"), ".joint_cutter.encoders"),
    **dict.fromkeys(("angles_from_lengths", "lengths_from_angles"), ".joint_cutter.joint_angles"),
    **dict.fromkeys(("Posture", "centre_from_counts", "counts_from_centre", "forward",
                     "inverse"), ".joint_cutter.kinematics"),
    **dict.fromkeys(("Coordinate", "Mechanism", "MechanismBase", "Parameter", "ParameterSet",
                     "PlanarMechanism", "as_mechanism"), ".mechanism"),
    "analyze": ".jobs", "calibrate": ".jobs", "verify": ".jobs",
    "example_path": ".loaders", "load_gauge_study": ".loaders",
    "load_measurements": ".loaders", "uncertainty": None,
    **dict.fromkeys(("StoredCampaign", "VerifiedCampaign", "verify_campaign"), ".verifying"),
}

__all__ = [
    "CalibrationRecord",
    "Coordinate",
    "Device",
    "DeviceFileError",
    "DeviceGeometry",
    "FiveBar",
    "InvalidInputError",
    "JointCutter",
    "KinverifyError",
    "Mechanism",
    "MechanismBase",
    "Parameter",
    "ParameterSet",
    "PlanarMechanism",
    "Posture",
    "SingularPostureError",
    "StoredCampaign",
    "StrokeLimitError",
    "UnreachableError",
    "VerifiedCampaign",
    "__version__",
    "analyze",
    "angles_from_centre",
    "angles_from_edge",
    "angles_from_lengths",
    "as_mechanism",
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
    "load_device",
    "load_gauge_study",
    "load_geometry",
    "load_measurements",
    "load_mechanism",
    "uncertainty",
    "verify",
    "verify_campaign",
    "write_device_file",
]


def __getattr__(name: str) -> _Any:
    """The public names, imported when first asked for (``from kinverify import X`` too; the
    heavy libraries a job uses, later still: when it runs)."""
    if name in _LAZY:
        where = _LAZY[name]
        if where is None:   # a package: importing it binds it here
            return _importlib.import_module(f".{name}", __name__)
        value = getattr(_importlib.import_module(where, __name__), name)
        globals()[name] = value   # the next look-up is an ordinary attribute's
        return value
    if not name.startswith("_") and _find_spec(f"{__name__}.{name}") is not None:
        return _importlib.import_module(f".{name}", __name__)   # kv.joint_cutter.scalar
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names, those imported when first asked for too, and the subpackages
    already imported: for ``dir()`` and a notebook's tab completion."""
    return sorted(set(__all__) | {k for k in globals() if not k.startswith("_")})


# `from __future__ import annotations` binds a name a user would only trip over
del annotations
