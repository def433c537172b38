"""A mechanism whose point moves in space, written outside kinverify against its public names
only (no kinverify base class: the protocol's members on a frozen dataclass), and its device
file: a three-axis Cartesian gantry whose axes are skewed and whose scales and zeros are off.

    x = s1 (q1 - o1) + gxy s2 (q2 - o2) + gxz s3 (q3 - o3)
    y =                      s2 (q2 - o2) + gyz s3 (q3 - o3)
    z =                                          s3 (q3 - o3)

Inputs q1..q3 are the axes' positions, mm, each in [0, 500]; the point is in mm, device frame;
the skews are small angles, rad (degrees in the device file). ``SpatialGantry`` has an analytic
inverse (the triangular system solved); ``BlindGantry`` is the same model without one (the
analyses then fall back on the numeric inverse). The device file's ``[mechanism] inverse =
"none"`` reads the blind one. Installed beside kinverify, its entry point
(``kinverify.mechanisms: spatial_gantry``) adds the kind to every command.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

import kinverify.device_file as df
from kinverify.errors import DeviceFileError
from kinverify.mechanism import (
    Coordinate,
    Parameter,
    ParameterSet,
    as_inputs,
    as_points,
    resolve_parameters,
    seam_description,
)

NAMES = ("s1", "s2", "s3", "o1", "o2", "o3", "gxy", "gxz", "gyz")
UNITS = ("1", "1", "1", "mm", "mm", "mm", "rad", "rad", "rad")
TOLERANCES = (2e-4, 2e-4, 2e-4, 0.5, 0.5, 0.5, 5e-4, 5e-4, 5e-4)
NOMINAL = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
MEANING = ("axis 1 scale", "axis 2 scale", "axis 3 scale", "axis 1 zero", "axis 2 zero",
           "axis 3 zero", "skew of axis 2 towards x", "skew of axis 3 towards x",
           "skew of axis 3 towards y")


def gantry_parameters(values=NOMINAL, tolerances=TOLERANCES) -> ParameterSet:
    return ParameterSet(tuple(Parameter(n, u, float(v), tolerance=t, description=d)
                              for n, u, v, t, d in zip(NAMES, UNITS, values, tolerances, MEANING,
                                                       strict=True)))


@dataclasses.dataclass(frozen=True)
class BlindGantry:
    """The skewed gantry, protocol only, no analytic inverse."""

    values: tuple[float, ...] = NOMINAL
    name: str = "spatial gantry"
    tolerances: tuple[float | None, ...] = TOLERANCES
    description: str = ""
    kind: ClassVar[str] = "spatial_gantry"
    kind_label: ClassVar[str] = "spatial gantry"

    @property
    def parameters(self) -> ParameterSet:
        return gantry_parameters(self.values, self.tolerances)

    @property
    def inputs(self) -> tuple[Coordinate, ...]:
        return tuple(Coordinate(f"q{i}", "mm", f"axis {i}") for i in (1, 2, 3))

    @property
    def outputs(self) -> tuple[Coordinate, ...]:
        return (Coordinate("x", "mm"), Coordinate("y", "mm"), Coordinate("z", "mm"))

    @property
    def input_bounds(self) -> np.ndarray:
        return np.array([[0.0, 500.0]] * 3)

    def _split(self, q, params):
        qa = as_inputs(q, 3, ("q1", "q2", "q3"))
        v = resolve_parameters(self.parameters, params)
        s, o, g = v[..., 0:3], v[..., 3:6], v[..., 6:9]
        b = self.input_bounds
        ok = np.isfinite(qa).all(axis=-1) & ((qa >= b[:, 0]) & (qa <= b[:, 1])).all(axis=-1)
        d = np.where(ok[..., None], qa, np.nan) - o
        return d, s, g, ok

    def forward(self, q, params=None):
        d, s, g, ok = self._split(q, params)
        a = s * d
        x = a[..., 0] + g[..., 0] * a[..., 1] + g[..., 1] * a[..., 2]
        y = a[..., 1] + g[..., 2] * a[..., 2]
        z = a[..., 2]
        p = np.stack(np.broadcast_arrays(x, y, z), axis=-1)
        ok = np.broadcast_to(ok, p.shape[:-1])
        return p, ok & np.isfinite(p).all(axis=-1)

    def jacobian_inputs(self, q, params=None):
        d, s, g, ok = self._split(q, params)
        shape = np.broadcast_shapes(d.shape[:-1], s.shape[:-1])
        j = np.zeros((*shape, 3, 3))
        s1, s2, s3 = (np.broadcast_to(s[..., i], shape) for i in range(3))
        gxy, gxz, gyz = (np.broadcast_to(g[..., i], shape) for i in range(3))
        j[..., 0, 0], j[..., 0, 1], j[..., 0, 2] = s1, gxy * s2, gxz * s3
        j[..., 1, 1], j[..., 1, 2] = s2, gyz * s3
        j[..., 2, 2] = s3
        return np.where(np.broadcast_to(ok, shape)[..., None, None], j, np.nan)

    def jacobian_params(self, q, params=None):
        d, s, g, ok = self._split(q, params)
        shape = np.broadcast_shapes(d.shape[:-1], s.shape[:-1])
        d = np.broadcast_to(d, (*shape, 3))
        s = np.broadcast_to(s, (*shape, 3))
        g = np.broadcast_to(g, (*shape, 3))
        a = s * d
        j = np.zeros((*shape, 3, 9))
        gx = np.stack([np.ones(shape), g[..., 0], g[..., 1]], axis=-1)  # d x / d a_i
        gy = np.stack([np.zeros(shape), np.ones(shape), g[..., 2]], axis=-1)
        gz = np.stack([np.zeros(shape), np.zeros(shape), np.ones(shape)], axis=-1)
        for row, w in enumerate((gx, gy, gz)):
            j[..., row, 0:3] = w * d          # d a_i / d s_i = d_i
            j[..., row, 3:6] = -w * s         # d a_i / d o_i = -s_i
        j[..., 0, 6], j[..., 0, 7], j[..., 1, 8] = a[..., 1], a[..., 2], a[..., 2]
        return np.where(np.broadcast_to(ok, shape)[..., None, None], j, np.nan)

    def describe(self) -> dict[str, Any]:
        return seam_description(self) | {"axes": 3}

    def with_parameters(self, params):
        return dataclasses.replace(self, values=tuple(
            float(v) for v in resolve_parameters(self.parameters, params)))


@dataclasses.dataclass(frozen=True)
class SpatialGantry(BlindGantry):
    """The skewed gantry with its analytic inverse."""

    def inverse(self, points, params=None):
        p = as_points(points, 3, ("x", "y", "z"))
        v = resolve_parameters(self.parameters, params)
        s, o, g = v[..., 0:3], v[..., 3:6], v[..., 6:9]
        b = self.input_bounds
        with np.errstate(invalid="ignore", over="ignore"):
            a3 = p[..., 2]
            a2 = p[..., 1] - g[..., 2] * a3
            a1 = p[..., 0] - g[..., 0] * a2 - g[..., 1] * a3
            q = np.stack(np.broadcast_arrays(a1, a2, a3), axis=-1) / s + o
            ok = np.isfinite(q).all(axis=-1) & ((q >= b[:, 0]) & (q <= b[:, 1])).all(axis=-1)
        return np.where(ok[..., None], q, np.nan), ok


# ------------------------------------------------------------------ its device file
def read(sections: Mapping[str, Any], source: str) -> BlindGantry:
    """The gantry of its sections of a device file (``[axes]``, ``[parameters]``)."""
    mech = df.table(sections, "mechanism", source, known=("inverse",))
    inverse = mech.get("inverse", "analytic")
    if inverse not in ("analytic", "none"):
        raise DeviceFileError('must be "analytic" or "none"', key="mechanism.inverse",
                              value=inverse, source=source)
    axes = df.table(sections, "axes", source, known=("scale", "zero", "skew_deg"))
    triples = []
    for key, default in (("scale", [1.0, 1.0, 1.0]), ("zero", [0.0, 0.0, 0.0]),
                         ("skew_deg", [0.0, 0.0, 0.0])):
        value = axes.get(key, default)
        if not (isinstance(value, list) and len(value) == 3):
            raise DeviceFileError("must be three numbers", key=f"axes.{key}", value=value,
                                  source=source)
        triples.append([df.number(v, f"axes.{key}", source) for v in value])
    scale, zero, skew = triples
    values = (*scale, *zero, *(math.radians(v) for v in skew))
    cls = SpatialGantry if inverse == "analytic" else BlindGantry
    plain = cls(values=values)
    given = df.parameters_from_table(sections, source, plain.parameters)
    return cls(values=values, name=str(sections.get("name", "spatial gantry")),
               description=str(sections.get("description", "")),
               tolerances=tuple(p.tolerance for p in given))


def write(g: BlindGantry) -> tuple[dict[str, Any], dict[str, str]]:
    """The gantry's sections of its device file, and comments on them."""
    v = [float(x) for x in g.values]
    doc: dict[str, Any] = {"name": g.name} | ({"description": g.description}
                                              if g.description else {})
    if not isinstance(g, SpatialGantry):
        doc["mechanism"] = {"inverse": "none"}
    doc["axes"] = {"scale": v[0:3], "zero": v[3:6], "skew_deg": [df.degrees(a) for a in v[6:9]]}
    table = df.parameters_table(g.parameters)
    if table:
        doc["parameters"] = table
    return doc, {"axes": "scale: per axis; zero: mm; skew_deg: gxy, gxz, gyz, degrees"}


KIND = df.DeviceKind("spatial_gantry", read, write, sections=("axes", "parameters"),
                     label="spatial gantry", mechanism_keys=("inverse",),
                     parameter_keys={n: k for n, k in zip(
                         NAMES, ("axes.scale",) * 3 + ("axes.zero",) * 3 + ("axes.skew_deg",) * 3,
                         strict=True)})
