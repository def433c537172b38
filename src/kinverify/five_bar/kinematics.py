"""Kinematics of the planar five-bar (5R) parallel mechanism, vectorized.

Base pivots A1, A2; proximal links A1B1 (l11) and A2B2 (l12), actuated at A1 and A2; distal
links B1P (l21) and B2P (l22) meeting at the end effector P. All in the device frame (x, y),
mm; angles in radians, counter-clockwise from +x (conventions: ``docs/conventions.md``).

- Actuated angles: theta_i = q_i + offset_i, B_i = A_i + l1i (cos theta_i, sin theta_i).
- **Working mode** +1: P on the left of the directed line B1 -> B2; -1: on the right.
- **Leg mode** of leg i, +1: the elbow B_i on the left of the ray A_i -> P; -1: on the right.

A posture is valid for a five-bar assembled in a working mode and leg modes when the forward
kinematics closes on the working mode's side *and* both legs are in their leg modes: then the
forward and inverse kinematics are inverse maps of each other.

Forward kinematics intersects the circles |P - B1| = l21, |P - B2| = l22 on the working
mode's side; inverse kinematics intersects |B_i - A_i| = l1i, |B_i - P| = l2i on each leg
mode's side. Both Jacobians follow from the loop closures g_i = |P - B_i|^2 - l2i^2 = 0:

    (P - B_i) . dP = (P - B_i) . dB_i + l2i dl2i,
    dB_i = dA_i + (cos, sin)(theta_i) dl1i + l1i (-sin, cos)(theta_i) dtheta_i,

so dP = M^-1 rhs with the rows of M the distal vectors (P - B_i). Singularities: **serial**
(a leg stretched or folded, (P - B_i) parallel to the proximal link: an input loses its
effect) and **parallel** (B1, B2, P aligned, det M = 0: the platform gains a freedom).

Every function takes parameter values ``v`` (10 entries, each a float or an array) in the order
of :data:`PARAMETER_NAMES` and inputs that broadcast against them. No function raises for an
impossible posture: it gives NaN, which callers turn into ``valid = False``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["PARAMETER_NAMES", "Posture", "forward_points", "inverse_angles", "jacobians",
           "posture", "singularity_measures", "slack"]

#: The kinematic parameters, in the order of the mechanism's parameter vector.
PARAMETER_NAMES = ("a1x", "a1y", "a2x", "a2y", "l11", "l12", "l21", "l22", "q1_offset",
                   "q2_offset")

Posture = dict[str, Any]

#: Circles whose intersection's squared relative height is above -this touch (rounding).
TOUCH_TOLERANCE = 1e-12


def _circle_point(cx: Any, cy: Any, r1: Any, ox: Any, oy: Any, r2: Any, side: Any
                  ) -> tuple[Any, Any]:
    """The intersection of |X - (cx, cy)| = r1 and |X - (ox, oy)| = r2 on ``side`` (+1: left
    of the directed line from the first centre to the second)."""
    dx, dy = ox - cx, oy - cy
    d2 = dx * dx + dy * dy
    a = (r1 * r1 - r2 * r2 + d2) / (2.0 * d2)
    h2 = r1 * r1 / d2 - a * a  # (height / distance)^2 of the intersection; < 0: none
    # circles that touch, up to rounding, meet in one point (a singular posture), not none;
    # written without np.where, so that the compiled backend runs it on floats too
    h = np.sqrt(h2 * ((h2 >= 0.0) | (h2 <= -TOUCH_TOLERANCE)))
    return cx + a * dx - side * h * dy, cy + a * dy + side * h * dx


def _points(v: Any, q1: Any, q2: Any, working_mode: int) -> tuple[Any, ...]:
    """(c1, s1, c2, s2, b1x, b1y, b2x, b2y, px, py) of inputs (q1, q2), rad."""
    a1x, a1y, a2x, a2y, l11, l12, l21, l22, o1, o2 = v
    t1, t2 = q1 + o1, q2 + o2
    c1, s1, c2, s2 = np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2)
    b1x, b1y = a1x + l11 * c1, a1y + l11 * s1
    b2x, b2y = a2x + l12 * c2, a2y + l12 * s2
    px, py = _circle_point(b1x, b1y, l21, b2x, b2y, l22, working_mode)
    return c1, s1, c2, s2, b1x, b1y, b2x, b2y, px, py


def posture(v: Any, q1: Any, q2: Any, working_mode: int) -> Posture:
    """B1, B2 and P of inputs (q1, q2), rad: the forward kinematics' every point."""
    return dict(zip(("c1", "s1", "c2", "s2", "b1x", "b1y", "b2x", "b2y", "px", "py"),
                    _points(v, q1, q2, working_mode), strict=True))


