"""The five-bar's device file: read and written whole.

Layout (TOML; angles in degrees at this edge, radians inside)::

    name = "five-bar example"

    [mechanism]
    kind = "five_bar"
    working_mode = 1          # +1: P left of B1 -> B2; -1: right
    leg_modes = [1, -1]       # per leg, +1: elbow B_i left of the ray A_i -> P

    [geometry]  # mm, device frame
    a1 = [0.0, 0.0]           # base pivot A1
    a2 = [100.0, 0.0]         # base pivot A2
    proximal = [120.0, 120.0] # l11 = |A1B1|, l12 = |A2B2|
    distal = [150.0, 150.0]   # l21 = |B1P|, l22 = |B2P|

    [encoders]  # degrees
    offsets = [0.0, 0.0]      # theta_i = q_i + offset_i
    resolution = 0.005        # optional: the command resolution

    [stroke]  # optional: [min, max] of each input, degrees
    q1 = [0.0, 200.0]
    q2 = [-20.0, 180.0]

    [frames]  # optional: named frames, origin in the device frame, mm
    home = [50.0, 200.0]

    [parameters]  # optional: tolerances (degrees for the offsets), fixed for calibration
    l21 = { tolerance = 0.05 }

    [limits]  # optional: actuator limits [q1, q2]
    speed = [180.0, 180.0]          # deg/s
    acceleration = [1800.0, 1800.0] # deg/s^2
"""

from __future__ import annotations

import math
from typing import Any

from .. import _toml
from ..errors import DeviceFileError, InvalidInputError
from ..mechanism import ActuatorLimits
from .mechanism import FiveBar

__all__ = ["KIND", "MECHANISM_KEYS", "PARAMETER_KEYS", "SECTIONS", "from_document",
           "to_document"]

KIND = "five_bar"
#: The five-bar's own sections (the seam reads name, description, [mechanism] kind,
#: [acceptance], [uncertainty] and [calibration]: :mod:`kinverify.device_file`).
SECTIONS = ("geometry", "encoders", "stroke", "frames", "parameters", "limits")
#: Its keys of the ``[mechanism]`` table, beside the seam's ``kind``.
MECHANISM_KEYS = ("working_mode", "leg_modes")
#: The key of the device file that holds each kinematic parameter (pairs hold two).
PARAMETER_KEYS = {"a1x": "geometry.a1", "a1y": "geometry.a1", "a2x": "geometry.a2",
                  "a2y": "geometry.a2", "l11": "geometry.proximal", "l12": "geometry.proximal",
                  "l21": "geometry.distal", "l22": "geometry.distal",
                  "q1_offset": "encoders.offsets", "q2_offset": "encoders.offsets"}
_KEY_OF = {"a1": "geometry.a1", "a2": "geometry.a2", "proximal": "geometry.proximal",
           "distal": "geometry.distal", "working_mode": "mechanism.working_mode",
           "leg_modes": "mechanism.leg_modes", "leg_modes[0]": "mechanism.leg_modes",
           "leg_modes[1]": "mechanism.leg_modes", "offsets": "encoders.offsets",
           "resolution": "encoders.resolution", "stroke": "stroke"}


