"""The planar five-bar behind the mechanism seam: :class:`FiveBar`.

Inputs are the actuated angles ``q1, q2`` (rad in the API, degrees at the command line and in
files), counter-clockwise from +x; the placed point is the end effector P, ``(x, y)`` mm in
the device frame (the frame the base pivots are given in); the parameters are the base pivots
``a1x, a1y, a2x, a2y``, the link lengths ``l11, l12, l21, l22`` (mm) and the actuators' offsets
``q1_offset, q2_offset`` (rad; the actuated angle is ``theta_i = q_i + q_i_offset``).
Kinematics, modes and singularities: :mod:`.kinematics`.

The five-bar's linkage (dimensions, modes, strokes; forward, inverse, Jacobians,
singularities at the seam) is :class:`~.linkage.FiveBarLinkage`, the base class; this module
adds what makes it a device: frames, workspace and sketch, commands and setpoints, reports,
the worded errors of an invalid posture, the calibration gauge and the copy with new
parameters.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError
from ..mechanism import (
    Params,
    PlanarWorkspace,
    Polyline,
    as_inputs,
    one_number,
    one_parameter_vector,
    seam_description,
)
from . import kinematics as kin
from .linkage import STROKE_TOLERANCE, TWO_PI, FiveBarLinkage, FiveBarSingularity
from .workspace import outlines_of, reach_box, reachable_region

__all__ = ["FiveBar", "FiveBarSingularity"]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]


class FiveBar(FiveBarLinkage):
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