def forward_points(v: Any, q1: Any, q2: Any, working_mode: int, leg_modes: tuple[int, int]
                   ) -> tuple[Any, Any, Any]:
    """P = (x, y), mm, device frame, from inputs (q1, q2), rad (NaN where it cannot close),
    and whether both legs are in their leg modes there (else the inverse kinematics, which
    keeps the leg modes, would not give these inputs back)."""
    a1x, a1y, a2x, a2y, _, _, l21, l22, _, _ = v
    _, _, _, _, b1x, b1y, b2x, b2y, px, py = _points(v, q1, q2, working_mode)
    tol = -1e-12 * (l21 + l22) ** 2  # on the boundary itself both leg modes meet
    side1 = (px - a1x) * (b1y - a1y) - (py - a1y) * (b1x - a1x)
    side2 = (px - a2x) * (b2y - a2y) - (py - a2y) * (b2x - a2x)
    in_modes = (leg_modes[0] * side1 >= tol) & (leg_modes[1] * side2 >= tol)
    return px, py, in_modes


def inverse_angles(v: Any, x: Any, y: Any, leg_modes: tuple[int, int], working_mode: int
                   ) -> tuple[Any, Any, Any]:
    """Actuated angles theta_1, theta_2 (rad, in (-pi, pi]) that put P at (x, y), and whether
    that posture is in the working mode (NaN angles where a leg cannot reach P)."""
    a1x, a1y, a2x, a2y, l11, l12, l21, l22, _, _ = v
    b1x, b1y = _circle_point(a1x, a1y, l11, x, y, l21, leg_modes[0])
    b2x, b2y = _circle_point(a2x, a2y, l12, x, y, l22, leg_modes[1])
    th1 = np.arctan2(b1y - a1y, b1x - a1x)
    th2 = np.arctan2(b2y - a2y, b2x - a2x)
    cross = (b2x - b1x) * (y - b1y) - (b2y - b1y) * (x - b1x)
    scale = (l21 + l22) ** 2
    in_mode = working_mode * cross >= -1e-12 * scale  # on the line itself: both modes meet
    return th1, th2, in_mode


def slack(v: Any, x: Any, y: Any, leg_modes: tuple[int, int], working_mode: int,
          stroke: tuple[tuple[float, float], tuple[float, float]] | None) -> Any:
    """A continuous signed margin of the inverse kinematics at points (x, y): positive where P
    is reachable in the modes and strokes, zero on the workspace's boundary, negative outside.

    The smallest of: each leg's reach (the squared relative height of its circle
    intersection), the working mode's side (the signed area of B1, B2, P over
    (l21 + l22)^2) and each input's distance to its stroke limits (rad). Contouring it at 0
    draws the boundary without the stair steps of a contoured mask.
    """
    a1x, a1y, a2x, a2y, l11, l12, l21, l22, o1, o2 = v
    margins = []
    for ax, ay, l1, l2 in ((a1x, a1y, l11, l21), (a2x, a2y, l12, l22)):
        rx, ry = x - ax, y - ay
        r2 = rx * rx + ry * ry
        a = (r2 + l1 * l1 - l2 * l2) / (2.0 * r2)
        margins.append(l1 * l1 / r2 - a * a)
    th1, th2, _ = inverse_angles(v, x, y, leg_modes, working_mode)
    b1x, b1y = a1x + l11 * np.cos(th1), a1y + l11 * np.sin(th1)
    b2x, b2y = a2x + l12 * np.cos(th2), a2y + l12 * np.sin(th2)
    cross = (b2x - b1x) * (y - b1y) - (b2y - b1y) * (x - b1x)
    margins.append(working_mode * cross / (l21 + l22) ** 2)
    if stroke is not None:
        for th, o, (lo, hi) in ((th1, o1, stroke[0]), (th2, o2, stroke[1])):
            q = lo + np.mod(th - o - lo, 2.0 * np.pi)  # in [lo, lo + 2 pi)
            # inside: the distance to the nearer limit; outside: minus the angle to the nearer
            # limit either way round, so that the margin passes through 0 at both limits
            margins.append(np.where(q <= hi, np.minimum(q - lo, hi - q),
                                    -np.minimum(q - hi, lo + 2.0 * np.pi - q)))
    out = margins[0]
    for m in margins[1:]:
        out = np.fmin(out, m)  # a margin that is undefined (no reach) leaves the others
    return out