def from_document(doc: dict[str, Any], source: str) -> FiveBar:
    """The five-bar of its sections of a device file (those of :data:`SECTIONS`, its keys of
    ``[mechanism]`` and the top-level ``name`` and ``description``, as the seam hands them
    over: :func:`kinverify._toml.kind_sections`).

    Raises
    ------
    DeviceFileError
        An unknown or missing key, a bad value, naming the file, the key and the value.
    """
    mech = _toml.table(doc, "mechanism", source, known=MECHANISM_KEYS)
    geometry = _toml.table(doc, "geometry", source, known=("a1", "a2", "proximal", "distal"))
    encoders = _toml.table(doc, "encoders", source, known=("offsets", "resolution"))
    stroke = _toml.table(doc, "stroke", source, known=("q1", "q2"))
    fields: dict[str, Any] = {}
    for key in ("a1", "a2", "proximal", "distal"):
        if key not in geometry:
            raise DeviceFileError("missing key", key=f"geometry.{key}", value=None, source=source)
        fields[key] = _toml.pair(geometry[key], f"geometry.{key}", source)
    fields["working_mode"] = mech.get("working_mode", 1)
    leg_modes = mech.get("leg_modes", [1, -1])
    if not isinstance(leg_modes, list) or len(leg_modes) != 2:
        raise DeviceFileError("must be [m1, m2], each +1 or -1", key="mechanism.leg_modes",
                              value=leg_modes, source=source)
    fields["leg_modes"] = tuple(leg_modes)
    offsets = _toml.pair(encoders.get("offsets", [0.0, 0.0]), "encoders.offsets", source,
                         "[q1, q2] in degrees")
    fields["offsets"] = tuple(math.radians(o) for o in offsets)
    if "resolution" in encoders:
        fields["resolution"] = math.radians(_toml.number(encoders["resolution"],
                                                         "encoders.resolution", source,
                                                         minimum=0.0, open_minimum=True))
    if stroke:
        if set(stroke) != {"q1", "q2"}:
            missing = "q1" if "q1" not in stroke else "q2"
            raise DeviceFileError("missing key (give both q1 and q2, or no [stroke])",
                                  key=f"stroke.{missing}", value=None, source=source)
        fields["stroke"] = tuple(tuple(math.radians(a) for a in _toml.pair(
            stroke[k], f"stroke.{k}", source, "[min, max] in degrees")) for k in ("q1", "q2"))
    frames = _toml.frames_from_table(doc, source, None)
    if "limits" in doc:
        fields["limits"] = _limits(doc["limits"], source)
    name, description = doc.get("name", "five-bar"), doc.get("description", "")
    try:
        plain = FiveBar(**fields, frames=frames, name=name, description=description,
                        source=source)
    except InvalidInputError as e:
        raise DeviceFileError(str(e), key=_KEY_OF.get(e.name, e.name), value=None,
                              source=source) from None
    parameters = _toml.parameters_from_table(doc, source, plain.parameters)
    return FiveBar(**fields, frames=frames, parameters=parameters, name=name,
                   description=description, source=source)


def _limits(table: Any, source: str) -> tuple[ActuatorLimits, ActuatorLimits]:
    body = _toml.table({"limits": table}, "limits", source, known=("speed", "acceleration"))
    pairs = {}
    for key in ("speed", "acceleration"):
        if key not in body:
            raise DeviceFileError("missing key", key=f"limits.{key}", value=None, source=source)
        a, b = _toml.pair(body[key], f"limits.{key}", source, "[q1, q2] in degrees per second"
                          + ("" if key == "speed" else " per second"))
        for v in (a, b):
            if v <= 0:
                raise DeviceFileError("must be > 0", key=f"limits.{key}", value=v, source=source)
        pairs[key] = (math.radians(a), math.radians(b))
    return (ActuatorLimits(pairs["speed"][0], pairs["acceleration"][0]),
            ActuatorLimits(pairs["speed"][1], pairs["acceleration"][1]))


def to_document(fb: FiveBar) -> tuple[dict[str, Any], dict[str, str]]:
    """The device file of a five-bar as a TOML document, and comments on its tables."""
    doc: dict[str, Any] = {"name": fb.name}
    if fb.description:
        doc["description"] = fb.description
    doc["mechanism"] = {"working_mode": fb.working_mode, "leg_modes": list(fb.leg_modes)}
    doc["geometry"] = {"a1": list(fb.a1), "a2": list(fb.a2), "proximal": list(fb.proximal),
                       "distal": list(fb.distal)}
    deg = _toml.degrees
    doc["encoders"] = {"offsets": [deg(o) for o in fb.offsets]}
    if fb.resolution is not None:
        doc["encoders"]["resolution"] = deg(fb.resolution)
    if fb.stroke is not None:
        doc["stroke"] = {f"q{i + 1}": [deg(a), deg(b)] for i, (a, b) in enumerate(fb.stroke)}
    frames = {k: list(v) for k, v in fb.frames.items() if k != "device"}
    if frames:
        doc["frames"] = frames
    params = _toml.parameters_table(fb.parameters)
    if params:
        doc["parameters"] = params
    if fb.limits is not None:
        doc["limits"] = {"speed": [deg(lim.speed) for lim in fb.limits],
                         "acceleration": [deg(lim.acceleration) for lim in fb.limits]}
    comments = {"mechanism": "working mode +1: P left of B1 -> B2; leg mode +1: B_i left of "
                             "A_i -> P",
                "geometry": "mm, device frame", "encoders": "degrees: theta_i = q_i + offset_i",
                "stroke": "[min, max] of each input, degrees",
                "frames": "origin in the device frame, mm",
                "parameters": "tolerance = +/- band, uncertainty = standard uncertainty "
                              "(degrees for the offsets)",
                "limits": "actuator limits [q1, q2]: speed deg/s, acceleration deg/s^2"}
    return doc, comments

