"""The joint cutter's device file: read and written whole.

Layout (TOML; units in the comments; ``[mechanism]``, ``[frames]``, ``[parameters]``,
``[limits]`` and ``[servo]`` optional)::

    name = "my cutter"
    description = "line 3, installed 2026"

    [mechanism]
    kind = "joint_cutter"     # the default when the table is absent

    [geometry]  # mm
    R = 150.0
    L = 200.0
    L2 = 100.0
    R1 = 120.0
    r1_home = 180.0
    Rc = 25.0

    [encoders]  # kappa in mm per count; offsets in counts (default 0)
    kappa1 = 0.0025
    kappa2 = 0.0025
    e1_offset = 0.0           # r1 = r1_home + kappa1 (E1 + e1_offset)
    e2_offset = 0.0

    [stroke]  # [min, max] actuator length, mm
    r1 = [150.0, 210.0]
    r2 = [120.0, 180.0]

    [frames]  # origin of the home frame in the device frame, mm (default: (L, R))
    home = [200.0, 150.0]

    [parameters]  # tolerances: a +/- band, or a standard uncertainty; fixed for calibration
    R = { tolerance = 0.1 }
    L = { uncertainty = 0.05 }

    [limits]            # actuator limits, [r1, r2]
    speed = [100.0, 100.0]          # mm/s
    acceleration = [2000.0, 2000.0] # mm/s^2

    [servo]             # each actuator: DC motor + lead screw under a discrete PID
    rate = 1000.0             # control rate, Hz
    resistance = 1.0          # armature resistance, ohm
    torque_constant = 0.05    # N m / A
    back_emf = 0.05           # V s / rad
    inertia = 2.0e-5          # kg m^2, motor + screw + reflected load
    damping = 1.0e-5          # N m s / rad, viscous
    lead = 5.0                # mm per revolution (lead / kappa = counts per revolution)
    voltage_max = 24.0        # V, the amplifier's saturation
    kp = 0.01                 # V per count of error
    ki = 0.0                  # V per count-second
    kd = 0.0001               # V s per count
    kff = 1.58e-4             # V per count/s of desired speed (velocity feed-forward)
    [servo.r2]                # optional per-actuator overrides of any key above
    kp = 0.012

Without ``[limits]`` the planner reports actuator speeds without checking them; without
``[servo]`` the servo simulation is refused. :func:`to_document` writes every section the
device holds, so that reading the written text gives back every value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .. import _toml
from ..calibration_record import CALIBRATION_TABLE, CalibrationRecord
from ..errors import DeviceFileError, InvalidInputError
from ..mechanism import ActuatorLimits
from .drive import SERVO_KEYS, SERVO_POSITIVE, ServoParameters
from .geometry import DEFAULT_DEVICE_FILE, DeviceGeometry
from .mechanism import JointCutter

__all__ = ["KIND", "PARAMETER_KEYS", "SECTIONS", "default_geometry", "from_document",
           "load_device", "load_geometry", "to_document"]

KIND = "joint_cutter"
_GEOMETRY = ("R", "L", "L2", "R1", "r1_home", "Rc")
_ENCODERS = ("kappa1", "kappa2", "e1_offset", "e2_offset")
#: The joint cutter's own sections (the seam reads name, description, [mechanism] kind,
#: [acceptance], [uncertainty] and [calibration]: :mod:`kinverify.device_file`).
SECTIONS = ("geometry", "encoders", "stroke", "frames", "parameters", "limits", "servo")
#: The key of the device file that holds each kinematic parameter.
PARAMETER_KEYS = {f: f"geometry.{f}" for f in _GEOMETRY} | {f: f"encoders.{f}" for f in _ENCODERS}
# geometry field -> the key that holds it in a device file
_KEY_OF = ({f: f"geometry.{f}" for f in _GEOMETRY} | {f: f"encoders.{f}" for f in _ENCODERS}
           | {f"r{i}_{e}": f"stroke.r{i}" for i in (1, 2) for e in ("min", "max")}
           | {"home_frame": "frames.home"})


# ------------------------------------------------------------------ reading
def from_document(doc: dict[str, Any], source: str) -> JointCutter:
    """The joint cutter of its sections of a device file (those of :data:`SECTIONS` and the
    top-level ``name`` and ``description``, as the seam hands them over:
    :func:`kinverify._toml.kind_sections`).

    Raises
    ------
    DeviceFileError
        An unknown or missing key, a non-numeric, non-positive or inconsistent value; the
        message names the file, the key and the value.
    """
    name = doc.get("name", "unnamed device")
    fields: dict[str, Any] = {"name": name}
    for section, keys, required in (("geometry", _GEOMETRY, _GEOMETRY),
                                    ("encoders", _ENCODERS, ("kappa1", "kappa2"))):
        body = _toml.table(doc, section, source, known=keys)
        for k in required:
            if k not in body:
                raise DeviceFileError("missing key", key=f"{section}.{k}", value=None,
                                      source=source)
        fields.update(body)
    stroke = _toml.table(doc, "stroke", source, known=("r1", "r2"))
    for name in ("r1", "r2"):
        if name not in stroke:
            raise DeviceFileError("missing key", key=f"stroke.{name}", value=None, source=source)
        value = stroke[name]
        if not isinstance(value, list) or len(value) != 2:
            raise DeviceFileError("must be [min, max] in mm", key=f"stroke.{name}", value=value,
                                  source=source)
        fields[f"{name}_min"], fields[f"{name}_max"] = value
    frames = _toml.frames_from_table(doc, source, ("home",))
    if "home" in frames:
        fields["home_frame"] = frames["home"]
    try:
        g = DeviceGeometry(**fields)
    except InvalidInputError as e:
        key = _KEY_OF.get(e.name, e.name)
        detail = str(e).split(": ", 1)[1] if ": " in str(e) else str(e)
        bad = fields.get(e.name)
        if isinstance(bad, int) and not isinstance(bad, bool):
            bad = float(bad)
        raise DeviceFileError(detail, key=key, value=bad, source=source) from None
    limits = _limits(doc["limits"], source) if "limits" in doc else None
    servo = _servo(doc["servo"], g, source) if "servo" in doc else None
    shared = ({k: float(v) for k, v in doc["servo"].items() if k not in ("r1", "r2")}
              if servo is not None else None)
    plain = JointCutter(g, source=source)
    parameters = _toml.parameters_from_table(doc, source, plain.parameters)
    return JointCutter(g, limits=limits, servo=servo, parameters=parameters,
                       description=doc.get("description", ""), source=source,
                       servo_shared=shared)


def _limits(table: Any, source: str) -> tuple[ActuatorLimits, ActuatorLimits]:
    body = _toml.table({"limits": table}, "limits", source, known=("speed", "acceleration"))
    pairs = {}
    for key in ("speed", "acceleration"):
        v = body.get(key)
        if not isinstance(v, list) or len(v) != 2:
            raise DeviceFileError("must be [r1, r2]" if v is not None else "missing key",
                                  key=f"limits.{key}", value=v, source=source)
        pairs[key] = [_toml.number(x, f"limits.{key}", source, minimum=0.0, open_minimum=True)
                      for x in v]
    return (ActuatorLimits(pairs["speed"][0], pairs["acceleration"][0]),
            ActuatorLimits(pairs["speed"][1], pairs["acceleration"][1]))


def _servo(table: Any, g: DeviceGeometry,
           source: str) -> tuple[ServoParameters, ServoParameters]:
    if not isinstance(table, dict):
        raise DeviceFileError("must be a table [servo]", key="servo", value=table, source=source)
    shared = {k: v for k, v in table.items() if k not in ("r1", "r2")}
    for key, v in shared.items():
        if key not in SERVO_KEYS:
            raise DeviceFileError(f"unknown key (expected one of: {', '.join(SERVO_KEYS)}, "
                                  "r1, r2)", key=f"servo.{key}", value=v, source=source)
    out = []
    for i, name in enumerate(("r1", "r2")):
        own = table.get(name, {})
        if not isinstance(own, dict):
            raise DeviceFileError(f"must be a table [servo.{name}]", key=f"servo.{name}",
                                  value=own, source=source)
        for key, v in own.items():
            if key not in SERVO_KEYS:
                raise DeviceFileError(f"unknown key (expected one of: {', '.join(SERVO_KEYS)})",
                                      key=f"servo.{name}.{key}", value=v, source=source)
        merged = shared | own
        values = {}
        for key in SERVO_KEYS:
            where = f"servo.{name}.{key}" if key in own else f"servo.{key}"
            if key not in merged:
                raise DeviceFileError("missing key", key=f"servo.{key}", value=None,
                                      source=source)
            values[key] = _toml.number(merged[key], where, source, minimum=0.0,
                                       open_minimum=key in SERVO_POSITIVE)
        kappa = abs(g.kappa1 if i == 0 else g.kappa2)
        counts = values["lead"] / kappa
        if not math.isfinite(counts) or abs(counts - round(counts)) > 1e-6 * counts:
            raise DeviceFileError(f"lead / kappa{i + 1} = {counts:.6g} counts per revolution is "
                                  "not a whole number", key="servo.lead", value=values["lead"],
                                  source=source)
        out.append(ServoParameters(**values))
    return out[0], out[1]


def load_device(path: str | Path | None = None) -> JointCutter:
    """Read a whole joint-cutter device file; with no path, the built-in default.

    Raises
    ------
    DeviceFileError
        Naming the file, the key and the value; also a device file of another mechanism.
    """
    doc, source = _toml.read_document(path, DEFAULT_DEVICE_FILE)
    kind = doc.get("mechanism", {}).get("kind", KIND) if isinstance(doc.get("mechanism"),
                                                                    dict) else KIND
    if isinstance(kind, str) and kind != KIND:
        raise DeviceFileError(f"is a {kind} device file; this needs a joint cutter's",
                              key="mechanism.kind", value=kind, source=source)
    if kind != KIND:
        raise DeviceFileError(f"must be {KIND!r} in a joint cutter's device file",
                              key="mechanism.kind", value=kind, source=source)
    jc = from_document(_toml.kind_sections(doc, source, SECTIONS), source)
    if CALIBRATION_TABLE in doc:   # checked as every command checks it
        CalibrationRecord.from_table(doc[CALIBRATION_TABLE], source, jc.parameters, jc.frames)
    return jc


def load_geometry(path: str | Path | None = None) -> DeviceGeometry:
    """The geometry of a joint-cutter device file; with no path, the illustrative default.

    The whole file is validated (its ``[limits]`` and ``[servo]`` sections too).

    Raises
    ------
    DeviceFileError
        Unreadable TOML, an unknown or missing key, a non-numeric, non-positive or
        inconsistent value; the message names the file, the key and the value.
    """
    return load_device(path).geometry


_DEFAULT: DeviceGeometry | None = None


def default_geometry() -> DeviceGeometry:
    """The illustrative default geometry of the spec (not the paper's device, which has none)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_geometry(None)
    return _DEFAULT


# ------------------------------------------------------------------ writing
def _servo_table(servo: tuple[ServoParameters, ServoParameters],
                 shared: Mapping[str, float] | None) -> dict[str, Any]:
    """The ``[servo]`` table: the shared keys as the file had them (else the keys both
    actuators agree on, and the first actuator's value for the others), then each actuator's
    overrides of them."""
    keys = [f.name for f in dataclasses.fields(ServoParameters)]
    if shared is None:
        first = servo[0]
        shared = {k: getattr(first, k) for k in keys}
    table: dict[str, Any] = {k: shared[k] for k in keys if k in shared}
    for name, actuator in zip(("r1", "r2"), servo, strict=True):
        own = {k: getattr(actuator, k) for k in keys
               if k not in shared or getattr(actuator, k) != shared[k]}
        if own:
            table[name] = own
    return table


def to_document(jc: JointCutter) -> tuple[dict[str, Any], dict[str, str]]:
    """The device file of a joint cutter as a TOML document, and comments on its tables."""
    g = jc.geometry
    doc: dict[str, Any] = {"name": g.name}
    if jc.description:
        doc["description"] = jc.description
    doc["geometry"] = {k: getattr(g, k) for k in _GEOMETRY}
    doc["encoders"] = {"kappa1": g.kappa1, "kappa2": g.kappa2, "e1_offset": g.e1_offset,
                       "e2_offset": g.e2_offset}
    doc["stroke"] = {"r1": [g.r1_min, g.r1_max], "r2": [g.r2_min, g.r2_max]}
    if g.home_frame is not None:
        doc["frames"] = {"home": list(g.home_frame)}
    params = _toml.parameters_table(jc.parameters)
    if params:
        doc["parameters"] = params
    if jc.limits is not None:
        doc["limits"] = {"speed": [lim.speed for lim in jc.limits],
                         "acceleration": [lim.acceleration for lim in jc.limits]}
    if jc.servo is not None:
        doc["servo"] = _servo_table(jc.servo, jc.servo_shared)
    comments = {"geometry": "mm", "encoders": "kappa in mm per count, offsets in counts",
                "stroke": "[min, max] actuator length, mm",
                "frames": "origin of the home frame in the device frame, mm",
                "parameters": "tolerance = +/- band, uncertainty = standard uncertainty",
                "limits": "actuator limits [r1, r2]: speed mm/s, acceleration mm/s^2",
                "servo": "DC motor + lead screw under a discrete PID, per actuator"}
    return doc, comments