def jacobians(v: Any, q1: Any, q2: Any, working_mode: int) -> tuple[Any, Any]:
    """d(P)/d(q), shape (..., 2, 2), and d(P)/d(parameters), shape (..., 2, 10)."""
    _, _, _, _, l11, l12, l21, l22, _, _ = v
    p = posture(v, q1, q2, working_mode)
    e1x, e1y = p["px"] - p["b1x"], p["py"] - p["b1y"]  # distal vectors P - B_i
    e2x, e2y = p["px"] - p["b2x"], p["py"] - p["b2y"]
    det = e1x * e2y - e1y * e2x
    t1 = l11 * (p["c1"] * e1y - p["s1"] * e1x)  # (P - B1) . l11 (-sin, cos)
    t2 = l12 * (p["c2"] * e2y - p["s2"] * e2x)

    def solve(r1: Any, r2: Any) -> Any:
        """M^-1 (r1, r2) with M = [[e1x, e1y], [e2x, e2y]], stacked as (..., 2)."""
        dx = (e2y * r1 - e1y * r2) / det
        dy = (-e2x * r1 + e1x * r2) / det
        return np.stack(np.broadcast_arrays(dx, dy), axis=-1)

    zero = np.zeros_like(det)
    jq = np.stack([solve(t1, zero), solve(zero, t2)], axis=-1)
    columns = [solve(e1x, zero), solve(e1y, zero), solve(zero, e2x), solve(zero, e2y),
               solve(p["c1"] * e1x + p["s1"] * e1y, zero),
               solve(zero, p["c2"] * e2x + p["s2"] * e2y),
               solve(l21 + zero, zero), solve(zero, l22 + zero),
               solve(t1, zero), solve(zero, t2)]
    return jq, np.stack(columns, axis=-1)


def singularity_measures(v: Any, q1: Any, q2: Any, working_mode: int) -> tuple[Any, Any, Any]:
    """Distances to the singularities, each a sine in [0, 1] (0 = singular):

    serial_1, serial_2 = |sin| of the angle between leg i's proximal and distal links;
    parallel = |sin| of the angle between the two distal links.
    """
    _, _, _, _, _, _, l21, l22, _, _ = v
    p = posture(v, q1, q2, working_mode)
    u1x, u1y = (p["px"] - p["b1x"]) / l21, (p["py"] - p["b1y"]) / l21
    u2x, u2y = (p["px"] - p["b2x"]) / l22, (p["py"] - p["b2y"]) / l22
    serial1 = np.abs(p["c1"] * u1y - p["s1"] * u1x)
    serial2 = np.abs(p["c2"] * u2y - p["s2"] * u2x)
    parallel = np.abs(u1x * u2y - u1y * u2x)
    return serial1, serial2, parallel


def in_stroke(q1: Any, q2: Any, bounds: tuple[float, float, float, float]) -> Any:
    """Both inputs finite and within [bounds[0], bounds[1]] x [bounds[2], bounds[3]] (rad;
    infinite bounds for a five-bar without strokes)."""
    return (np.isfinite(q1) & np.isfinite(q2) & (q1 >= bounds[0]) & (q1 <= bounds[1])
            & (q2 >= bounds[2]) & (q2 <= bounds[3]))


def wrap(theta: Any, offset: Any, lo: float) -> Any:
    """The input angle q = theta - offset, rad, in [lo, lo + 2 pi)."""
    return lo + np.mod(theta - offset - lo, 2.0 * np.pi)


def forward_checked(v: Any, q1: Any, q2: Any, working_mode: int, leg_modes: tuple[int, int],
                    bounds: tuple[float, float, float, float]) -> tuple[Any, Any, Any]:
    """P = (x, y), mm, device frame, and whether it is valid: the distal links meet, both legs
    are in their leg modes, and the inputs are in their strokes."""
    x, y, in_modes = forward_points(v, q1, q2, working_mode, leg_modes)
    return x, y, in_modes & np.isfinite(x) & np.isfinite(y) & in_stroke(q1, q2, bounds)


def inverse_checked(v: Any, x: Any, y: Any, leg_modes: tuple[int, int], working_mode: int,
                    bounds: tuple[float, float, float, float], wrap_lo: tuple[float, float]
                    ) -> tuple[Any, Any, Any]:
    """Inputs (q1, q2), rad, each in [wrap_lo, wrap_lo + 2 pi), that put P at (x, y), and
    whether the posture is in the working mode and the strokes."""
    th1, th2, in_mode = inverse_angles(v, x, y, leg_modes, working_mode)
    q1, q2 = wrap(th1, v[8], wrap_lo[0]), wrap(th2, v[9], wrap_lo[1])
    return q1, q2, in_mode & in_stroke(q1, q2, bounds)
