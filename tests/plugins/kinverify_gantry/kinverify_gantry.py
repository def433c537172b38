"""A skewed gantry behind kinverify's mechanism seam: a mechanism from another package.

Two linear axes read by encoders (``q1``, ``q2``, counts): axis 1 carries the tool along x,
``kappa1`` mm per count; axis 2 along a direction turned ``skew`` from y, ``kappa2`` mm per
count. The tool point P, mm in the device frame's x-y plane::

    x = x0 + kappa1 q1 + kappa2 q2 sin(skew)
    y = y0 + kappa2 q2 cos(skew)

Its device file (``[frames]`` and ``[parameters]`` as every kind's)::

    [mechanism]
    kind = "gantry"
    [axes]
    kappa = [0.001, 0.001]                   # mm per count
    stroke = [[0, 400000], [0, 300000]]      # counts
    [geometry]
    origin = [0.0, 0.0]                      # P at q = (0, 0), mm
    skew_deg = 0.0                           # axis 2 from y, degrees

Written against kinverify's public names only; ``KIND`` is its entry point
(``kinverify.mechanisms``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

import kinverify.device_file as df
from kinverify.errors import DeviceFileError, InvalidInputError
from kinverify.mechanism import (
    Coordinate,
    ParameterSet,
    Params,
    PlanarMechanism,
    PlanarWorkspace,
    Polyline,
    as_inputs,
    as_points,
    check_broadcast,
    frame_name,
    one_number,
    one_parameter_vector,
    parameter_set,
    resolve_parameters,
    seam_description,
)

Array = NDArray[np.float64]
NAMES = ("kappa1", "kappa2", "x0", "y0", "skew")
_UNITS = ("mm/count", "mm/count", "mm", "mm", "rad")
_ABOUT = ("axis 1 scale", "axis 2 scale", "P at q = 0, x", "P at q = 0, y", "axis 2 from y")
_INPUTS = (Coordinate("q1", "count", "axis 1 encoder"), Coordinate("q2", "count", "axis 2 encoder"))
_OUTPUTS = (Coordinate("x", "mm", "tool point P, device frame"),
            Coordinate("y", "mm", "tool point P, device frame"))


class Gantry(PlanarMechanism):
    """Two linear axes at ``90 deg - skew``, each with a scale and a stroke (counts)."""

    kind = "gantry"
    kind_label = "skewed gantry"
    margin_unit = "counts of stroke"
    command_columns = ("q1", "q2")

    def __init__(self, *, kappa: Sequence[float] = (0.001, 0.001),
                 origin: Sequence[float] = (0.0, 0.0), skew: float = 0.0,
                 stroke: ArrayLike = ((0.0, 4e5), (0.0, 3e5)),
                 frames: Mapping[str, Sequence[float]] | None = None,
                 parameters: ParameterSet | None = None, name: str = "gantry",
                 description: str = "", source: str = "<memory>") -> None:
        values = [float(v) for v in (*kappa, *origin, skew)]
        if not all(math.isfinite(v) for v in values) or 0.0 in values[:2] or \
                abs(values[4]) >= math.pi / 4:
            raise InvalidInputError(f"a gantry needs finite, non-zero scales and |skew| < 45 "
                                    f"deg, got kappa={tuple(kappa)}, skew={skew!r}", name="kappa")
        box = np.array(stroke, dtype=np.float64)
        if box.shape != (2, 2) or not np.isfinite(box).all() or not (box[:, 0] < box[:, 1]).all():
            raise InvalidInputError(f"stroke must be two [lo, hi] ranges of counts, lo < hi, got "
                                    f"{stroke!r}", name="stroke")
        self.stroke = box
        self._frames = MappingProxyType({"device": (0.0, 0.0)} | {
            frame_name(k): (float(v[0]), float(v[1])) for k, v in (frames or {}).items()})
        self._parameters = parameter_set({n: (v, u, d) for n, v, u, d in zip(
            NAMES, values, _UNITS, _ABOUT, strict=True)}, parameters, "gantry")
        self._name, self.description, self.source = name, description, source

    name = property(lambda self: self._name, doc="A label shown in reports.")
    parameters = property(lambda self: self._parameters, doc="kappa1, kappa2, x0, y0, skew.")
    inputs = property(lambda self: _INPUTS, doc="q1, q2: encoder counts.")
    outputs = property(lambda self: _OUTPUTS, doc="x, y: P, mm, device frame.")
    frames = property(lambda self: self._frames, doc="device (0, 0) and the file's frames.")
    input_bounds = property(lambda self: self.stroke, doc="Each axis' stroke, counts (2, 2).")
    home_inputs = property(lambda self: self.stroke.mean(axis=1), doc="Mid-stroke.")

    def _values(self, params: Params, q: Array) -> list[Any]:
        v = resolve_parameters(self._parameters, params)
        if params is not None:
            check_broadcast(v, q)
        return [v[..., i] for i in range(5)]

    def _inside(self, q: Array) -> NDArray[np.bool_]:
        return np.asarray((q >= self.stroke[:, 0]).all(-1) & (q <= self.stroke[:, 1]).all(-1))

    def forward(self, q: ArrayLike, params: Params = None) -> tuple[Array, NDArray[np.bool_]]:
        """P (..., 2), mm, device frame, from counts (...); NaN outside the strokes."""
        qa = as_inputs(q, 2, ("q1", "q2"))
        k1, k2, x0, y0, g = self._values(params, qa)
        with np.errstate(all="ignore"):
            s2 = k2 * qa[..., 1]
            p = np.stack(np.broadcast_arrays(x0 + k1 * qa[..., 0] + s2 * np.sin(g),
                                             y0 + s2 * np.cos(g)), axis=-1)
        ok = np.broadcast_to(self._inside(qa), p.shape[:-1]).copy()
        return np.where(ok[..., None], p, np.nan), ok

    def _raw_inverse(self, p: Array, params: Params) -> Array:
        k1, k2, x0, y0, g = self._values(params, p)
        with np.errstate(all="ignore"):
            s2 = (p[..., 1] - y0) / np.cos(g)
            return np.stack(np.broadcast_arrays((p[..., 0] - x0 - s2 * np.sin(g)) / k1,
                                                s2 / k2), axis=-1)

    def inverse(self, points: ArrayLike, params: Params = None
                ) -> tuple[Array, NDArray[np.bool_]]:
        """Counts (..., 2) that put P at points (..., 2), mm, device frame."""
        q = self._raw_inverse(as_points(points, 2, ("x", "y")), params)
        ok = self._inside(q)
        return np.where(ok[..., None], q, np.nan), ok

    def _masked(self, j: Array, q: Array, params: Params) -> Array:
        return np.where(self.forward(q, params)[1][..., None, None], j, np.nan)

    def jacobian_inputs(self, q: ArrayLike, params: Params = None) -> Array:
        """d(x, y)/d(q1, q2), mm per count, (..., 2, 2)."""
        qa = as_inputs(q, 2, ("q1", "q2"))
        k1, k2, _, _, g = self._values(params, qa)
        j = np.zeros((*np.broadcast_shapes(qa.shape[:-1], np.shape(k1)), 2, 2))
        j[..., 0, 0], j[..., 0, 1], j[..., 1, 1] = k1, k2 * np.sin(g), k2 * np.cos(g)
        return self._masked(j, qa, params)

    def jacobian_params(self, q: ArrayLike, params: Params = None) -> Array:
        """d(x, y)/d(kappa1, kappa2, x0, y0, skew), (..., 2, 5)."""
        qa = as_inputs(q, 2, ("q1", "q2"))
        _, k2, _, _, g = self._values(params, qa)
        q1, q2 = qa[..., 0], qa[..., 1]
        j = np.zeros((*np.broadcast_shapes(qa.shape[:-1], np.shape(k2)), 2, 5))
        with np.errstate(all="ignore"):
            j[..., 0, 0], j[..., 0, 1], j[..., 0, 2] = q1, q2 * np.sin(g), 1.0
            j[..., 0, 4] = k2 * q2 * np.cos(g)
            j[..., 1, 1], j[..., 1, 3], j[..., 1, 4] = q2 * np.cos(g), 1.0, -k2 * q2 * np.sin(g)
        return self._masked(j, qa, params)

    def _corners(self, margin: float = 0.0) -> Array:
        (a0, a1), (b0, b1) = self.stroke + np.array([margin, -margin])
        return np.array([[a0, b0], [a1, b0], [a1, b1], [a0, b1]])

    def workspace(self) -> PlanarWorkspace:
        """The parallelogram the strokes sweep, sampled on a 41 x 41 grid."""
        boundary = self.forward(self._corners())[0]
        lo, hi = boundary.min(axis=0).tolist(), boundary.max(axis=0).tolist()
        grid = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 41), np.linspace(lo[1], hi[1], 41),
                                    indexing="ij"), axis=-1)
        ok = self.inverse(grid)[1]
        cond = float(np.linalg.cond(self.jacobian_inputs(self.home_inputs)))
        k1, k2, _, _, g = self.parameters.to_vector()
        area = abs(k1 * k2 * math.cos(g)) * float(np.prod(np.ptp(self.stroke, axis=1)))
        return PlanarWorkspace(boundary, (boundary,), area, ((lo[0], lo[1]), (hi[0], hi[1])),
                               grid, np.where(ok, cond, np.nan), "the axes' strokes")

    def sketch(self, q: ArrayLike | None = None) -> list[Polyline]:
        """Axis 1's rail and axis 2 out to P at ``q`` (default mid-stroke)."""
        qa = self.home_inputs if q is None else as_inputs(q, 2, ("q1", "q2"))
        (a0, a1), (b0, _) = self.stroke
        rail = self.forward(np.array([[a0, b0], [a1, b0]]))[0]
        arm = self.forward(np.array([[qa[0], b0], qa]))[0]
        return [Polyline("axis 1", rail, "base"), Polyline("axis 2", arm, "actuator", ("", "P"))]

    def command(self, q: ArrayLike) -> Array:
        return np.round(as_inputs(q, 2, ("q1", "q2")))

    command_resolution = property(lambda self: (1.0, 1.0), doc="One count per axis.")

    def describe(self) -> dict[str, Any]:
        k1, k2, x0, y0, g = (float(v) for v in self.parameters.to_vector())
        return seam_description(self) | {
            "kappa_mm_per_count": [k1, k2], "origin": [x0, y0], "skew_deg": math.degrees(g),
            "stroke_counts": self.stroke.tolist(),
            "frames": {k: list(v) for k, v in self.frames.items()}}

    def summary_rows(self) -> list[tuple[str, str, str]]:
        return [(f"stroke q{i + 1}", f"[{lo:g}, {hi:g}]", "counts")
                for i, (lo, hi) in enumerate(self.stroke)]

    def posture_details(self, q: ArrayLike) -> dict[str, tuple[Array, str, str]]:
        qa = as_inputs(q, 2, ("q1", "q2"))
        return {"axis2_travel": (qa[..., 1] * self.parameters["kappa2"].nominal, "mm",
                                 "axis 2 travel")}

    def setpoint_columns(self, points: Array, inputs: Array, commanded: Array
                         ) -> dict[str, tuple[Array, str]]:
        return {"x": (points[:, 0], ".6f"), "y": (points[:, 1], ".6f"),
                "q1": (commanded[:, 0], ".0f"), "q2": (commanded[:, 1], ".0f")}

    def admissible(self, points: ArrayLike, margin: float) -> NDArray[np.bool_]:
        """Reachable with ``margin`` counts of stroke to spare on each axis."""
        m = one_number("margin", margin, self.margin_unit)
        q = self._raw_inverse(as_points(points, 2, ("x", "y")), None)
        with np.errstate(invalid="ignore"):
            return np.asarray(((q >= self.stroke[:, 0] + m) & (q <= self.stroke[:, 1] - m))
                              .all(-1))

    def admissible_region(self, margin: float) -> Array:
        m = one_number("margin", margin, self.margin_unit)
        if not 0 <= 2 * m < np.ptp(self.stroke, axis=1).min():
            raise InvalidInputError(f"a margin of {m:g} counts leaves no region", name="margin")
        return self.forward(self._corners(m))[0]

    def checked_forward(self, q: ArrayLike) -> Array:
        qa = as_inputs(q, 2, ("q1", "q2"))
        out, ok = self.forward(qa)
        if not ok.all():
            self._refuse(qa[np.unravel_index(int(np.argmin(ok)), ok.shape)], "q")
        return out

    def checked_inverse(self, points: ArrayLike, frame: str = "device") -> Array:
        p = self.to_device(points, frame)
        q, ok = self.inverse(p)
        if not ok.all():
            i = np.unravel_index(int(np.argmin(ok)), ok.shape)
            self._refuse(self._raw_inverse(p[i], None), f"target {p[i].tolist()} mm needs q")
        return q

    def _refuse(self, q: Array, where: str) -> None:
        if not np.isfinite(q).all():
            raise InvalidInputError(f"inputs must be finite, got {q.tolist()}", name="inputs")
        for i, (lo, hi) in enumerate(self.stroke):
            if not lo <= q[i] <= hi:
                over = lo - q[i] if q[i] < lo else q[i] - hi
                raise self.unreachable(f"{where} = {q.tolist()}: q{i + 1} leaves its stroke "
                                       f"[{lo:g}, {hi:g}] by {over:.6g} counts", q,
                                       f"{lo:g} <= q{i + 1} <= {hi:g}", over)

    def calibration_gauge(self) -> dict[str, str]:
        why = "where P sits at q = 0 moves the whole gantry rigidly: the measuring frame absorbs it"
        return {"x0": why, "y0": why}

    def with_parameters(self, params: Params) -> Gantry:
        v = one_parameter_vector(self._parameters, params)
        return Gantry(kappa=v[:2], origin=v[2:4], skew=v[4], stroke=self.stroke,
                      frames={k: o for k, o in self.frames.items() if k != "device"},
                      parameters=self._parameters.with_vector(v), name=self.name,
                      description=self.description, source=self.source)


