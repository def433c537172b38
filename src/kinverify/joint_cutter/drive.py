"""The actuators' drive: each one's DC motor, lead screw, amplifier and controller.

The ``[servo]`` section of a device file (:mod:`.device_file` reads and writes it); the servo
simulation (:mod:`kinverify.motion.servo`) runs it.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

from ..errors import InvalidInputError

__all__ = ["SERVO_KEYS", "SERVO_NONNEGATIVE", "SERVO_POSITIVE", "SERVO_UNITS",
           "ServoParameters"]


@dataclasses.dataclass(frozen=True)
class ServoParameters:
    """One actuator's motor, lead screw, amplifier and controller.

    Attributes
    ----------
    rate : float
        Control rate, Hz.
    resistance : float
        Armature resistance, ohm.
    torque_constant : float
        N m / A.
    back_emf : float
        V s / rad.
    inertia : float
        kg m^2, motor + screw + reflected load.
    damping : float
        N m s / rad, viscous.
    lead : float
        mm per revolution (lead / kappa = counts per revolution).
    voltage_max : float
        V, the amplifier's saturation.
    kp, ki, kd : float
        V per count of error, V per count-second, V s per count.
    kff : float
        V per count/s of desired speed (velocity feed-forward).

    Raises
    ------
    InvalidInputError
        A value that is not a finite real number (a text, a bool, None), a rate, resistance,
        torque constant, back EMF, inertia, lead or voltage that is not > 0, or a damping or
        gain below 0, naming the field.
    """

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

    def __post_init__(self) -> None:
        for key in SERVO_KEYS:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise InvalidInputError(f"servo {key} must be a number ({SERVO_UNITS[key]}), "
                                        f"got {v!r}", name=key)
            v = float(v)
            positive = key in SERVO_POSITIVE
            if not math.isfinite(v) or (v <= 0.0 if positive else v < 0.0):
                raise InvalidInputError(f"servo {key} must be a finite number "
                                        f"{'> 0' if positive else '>= 0'} "
                                        f"({SERVO_UNITS[key]}), got {v!r}", name=key)
            object.__setattr__(self, key, v)


SERVO_POSITIVE = ("rate", "resistance", "torque_constant", "back_emf", "inertia", "lead",
                  "voltage_max")
SERVO_NONNEGATIVE = ("damping", "kp", "ki", "kd", "kff")
SERVO_KEYS = SERVO_POSITIVE + SERVO_NONNEGATIVE
#: Each key's unit.
SERVO_UNITS = {"rate": "Hz", "resistance": "ohm", "torque_constant": "N m/A",
               "back_emf": "V s/rad", "inertia": "kg m^2", "damping": "N m s/rad",
               "lead": "mm per revolution", "voltage_max": "V", "kp": "V per count",
               "ki": "V per count-second", "kd": "V s per count",
               "kff": "V per count/s"}
