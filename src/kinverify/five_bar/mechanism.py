"""The planar five-bar behind the mechanism seam: :class:`FiveBar`.

Inputs are the actuated angles ``q1, q2`` (rad in the API, degrees at the command line and in
files), counter-clockwise from +x; the placed point is the end effector P, ``(x, y)`` mm in
the device frame (the frame the base pivots are given in); the parameters are the base pivots
``a1x, a1y, a2x, a2y``, the link lengths ``l11, l12, l21, l22`` (mm) and the actuators' offsets
``q1_offset, q2_offset`` (rad; the actuated angle is ``theta_i = q_i + q_i_offset``).
Kinematics, modes and singularities: :mod:`.kinematics`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import backend
from .._blocks import evaluate_broadcast, evaluate_pairs, fill_pairs
from .._linalg import condition_number
from ..errors import InvalidInputError
from ..mechanism import (
    ActuatorLimits,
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
from . import kinematics as kin
from .kinematics import PARAMETER_NAMES
from .workspace import outlines_of, reach_box, reachable_region

#: The compiled backend's module for this mechanism's kernels.
_COMPILED = "kinverify.five_bar._compiled"

__all__ = ["FiveBar", "FiveBarSingularity"]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]
TWO_PI = 2.0 * math.pi
#: Largest length or coordinate accepted, mm (10 m).
MAX_LENGTH = 1e4
#: Inputs within this (rad) outside a stroke limit are accepted (rounding at a limit).
STROKE_TOLERANCE = 1e-12

_DESCRIPTIONS = {
    "a1x": "base pivot A1, x", "a1y": "base pivot A1, y", "a2x": "base pivot A2, x",
    "a2y": "base pivot A2, y", "l11": "proximal link |A1B1|", "l12": "proximal link |A2B2|",
    "l21": "distal link |B1P|", "l22": "distal link |B2P|",
    "q1_offset": "actuator 1 offset: theta1 = q1 + q1_offset",
    "q2_offset": "actuator 2 offset: theta2 = q2 + q2_offset"}
_INPUTS = (Coordinate("q1", "rad", "actuated angle at A1, counter-clockwise from +x"),
           Coordinate("q2", "rad", "actuated angle at A2, counter-clockwise from +x"))
_OUTPUTS = (Coordinate("x", "mm", "end effector P, device frame"),
            Coordinate("y", "mm", "end effector P, device frame"))


@dataclasses.dataclass(frozen=True)
class FiveBarSingularity:
    """Distances to the five-bar's singularities at postures (each a sine, 0 = singular).

    Attributes
    ----------
    serial : ndarray, shape (..., 2)
        |sin| of the angle between each leg's proximal and distal links (0: the leg is
        stretched or folded, its actuator loses its effect on P).
    parallel : ndarray, shape (...)
        |sin| of the angle between the distal links (0: B1, B2, P aligned, P gains a freedom).
    distance : ndarray, shape (...)
        The smallest of the three.
    condition : ndarray, shape (...)
        Condition number of d(x, y)/d(q1, q2).
    """

    serial: Array
    parallel: Array
    distance: Array
    condition: Array


def _pair(value: Any, what: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{what} must be two numbers, got {value!r}",
                                name=what) from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise InvalidInputError(f"{what} must be finite, got {value!r}", name=what)
    return a, b


def _mode(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value not in (1, -1):
        raise InvalidInputError(f"{what} must be +1 or -1, got {value!r}", name=what)
    return int(value)


class FiveBar(PlanarMechanism):
    """The planar five-bar (5R) parallel mechanism (DexTAR-type).

    Parameters
    ----------
    a1, a2 : (float, float)
        Base pivots A1, A2, (x, y) mm in the device frame.
    proximal : (float, float)
        l11 = |A1B1|, l12 = |A2B2|, mm (actuated links).
    distal : (float, float)
        l21 = |B1P|, l22 = |B2P|, mm.
    working_mode : {1, -1}
        +1: P on the left of the directed line B1 -> B2; -1: on the right.
    leg_modes : (int, int)
        Each +1 or -1: the elbow B_i on the left (+1) or right (-1) of the ray A_i -> P.
    offsets : (float, float)
        Actuator offsets, rad: theta_i = q_i + offset_i (nominal 0).
    stroke : ((lo, hi), (lo, hi)), optional
        Admissible range of each input, rad (hi - lo <= 2 pi); None: any angle, and the
        inverse gives q in [-pi, pi).
    resolution : float, optional
        The actuators' command resolution, rad (e.g. one encoder count); None: continuous.
    limits : (ActuatorLimits, ActuatorLimits), optional
        Speed (rad/s) and acceleration (rad/s^2) limits of the actuators.
    parameters : ParameterSet, optional
        Tolerances and fixed flags of the parameters (their nominal values come from the
        keywords above).
    frames : mapping, optional
        Named frames besides ``device``: each one's origin (x, y), mm in the device frame.
    name, description, source : str

    Raises
    ------
    InvalidInputError
        A non-positive length, coincident base pivots, a mode other than +1/-1, or a bad
        stroke, naming the value.
    """

    kind = "five_bar"
    kind_label = "five-bar"
    _parameter_attributes = MappingProxyType({
        "a1": ("a1x", "a1y"), "a2": ("a2x", "a2y"), "proximal": ("l11", "l12"),
        "distal": ("l21", "l22"), "offsets": ("q1_offset", "q2_offset")})

    def __init__(self, *, a1: Sequence[float], a2: Sequence[float],
                 proximal: Sequence[float], distal: Sequence[float], working_mode: int = 1,
                 leg_modes: Sequence[int] = (1, -1), offsets: Sequence[float] = (0.0, 0.0),
                 stroke: Sequence[Sequence[float]] | None = None,
                 resolution: float | None = None,
                 limits: tuple[ActuatorLimits, ActuatorLimits] | None = None,
                 parameters: ParameterSet | None = None,
                 frames: Mapping[str, Sequence[float]] | None = None,
                 name: str = "five-bar", description: str = "",
                 source: str = "<memory>") -> None:
        self.a1, self.a2 = _pair(a1, "a1"), _pair(a2, "a2")
        self.proximal, self.distal = _pair(proximal, "proximal"), _pair(distal, "distal")
        self.offsets = _pair(offsets, "offsets")
        for what, pair in (("proximal", self.proximal), ("distal", self.distal)):
            if min(pair) <= 0:
                raise InvalidInputError(f"{what} lengths must be positive (mm), got {pair}",
                                        name=what)
        for what, pair in (("a1", self.a1), ("a2", self.a2), ("proximal", self.proximal),
                           ("distal", self.distal)):
            if max(abs(v) for v in pair) > MAX_LENGTH:
                raise InvalidInputError(f"{what} = {pair} lies beyond {MAX_LENGTH:g} mm: not a "
                                        "dimension of this device (a unit typed wrong?)",
                                        name=what)
        if max(abs(o) for o in self.offsets) > TWO_PI:
            raise InvalidInputError(f"offsets = {self.offsets} rad exceed a full turn",
                                    name="offsets")
        if math.dist(self.a1, self.a2) == 0.0:
            raise InvalidInputError(f"base pivots a1 and a2 coincide at {self.a1}", name="a2")
        self.working_mode = _mode(working_mode, "working_mode")
        if len(leg_modes) != 2:
            raise InvalidInputError(f"leg_modes must be two of +1/-1, got {leg_modes!r}",
                                    name="leg_modes")
        self.leg_modes = (_mode(leg_modes[0], "leg_modes[0]"), _mode(leg_modes[1],
                                                                     "leg_modes[1]"))
        self.stroke: tuple[tuple[float, float], tuple[float, float]] | None = None
        if stroke is not None:
            if len(stroke) != 2:
                raise InvalidInputError(f"stroke must be two (lo, hi) ranges, got {stroke!r}",
                                        name="stroke")
            ranges = (_pair(stroke[0], "stroke of q1"), _pair(stroke[1], "stroke of q2"))
            for i, (lo, hi) in enumerate(ranges):
                if not lo < hi <= lo + TWO_PI + 1e-12:
                    raise InvalidInputError(f"stroke of q{i + 1} must satisfy lo < hi <= lo + "
                                            f"360 deg, got [{math.degrees(lo):g}, "
                                            f"{math.degrees(hi):g}] deg", name="stroke")
            self.stroke = ranges
        if resolution is not None and (isinstance(resolution, bool)
                                       or not isinstance(resolution, int | float)
                                       or not (math.isfinite(resolution) and resolution > 0)):
            raise InvalidInputError(f"resolution must be a positive angle (rad), got "
                                    f"{resolution!r}", name="resolution")
        self.resolution = resolution
        self.limits = limits
        self._frames = MappingProxyType({"device": (0.0, 0.0)} | {
            frame_name(k): _pair(v, f"frame {k}") for k, v in (frames or {}).items()})
        self._name, self.description, self.source = name, description, source
        nominal = (*self.a1, *self.a2, *self.proximal, *self.distal, *self.offsets)
        self._parameters = parameter_set(
            {n: (v, "rad" if n.endswith("offset") else "mm", _DESCRIPTIONS[n])
             for n, v in zip(PARAMETER_NAMES, nominal, strict=True)}, parameters, "five-bar")

    def __repr__(self) -> str:
        return (f"FiveBar(a1={self.a1}, a2={self.a2}, proximal={self.proximal}, "
                f"distal={self.distal}, working_mode={self.working_mode}, "
                f"leg_modes={self.leg_modes}, offsets={self.offsets})")

    # -------------------------------------------------------------- the protocol
    @property
    def name(self) -> str:
        """A label shown in reports."""
        return self._name

    @property
    def parameters(self) -> ParameterSet:
        """a1x, a1y, a2x, a2y, l11, l12, l21, l22 (mm), q1_offset, q2_offset (rad)."""
        return self._parameters

    @property
    def inputs(self) -> tuple[Coordinate, ...]:
        """``q1, q2``: actuated angles, rad."""
        return _INPUTS

    @property
    def outputs(self) -> tuple[Coordinate, ...]:
        """``x, y``: the end effector P, mm, device frame."""
        return _OUTPUTS

    def _values(self, params: Params, q: Array | None = None) -> tuple[Any, bool]:
        """Parameter values as 10 entries (numpy scalars for one vector, which overflow to inf
        instead of raising, arrays for a batch, checked to broadcast against ``q``)."""
        v = resolve_parameters(self._parameters, params)
        if q is not None and params is not None:
            check_broadcast(v, q)
        if v.ndim == 1:
            return tuple(np.float64(x) for x in v), False
        return tuple(v[..., i] for i in range(10)), True

    @property
    def input_bounds(self) -> Array:
        """Each input's stroke, rad, shape (2, 2) (+/-inf without strokes: the angles wrap)."""
        if self.stroke is None:
            out = np.full((2, 2), np.inf) * np.array([-1.0, 1.0])
        else:
            out = np.array(self.stroke, dtype=np.float64)
        out.flags.writeable = False
        return out

    @property
    def _bounds(self) -> tuple[float, float, float, float]:
        """The strokes widened by STROKE_TOLERANCE, rad (infinite without strokes)."""
        if self.stroke is None:
            return (-math.inf, math.inf, -math.inf, math.inf)
        (a0, a1), (b0, b1) = self.stroke
        tol = STROKE_TOLERANCE
        return (a0 - tol, a1 + tol, b0 - tol, b1 + tol)

    @property
    def _wrap_lo(self) -> tuple[float, float]:
        """Where each input angle's 2 pi range starts: a stroke's lower limit less its
        tolerance (an angle a rounding below the limit stays inside it), or -pi."""
        if self.stroke is None:
            return (-math.pi, -math.pi)
        return (self.stroke[0][0] - STROKE_TOLERANCE, self.stroke[1][0] - STROKE_TOLERANCE)

    def _in_stroke(self, q1: Any, q2: Any) -> Any:
        return kin.in_stroke(q1, q2, self._bounds)

    def _wrap(self, theta: Any, offset: Any, i: int) -> Any:
        """Input angle q for an actuated angle theta: in [lo - tol, lo - tol + 2 pi) of the
        stroke, or in [-pi, pi) without one."""
        return kin.wrap(theta, offset, self._wrap_lo[i])

    def forward(self, q: ArrayLike, params: Params = None) -> tuple[Array, Mask]:
        """P (..., 2) = [x, y], mm, device frame, from inputs q (..., 2), rad.

        Invalid where the distal links cannot meet, a leg is not in its leg mode, or an input
        is outside its stroke.
        """
        qa = as_inputs(q, 2, ("q1", "q2"))
        return self._evaluate("forward", params, qa)

    def inverse(self, points: ArrayLike, params: Params = None) -> tuple[Array, Mask]:
        """Inputs q (..., 2), rad, that put P at ``points`` (..., 2), mm, device frame, with
        the leg modes; invalid where a leg cannot reach, the posture is not in the working
        mode, or an input leaves its stroke."""
        p = as_points(points, 2, ("x", "y"))
        return self._evaluate("inverse", params, p)

    def _evaluate(self, name: str, params: Params, pairs: Array) -> tuple[Array, Mask]:
        """The forward or inverse kernel of :mod:`.kinematics` on ``pairs`` (..., 2): compiled
        for a large batch of one parameter vector or of one vector per point (the backend's
        settings permitting), else numpy (in blocks for one vector, broadcast for many)."""
        v, batch = self._values(params, pairs)
        modes, wm, bounds, lo = self.leg_modes, self.working_mode, self._bounds, self._wrap_lo
        compiled = backend.compiled(_COMPILED, pairs.size // 2)
        if compiled is not None and (not batch or np.shape(v[0]) == pairs.shape[:-1]):
            values = (np.array(v, dtype=np.float64)[None, :] if not batch else
                      np.stack(np.broadcast_arrays(*v), axis=-1).reshape(-1, 10))
            return fill_pairs(lambda flat, out, ok: compiled.evaluate(
                name, values, flat, wm, modes, bounds, lo, out, ok), pairs)

        def kernel(a: Any, b: Any) -> tuple[Any, Any, Any]:
            if name == "forward":
                return kin.forward_checked(v, a, b, wm, modes, bounds)
            return kin.inverse_checked(v, a, b, modes, wm, bounds, lo)

        if not batch:
            return evaluate_pairs(kernel, pairs)
        return evaluate_broadcast(kernel, pairs[..., 0], pairs[..., 1])

    def _jacobians(self, q: ArrayLike, params: Params) -> tuple[Array, Array]:
        qa = as_inputs(q, 2, ("q1", "q2"))
        v, _ = self._values(params, qa)
        with np.errstate(all="ignore"):
            jq, jp = kin.jacobians(v, qa[..., 0], qa[..., 1], self.working_mode)
        _, ok = self.forward(qa, params)
        bad = ~ok[..., None, None]
        return np.where(bad, np.nan, jq), np.where(bad, np.nan, jp)

    def jacobian_inputs(self, q: ArrayLike, params: Params = None) -> Array:
        """d(x, y)/d(q1, q2), mm/rad, shape (..., 2, 2) (NaN at invalid postures)."""
        return self._jacobians(q, params)[0]

    def jacobian_params(self, q: ArrayLike, params: Params = None) -> Array:
        """d(x, y)/d(parameters), shape (..., 2, 10): mm/mm, and mm/rad for the offsets."""
        return self._jacobians(q, params)[1]

    def singularity(self, q: ArrayLike, params: Params = None) -> FiveBarSingularity:
        """Distances to the serial and parallel singularities at inputs q (..., 2)."""
        qa = as_inputs(q, 2, ("q1", "q2"))
        v, _ = self._values(params)
        with np.errstate(all="ignore"):
            s1, s2, par = kin.singularity_measures(v, qa[..., 0], qa[..., 1], self.working_mode)
            _, ok = self.forward(qa, params)  # another assembly's posture is not this one's
            gone = np.where(ok, 0.0, np.nan)
            s1, s2, par = s1 + gone, s2 + gone, par + gone
            serial = np.stack(np.broadcast_arrays(s1, s2), axis=-1)
            distance = np.minimum(np.minimum(s1, s2), par)
        return FiveBarSingularity(serial, np.asarray(par), np.asarray(distance),
                                  condition_number(self.jacobian_inputs(qa, params)))

    # -------------------------------------------------------------- a device
    @property
    def frames(self) -> Mapping[str, tuple[float, float]]:
        """``device`` (0, 0) and any frame the device file names, read-only."""
        return self._frames

    @property
    def home_inputs(self) -> Array:
        """Inputs of the best-conditioned posture of the workspace grid (drawn in sketches),
        read-only."""
        return self._reference

    @cached_property
    def _reference(self) -> Array:
        ws = self.workspace()
        best = np.unravel_index(np.nanargmin(ws.condition), ws.condition.shape)
        q, _ = self.inverse(ws.grid[best])
        q.flags.writeable = False   # cached on an immutable mechanism
        return q

    def workspace(self, samples: int = 201) -> PlanarWorkspace:
        """Where P can go in the working mode with the leg modes (and strokes), on a grid of
        ``samples`` x ``samples`` points over the bounding box of both legs' reach.

        Raises
        ------
        InvalidInputError
            Fewer than 11 or more than 4001 samples per axis.
        UnreachableError
            No point of the grid is reachable.
        """
        if isinstance(samples, bool) or not isinstance(samples, int) or not 11 <= samples <= 4001:
            raise InvalidInputError(f"samples must be a whole number from 11 to 4001, got "
                                    f"{samples!r}", name="samples")
        return self._workspace(samples)

    def _workspace(self, samples: int) -> PlanarWorkspace:
        label = (f"working mode {self.working_mode:+d}, leg modes ({self.leg_modes[0]:+d}, "
                 f"{self.leg_modes[1]:+d})")
        if self.stroke is not None:
            label += ", strokes " + ", ".join(
                f"q{i + 1} [{math.degrees(lo):g}, {math.degrees(hi):g}] deg"
                for i, (lo, hi) in enumerate(self.stroke))
        box = reach_box(self.a1, self.a2, self.proximal, self.distal)
        v, _ = self._values(None)

        def margin(x: Array, y: Array) -> Array:
            return np.asarray(kin.slack(v, x, y, self.leg_modes, self.working_mode,
                                        self.stroke))

        return reachable_region(self, box, label, samples, slack=margin)

    def sketch(self, q: ArrayLike | None = None) -> list[Polyline]:
        """The base A1A2 and both legs A_i B_i P at inputs ``q`` (default: :attr:`home_inputs`)."""
        qa = self.home_inputs if q is None else as_inputs(q, 2, ("q1", "q2"))
        v, _ = self._values(None)
        with np.errstate(all="ignore"):
            p = kin.posture(v, qa[0], qa[1], self.working_mode)
        P = (float(p["px"]), float(p["py"]))
        b1, b2 = (float(p["b1x"]), float(p["b1y"])), (float(p["b2x"]), float(p["b2y"]))
        return [Polyline("base A1A2", np.array([self.a1, self.a2]), "base", ("A1", "A2")),
                Polyline("legs", np.array([self.a1, b1, P]), "link", ("", "B1", "P")),
                Polyline("", np.array([self.a2, b2, P]), "link", ("", "B2", ""))]

    margin_unit = "degrees from the strokes and from singular alignments"
    actuator_units = ("rad/s", "rad/s^2")
    command_columns = ("q1", "q2")

    def setpoint_columns(self, points: Array, inputs: Array, commanded: Array
                         ) -> dict[str, tuple[Array, str]]:
        """``x, y`` (P, device frame, mm) and ``q1, q2`` (the commanded angles, rad)."""
        return {"x": (points[:, 0], ".6f"), "y": (points[:, 1], ".6f"),
                "q1": (commanded[:, 0], ".12f"), "q2": (commanded[:, 1], ".12f")}

    def admissible(self, points: ArrayLike, margin: float) -> Mask:
        """Reachable with every input at least ``margin`` degrees inside its stroke and every
        singular alignment (a leg stretched or folded, the distal links in line) at least
        ``margin`` degrees away."""
        margin = one_number("margin", margin, self.margin_unit)
        if not (math.isfinite(margin) and 0 <= margin < 90):
            raise InvalidInputError(f"a margin of {margin:g} deg must lie in [0, 90) deg",
                                    name="margin")
        q, ok = self.inverse(points)
        m = math.radians(margin)
        with np.errstate(invalid="ignore"):
            s = self.singularity(np.where(ok[..., None], q, 0.0))
            ok = ok & (s.distance >= math.sin(m))
            if self.stroke is not None:
                for i, (lo, hi) in enumerate(self.stroke):
                    ok = ok & (q[..., i] >= lo + m) & (q[..., i] <= hi - m)
        return np.asarray(ok)

    def admissible_region(self, margin: float) -> Array:
        """The largest outline of the admissible points of the workspace's grid."""
        ws = self.workspace()
        inside = np.isfinite(ws.condition)
        ok = np.zeros(inside.shape, dtype=bool)
        ok[inside] = self.admissible(ws.grid[inside], margin)
        if ok.sum() < 4:
            raise InvalidInputError(f"a margin of {margin:g} deg leaves no region of the "
                                    "workspace", name="margin")
        return outlines_of(ok, reach_box(self.a1, self.a2, self.proximal, self.distal))[0]

    @property
    def command_resolution(self) -> tuple[float | None, float | None]:
        """The device file's ``[encoders] resolution`` on both actuators (None: continuous)."""
        return (self.resolution, self.resolution)

    def command(self, q: ArrayLike) -> Array:
        """Inputs rounded to the command :attr:`resolution` (unchanged without one)."""
        qa = as_inputs(q, 2, ("q1", "q2"))
        if self.resolution is None:
            return qa.copy()
        return np.round(qa / self.resolution) * self.resolution

    def describe(self) -> dict[str, Any]:
        """Pivots, lengths, modes, offsets (deg), strokes (deg), parameters and frames."""
        return seam_description(self) | {
            "a1": list(self.a1), "a2": list(self.a2),
            "proximal": list(self.proximal), "distal": list(self.distal),
            "working_mode": self.working_mode, "leg_modes": list(self.leg_modes),
            "offsets_deg": [math.degrees(o) for o in self.offsets],
            "stroke_deg": (None if self.stroke is None else
                           [[math.degrees(a), math.degrees(b)] for a, b in self.stroke]),
            "resolution_deg": (None if self.resolution is None else
                               math.degrees(self.resolution)),
            "base_distance": math.dist(self.a1, self.a2),
            "parameters": self._parameters.as_dict(),
            "frames": {k: list(v) for k, v in self.frames.items()}}

    def summary_rows(self) -> list[tuple[str, str, str]]:
        """Modes, offsets, strokes, resolution, base distance and frames."""
        rows = [("working mode", f"{self.working_mode:+d}", "+1: P left of B1 -> B2"),
                ("leg modes", f"({self.leg_modes[0]:+d}, {self.leg_modes[1]:+d})",
                 "+1: elbow B_i left of the ray A_i -> P"),
                ("|A1A2|", f"{math.dist(self.a1, self.a2):.6g}", "base distance (derived), mm")]
        if self.stroke is not None:
            for i, (lo, hi) in enumerate(self.stroke):
                rows.append((f"stroke q{i + 1}", f"[{math.degrees(lo):g}, {math.degrees(hi):g}]",
                             "input range, deg"))
        if self.resolution is not None:
            rows.append(("resolution", f"{math.degrees(self.resolution):g}",
                         "command resolution, deg"))
        for name, (x, y) in self.frames.items():
            if name != "device":
                rows.append((f"{name} frame", f"({x:g}, {y:g})",
                             "its origin in the device frame, mm"))
        return rows

    def posture_details(self, q: ArrayLike) -> dict[str, tuple[Array, str, str]]:
        """The distance to the nearest singularity (a sine, 0 = singular) of inputs q."""
        s = self.singularity(q)
        return {"singularity_distance": (s.distance, "|sin|",
                                         "distance to singularity (0 = singular)")}

    def checked_forward(self, q: ArrayLike) -> Array:
        """P (..., 2) from inputs, raising for the first invalid posture with its reason."""
        qa = as_inputs(q, 2, ("q1", "q2"))
        out, ok = self.forward(qa)
        if not ok.all():
            self._explain_forward(qa, ok)
        return out

    def checked_inverse(self, points: ArrayLike, frame: str = "device") -> Array:
        """Inputs (..., 2) for P at points in ``frame``, raising for the first unreachable
        target with its reason."""
        p = self.to_device(points, frame)
        q, ok = self.inverse(p)
        if not ok.all():
            self._explain_inverse(p, ok, self.frame_origin(frame), frame)
        return q

    def _explain_forward(self, q: Array, ok: Mask) -> None:
        i = _first_bad(ok)
        q1, q2 = (float(c) for c in q[i])
        where = f"q = ({math.degrees(q1):.4f}, {math.degrees(q2):.4f}) deg"
        if not (math.isfinite(q1) and math.isfinite(q2)):
            raise InvalidInputError(f"inputs must be finite, got ({math.degrees(q1)}, "
                                    f"{math.degrees(q2)}) deg",
                                    name="inputs", index=i)
        self._explain_stroke(np.array([q1, q2]), where)
        v, _ = self._values(None)
        with np.errstate(all="ignore"):
            p = kin.posture(v, q1, q2, self.working_mode)
            x, y, in_modes = kin.forward_points(v, q1, q2, self.working_mode, self.leg_modes)
        if np.isfinite(x) and np.isfinite(y) and not bool(in_modes):
            sides = []
            for leg, (a, mode) in enumerate(zip((self.a1, self.a2), self.leg_modes,
                                                strict=True), start=1):
                b = (float(p[f"b{leg}x"]), float(p[f"b{leg}y"]))
                side = (x - a[0]) * (b[1] - a[1]) - (y - a[1]) * (b[0] - a[0])
                if mode * side < 0:
                    sides.append(f"leg {leg} in leg mode {-mode:+d}")
            raise self.unreachable(
                f"{where} puts P at ({float(x):.4f}, {float(y):.4f}) mm with "
                f"{' and '.join(sides)}; this five-bar is assembled in leg modes "
                f"({self.leg_modes[0]:+d}, {self.leg_modes[1]:+d}) (+1: elbow B_i left of the ray "
                "A_i -> P) and cannot cross a serial singularity to get there", (q1, q2),
                f"leg modes ({self.leg_modes[0]:+d}, {self.leg_modes[1]:+d})", 0.0)
        d = math.hypot(float(p["b2x"] - p["b1x"]), float(p["b2y"] - p["b1y"]))
        l21, l22 = self.distal
        if d > l21 + l22:
            raise self.unreachable(f"{where} cannot be assembled: |B1B2| = {d:.4f} mm exceeds "
                                   f"l21 + l22 = {l21 + l22:.4f} mm by {d - l21 - l22:.4f} mm",
                                   (q1, q2), f"|B1B2| <= {l21 + l22:.4f} mm", d - l21 - l22)
        lo = abs(l21 - l22)
        raise self.unreachable(f"{where} cannot be assembled: |B1B2| = {d:.4f} mm is below "
                               f"|l21 - l22| = {lo:.4f} mm by {lo - d:.4f} mm", (q1, q2),
                               f"|B1B2| >= {lo:.4f} mm", lo - d)

    def _explain_stroke(self, q: Array, where: str, *, periodic: bool = False) -> None:
        """Raise for the first input outside its stroke. A ``periodic`` angle (an inverse's,
        known only modulo 360 deg) is shown on the side of the stroke it is nearer to."""
        if self.stroke is None:
            return
        for i, (lo, hi) in enumerate(self.stroke):
            angle = float(q[i])
            if lo - STROKE_TOLERANCE <= angle <= hi + STROKE_TOLERANCE:
                continue
            if periodic and angle > hi and (lo - (angle - TWO_PI)) < angle - hi:
                angle -= TWO_PI  # nearer to the lower limit, the other way round
            below = angle < lo
            ex = lo - angle if below else angle - hi
            raise self.unreachable(
                f"{where} needs q{i + 1} = {math.degrees(angle):.4f} deg, "
                f"{'below' if below else 'beyond'} its stroke [{math.degrees(lo):g}, "
                f"{math.degrees(hi):g}] deg by {math.degrees(ex):.4f} deg", q,
                f"{math.degrees(lo):g} <= q{i + 1} <= {math.degrees(hi):g} deg", ex)

    def _explain_inverse(self, points: Array, ok: Mask, origin: Array, frame: str) -> None:
        i = _first_bad(ok)
        x, y = (float(c) for c in points[i])
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InvalidInputError(f"target must be finite, got ({x}, {y}) mm", name="points",
                                    index=i)
        where = f"target P = ({x:.4f}, {y:.4f}) mm (device frame)"
        if frame != "device":
            where += f" = ({x - origin[0]:.4f}, {y - origin[1]:.4f}) mm ({frame} frame)"
        for leg, (a, l1, l2) in enumerate(zip((self.a1, self.a2), self.proximal, self.distal,
                                              strict=True), start=1):
            r = math.dist(a, (x, y))
            if r > l1 + l2 or r < abs(l1 - l2):
                limit = (f"|A{leg}P| <= l1{leg} + l2{leg} = {l1 + l2:.4f} mm" if r > l1 + l2
                         else f"|A{leg}P| >= |l1{leg} - l2{leg}| = {abs(l1 - l2):.4f} mm")
                ex = r - (l1 + l2) if r > l1 + l2 else abs(l1 - l2) - r
                raise self.unreachable(f"{where} is out of reach of leg {leg}: |A{leg}P| = "
                                       f"{r:.4f} mm, limit {limit}, "
                                       f"{'exceeded' if r > l1 + l2 else 'short'} by {ex:.4f} mm",
                                       (x, y), limit, ex)
        v, _ = self._values(None)
        with np.errstate(all="ignore"):
            th1, th2, in_mode = kin.inverse_angles(v, x, y, self.leg_modes, self.working_mode)
        if not bool(in_mode):
            raise self.unreachable(
                f"{where} lies in working mode {-self.working_mode:+d} with leg modes "
                f"({self.leg_modes[0]:+d}, {self.leg_modes[1]:+d}); this five-bar works in mode "
                f"{self.working_mode:+d} (P {'left' if self.working_mode > 0 else 'right'} of "
                "B1 -> B2) and cannot cross the parallel singularity to get there", (x, y),
                f"working mode {self.working_mode:+d}", 0.0)
        q = np.array([self._wrap(th1, v[8], 0), self._wrap(th2, v[9], 1)], dtype=float)
        self._explain_stroke(q, where, periodic=True)

    def calibration_gauge(self) -> dict[str, str]:
        """a1x, a1y and a2y: where the base lies in the plane and how it is turned is a rigid
        motion of the whole five-bar, which the measuring frame of a calibration absorbs; A1
        and A2's y are held where the file puts them, the base length (a2x) stays free."""
        why = ("the base's place and turn in the plane move the whole five-bar rigidly, which "
               "the measuring frame absorbs; A1 (a1x, a1y) and A2's y (a2y) stay where the "
               "device file puts them")
        return {"a1x": why, "a1y": why, "a2y": why}

    def with_parameters(self, params: Params) -> FiveBar:
        """A copy whose nominal parameters are ``params`` (one vector or ParameterSet); frames,
        modes, strokes and limits stay."""
        values = one_parameter_vector(self._parameters, params)
        a1x, a1y, a2x, a2y, l11, l12, l21, l22, o1, o2 = (float(x) for x in values)
        return FiveBar(a1=(a1x, a1y), a2=(a2x, a2y), proximal=(l11, l12), distal=(l21, l22),
                       working_mode=self.working_mode, leg_modes=self.leg_modes,
                       offsets=(o1, o2), stroke=self.stroke, resolution=self.resolution,
                       limits=self.limits, parameters=self._parameters.with_vector(values),
                       frames={k: v for k, v in self._frames.items() if k != "device"},
                       name=self.name, description=self.description,
                       source=self.source)


def _first_bad(ok: Mask) -> tuple[int, ...]:
    if ok.ndim == 0:
        return ()
    return tuple(int(i) for i in np.argwhere(~ok)[0])