# ------------------------------------------------------------------ the device file
_KEY_OF = {"kappa": "axes.kappa", "stroke": "axes.stroke"}


def read(sections: Mapping[str, Any], source: str) -> Gantry:
    """The gantry of its sections of a device file (``[axes]``, ``[geometry]``, ...)."""
    axes = df.table(sections, "axes", source, known=("kappa", "stroke"))
    geometry = df.table(sections, "geometry", source, known=("origin", "skew_deg"))
    for key in ("kappa", "stroke"):
        if key not in axes:
            raise DeviceFileError("missing key", key=f"axes.{key}", value=None, source=source)
    stroke = axes["stroke"]
    if not isinstance(stroke, list) or len(stroke) != 2:
        raise DeviceFileError("must be [[lo1, hi1], [lo2, hi2]] in counts", key="axes.stroke",
                              value=stroke, source=source)
    fields: dict[str, Any] = {
        "kappa": df.pair(axes["kappa"], "axes.kappa", source, "[kappa1, kappa2] in mm per count"),
        "stroke": [df.pair(s, "axes.stroke", source, "[lo, hi] in counts") for s in stroke],
        "origin": df.pair(geometry.get("origin", [0.0, 0.0]), "geometry.origin", source),
        "skew": math.radians(df.number(geometry.get("skew_deg", 0.0), "geometry.skew_deg", source)),
        "frames": df.frames_from_table(sections, source, None), "source": source,
        "name": sections.get("name", "gantry"), "description": sections.get("description", "")}
    try:
        plain = Gantry(**fields)
    except InvalidInputError as e:
        raise DeviceFileError(str(e), key=_KEY_OF.get(e.name, e.name), value=None,
                              source=source) from None
    return Gantry(**fields, parameters=df.parameters_from_table(sections, source, plain.parameters))


