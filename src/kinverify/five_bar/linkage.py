"""The planar five-bar's linkage behind the mechanism seam: :class:`FiveBarLinkage`, the base of
:class:`~kinverify.five_bar.mechanism.FiveBar`.

It holds what the closed chain is: its dimensions, modes, offsets and strokes, checked when it
is built, and what the seam asks of it: the parameters, the inputs ``q1, q2`` (rad) and the
outputs ``x, y`` (the end effector P, mm, device frame), forward and inverse (compiled or numpy),
both Jacobians and the distances to the singularities (:class:`FiveBarSingularity`). What makes
it a device (frames, workspace, sketch, commands, reports, the worded errors of an invalid
posture) is :class:`~kinverify.five_bar.mechanism.FiveBar`'s. Kinematics, modes and
singularities: :mod:`.kinematics`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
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
    as_inputs,
    as_points,
    check_broadcast,
    frame_name,
    parameter_set,
    resolve_parameters,
)
from . import kinematics as kin
from .kinematics import PARAMETER_NAMES

#: The compiled backend's module for this mechanism's kernels.
_COMPILED = "kinverify.five_bar._compiled"

__all__ = ["MAX_LENGTH", "STROKE_TOLERANCE", "FiveBarLinkage", "FiveBarSingularity"]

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


class FiveBarLinkage(PlanarMechanism):
    """The five-bar's closed chain at the seam: built from its dimensions (the keywords of
    :class:`~kinverify.five_bar.mechanism.FiveBar`, the one to build), it gives forward,
    inverse, both Jacobians and the singularities; not a whole device by itself."""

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
