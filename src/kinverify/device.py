"""The whole device file: geometry, actuator limits and servo parameters.

Layout (TOML; every section but ``[geometry]``, ``[encoders]`` and ``[stroke]`` optional)::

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
``[servo]`` the servo simulation is refused.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from .errors import DeviceFileError
from .geometry import DeviceGeometry, geometry_from_mapping, read_device_file

__all__ = ["ActuatorLimits", "Device", "ServoParameters", "load_device"]


@dataclasses.dataclass(frozen=True)
class ActuatorLimits:
    """Speed (mm/s) and acceleration (mm/s^2) limits of one actuator."""

    speed: float
    acceleration: float


@dataclasses.dataclass(frozen=True)
class ServoParameters:
    """One actuator's motor, lead screw, amplifier and controller (units in the module doc)."""

    rate: float
    resistance: float
    torque_constant: float
    back_emf: float
    inertia: float
    damping: float
    lead: float
    voltage_max: float
    kp: float
    ki: float
    kd: float
    kff: float


_SERVO_POSITIVE = ("rate", "resistance", "torque_constant", "back_emf", "inertia", "lead",
                   "voltage_max")
_SERVO_NONNEGATIVE = ("damping", "kp", "ki", "kd", "kff")
_SERVO_KEYS = _SERVO_POSITIVE + _SERVO_NONNEGATIVE


@dataclasses.dataclass(frozen=True)
class Device:
    """A device file: geometry, and the optional limits and servo parameters.

    Attributes
    ----------
    geometry : DeviceGeometry
    limits : tuple of ActuatorLimits (r1, r2), or None
    servo : tuple of ServoParameters (r1, r2), or None
    source : str
    """

    geometry: DeviceGeometry
    limits: tuple[ActuatorLimits, ActuatorLimits] | None
    servo: tuple[ServoParameters, ServoParameters] | None
    source: str


def _number(value: Any, key: str, source: str, *, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise DeviceFileError("must be a finite number", key=key, value=value, source=source)
    if positive and value <= 0:
        raise DeviceFileError("must be > 0", key=key, value=value, source=source)
    if not positive and value < 0:
        raise DeviceFileError("must be >= 0", key=key, value=value, source=source)
    return float(value)


def _limits(table: Any, source: str) -> tuple[ActuatorLimits, ActuatorLimits]:
    if not isinstance(table, dict):
        raise DeviceFileError("must be a table [limits]", key="limits", value=table, source=source)
    for key in table:
        if key not in ("speed", "acceleration"):
            raise DeviceFileError("unknown key (expected one of: speed, acceleration)",
                                  key=f"limits.{key}", value=table[key], source=source)
    pairs = {}
    for key in ("speed", "acceleration"):
        v = table.get(key)
        if not isinstance(v, list) or len(v) != 2:
            raise DeviceFileError("must be [r1, r2]" if v is not None else "missing key",
                                  key=f"limits.{key}", value=v, source=source)
        pairs[key] = [_number(x, f"limits.{key}", source, positive=True) for x in v]
    return (ActuatorLimits(pairs["speed"][0], pairs["acceleration"][0]),
            ActuatorLimits(pairs["speed"][1], pairs["acceleration"][1]))


def _servo(table: Any, g: DeviceGeometry,
           source: str) -> tuple[ServoParameters, ServoParameters]:
    if not isinstance(table, dict):
        raise DeviceFileError("must be a table [servo]", key="servo", value=table, source=source)
    shared = {k: v for k, v in table.items() if k not in ("r1", "r2")}
    for key, v in shared.items():
        if key not in _SERVO_KEYS:
            raise DeviceFileError(f"unknown key (expected one of: {', '.join(_SERVO_KEYS)}, "
                                  "r1, r2)", key=f"servo.{key}", value=v, source=source)
    out = []
    for i, name in enumerate(("r1", "r2")):
        own = table.get(name, {})
        if not isinstance(own, dict):
            raise DeviceFileError(f"must be a table [servo.{name}]", key=f"servo.{name}",
                                  value=own, source=source)
        for key, v in own.items():
            if key not in _SERVO_KEYS:
                raise DeviceFileError(f"unknown key (expected one of: {', '.join(_SERVO_KEYS)})",
                                      key=f"servo.{name}.{key}", value=v, source=source)
        merged = shared | own
        values = {}
        for key in _SERVO_KEYS:
            where = f"servo.{name}.{key}" if key in own else f"servo.{key}"
            if key not in merged:
                raise DeviceFileError("missing key", key=f"servo.{key}", value=None,
                                      source=source)
            values[key] = _number(merged[key], where, source, positive=key in _SERVO_POSITIVE)
        kappa = abs(g.kappa1 if i == 0 else g.kappa2)
        counts = values["lead"] / kappa
        if abs(counts - round(counts)) > 1e-6 * counts:
            raise DeviceFileError(f"lead / kappa{i + 1} = {counts:.6g} counts per revolution is "
                                  "not a whole number", key="servo.lead", value=values["lead"],
                                  source=source)
        out.append(ServoParameters(**values))
    return out[0], out[1]


def load_device(path: str | Path | None = None) -> Device:
    """Read a whole device file; with no path, the built-in default.

    Raises
    ------
    DeviceFileError
        Naming the file, the key and the value.
    """
    doc, source = read_device_file(path)
    g = geometry_from_mapping(doc, source)
    limits = _limits(doc["limits"], source) if "limits" in doc else None
    servo = _servo(doc["servo"], g, source) if "servo" in doc else None
    return Device(g, limits, servo, source)