def write(g: Gantry) -> tuple[dict[str, Any], dict[str, str]]:
    """The gantry's sections of its device file, and comments on them."""
    k1, k2, x0, y0, skew = (float(v) for v in g.parameters.to_vector())
    doc: dict[str, Any] = {"name": g.name} | ({"description": g.description}
                                              if g.description else {})
    doc["axes"] = {"kappa": [k1, k2], "stroke": g.stroke.tolist()}
    doc["geometry"] = {"origin": [x0, y0], "skew_deg": df.degrees(skew)}
    frames = {k: list(v) for k, v in g.frames.items() if k != "device"}
    if frames:
        doc["frames"] = frames
    if df.parameters_table(g.parameters):
        doc["parameters"] = df.parameters_table(g.parameters)
    return doc, {"axes": "kappa: mm per count; stroke: [lo, hi] counts per axis",
                 "geometry": "origin: P at q = 0, mm; skew: axis 2 from y, degrees"}


KIND = df.DeviceKind("gantry", read, write, sections=("axes", "geometry", "frames", "parameters"),
                     label="skewed gantry",
                     parameter_keys={"kappa1": "axes.kappa", "kappa2": "axes.kappa",
                                     "x0": "geometry.origin", "y0": "geometry.origin",
                                     "skew": "geometry.skew_deg"})
