"""Rest-to-rest motion profiles along a path: trapezoidal and S-curve (jerk-limited).

A profile is a list of phases of constant jerk; within a phase of duration T starting at
(s0, v0, a0) with jerk j: a = a0 + j t, v = v0 + a0 t + j t^2/2, s = s0 + v0 t + a0 t^2/2 +
j t^3/6. The trapezoid has phases of constant acceleration (j = 0); the S-curve is the
"double S" of Biagiotti and Melchiorri (Trajectory Planning for Automatic Machines and Robots,
2008, section 3.4) for zero initial and final speed, with the speed or acceleration reduced
when the length is too short to reach them. Units: mm, s.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError

__all__ = ["ChainedProfile", "MotionProfile", "chain", "s_curve", "trapezoid"]

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class MotionProfile:
    """Arc length s(t), speed and acceleration of a rest-to-rest move.

    Attributes
    ----------
    durations, accelerations, jerks : ndarray
        Per phase: duration (s), acceleration at its start (mm/s^2), jerk (mm/s^3).
    length : float
        mm.
    v_peak, a_peak : float
        The largest speed and acceleration reached.
    kind : str
    """

    durations: Array
    accelerations: Array
    jerks: Array
    length: float
    v_peak: float
    a_peak: float
    kind: str

    @property
    def duration(self) -> float:
        """Total time, s."""
        return float(self.durations.sum())

    def _starts(self) -> tuple[Array, Array, Array]:
        t0 = np.concatenate([[0.0], np.cumsum(self.durations)[:-1]])
        s0, v0 = [0.0], [0.0]
        for d, a, j in zip(self.durations[:-1], self.accelerations[:-1], self.jerks[:-1],
                           strict=True):
            s0.append(s0[-1] + v0[-1] * d + a * d * d / 2 + j * d**3 / 6)
            v0.append(v0[-1] + a * d + j * d * d / 2)
        return t0, np.array(s0), np.array(v0)

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """(s, v, a) at times ``t`` (s); before 0 at rest at 0, after the end at rest at the end."""
        tv = np.asarray(t, dtype=np.float64)
        t0, s0, v0 = self._starts()
        k = np.clip(np.searchsorted(t0, tv, side="right") - 1, 0, len(t0) - 1)
        tau = np.clip(tv - t0[k], 0.0, self.durations[k])
        a0, j = self.accelerations[k], self.jerks[k]
        s = s0[k] + v0[k] * tau + a0 * tau**2 / 2 + j * tau**3 / 6
        v = v0[k] + a0 * tau + j * tau**2 / 2
        a = a0 + j * tau
        after = tv >= self.duration
        s = np.where(after, self.length, np.where(tv <= 0, 0.0, s))
        v = np.where(after | (tv <= 0), 0.0, v)
        a = np.where(after | (tv <= 0), 0.0, a)
        return np.minimum(s, self.length), v, a


def _check(length: float, **limits: float) -> None:
    if not (math.isfinite(length) and length > 0):
        raise InvalidInputError(f"the path length must be > 0 mm, got {length}", name="length")
    for name, v in limits.items():
        if not (math.isfinite(v) and v > 0):
            raise InvalidInputError(f"{name} must be > 0, got {v}", name=name)


def trapezoid(length: float, v_max: float, a_max: float) -> MotionProfile:
    """Trapezoidal speed profile over ``length`` mm with speed and acceleration limits.

    Triangular (peak speed sqrt(length a_max) < v_max) when the path is too short to cruise.
    """
    _check(length, v_max=v_max, a_max=a_max)
    v = min(v_max, math.sqrt(length * a_max))
    ta = v / a_max
    tv = (length - v * ta) / v
    dur = np.array([ta, max(tv, 0.0), ta])
    acc = np.array([a_max, 0.0, -a_max])
    return MotionProfile(dur, acc, np.zeros(3), float(length), v, a_max, "trapezoid")


def s_curve(length: float, v_max: float, a_max: float, j_max: float) -> MotionProfile:
    """Jerk-limited ("double S") profile over ``length`` mm, rest to rest.

    Seven phases: jerk +j, 0, -j (accelerate), cruise, -j, 0, +j (decelerate).
    """
    _check(length, v_max=v_max, a_max=a_max, j_max=j_max)
    # acceleration phase for reaching v: Tj (jerk) and Ta (total)
    def phase(v: float, a: float) -> tuple[float, float]:
        if v * j_max >= a * a:
            tj = a / j_max
            return tj, tj + v / a
        tj = math.sqrt(v / j_max)
        return tj, 2 * tj

    tj, ta = phase(v_max, a_max)
    tv = length / v_max - ta
    if tv < 0:  # no cruise: find the largest reachable peak speed (bisection: s(v) is monotone)
        lo, hi = 0.0, v_max
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            _, ta_m = phase(mid, a_max)
            if mid * ta_m <= length:
                lo = mid
            else:
                hi = mid
        v = lo
        tj, ta = phase(v, a_max)
        tv = length / v - ta
    else:
        v = v_max
    a_lim = j_max * tj
    ta_flat = ta - 2 * tj
    dur = np.array([tj, ta_flat, tj, max(tv, 0.0), tj, ta_flat, tj])
    acc = np.array([0.0, a_lim, a_lim, 0.0, 0.0, -a_lim, -a_lim])
    jerk = np.array([j_max, 0.0, -j_max, 0.0, -j_max, 0.0, j_max])
    prof = MotionProfile(dur, acc, jerk, float(length), v, a_lim, "s-curve")
    # the end state by construction: s(T) = v Ta + v Tv = length (up to rounding)
    return prof


@dataclasses.dataclass(frozen=True)
class ChainedProfile:
    """Rest-to-rest profiles one after the other: the blade stops at each corner of a path.

    Attributes
    ----------
    pieces : tuple of MotionProfile
    """

    pieces: tuple[MotionProfile, ...]

    @property
    def length(self) -> float:
        """Total length, mm."""
        return float(sum(p.length for p in self.pieces))

    @property
    def duration(self) -> float:
        """Total time, s."""
        return float(sum(p.duration for p in self.pieces))

    @property
    def v_peak(self) -> float:
        """Highest speed reached, mm/s."""
        return max(p.v_peak for p in self.pieces)

    @property
    def a_peak(self) -> float:
        """Highest acceleration reached, mm/s^2."""
        return max(p.a_peak for p in self.pieces)

    @property
    def kind(self) -> str:
        """"trapezoid" or "s-curve"."""
        return self.pieces[0].kind

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """(s, v, a) at times ``t`` (s), s measured along the whole chain."""
        tv = np.asarray(t, dtype=np.float64)
        t_starts = np.concatenate([[0.0], np.cumsum([p.duration for p in self.pieces])[:-1]])
        s_starts = np.concatenate([[0.0], np.cumsum([p.length for p in self.pieces])[:-1]])
        k = np.clip(np.searchsorted(t_starts, tv, side="right") - 1, 0, len(self.pieces) - 1)
        s = np.empty_like(tv)
        v = np.empty_like(tv)
        a = np.empty_like(tv)
        for i, piece in enumerate(self.pieces):
            mask = k == i
            if mask.any():
                si, vi, ai = piece.evaluate(tv[mask] - t_starts[i])
                s[mask], v[mask], a[mask] = si + s_starts[i], vi, ai
        return s, v, a


def chain(lengths: ArrayLike, kind: str, v_max: float, a_max: float,
          j_max: float | None = None) -> ChainedProfile:
    """One rest-to-rest profile per piece of the given lengths (mm), ``"trapezoid"`` or
    ``"s-curve"`` (which needs ``j_max``)."""
    pieces = []
    for length in np.asarray(lengths, dtype=np.float64):
        if kind == "trapezoid":
            pieces.append(trapezoid(float(length), v_max, a_max))
        elif kind == "s-curve":
            if j_max is None:
                raise InvalidInputError("an S-curve profile needs a jerk limit", name="j_max")
            pieces.append(s_curve(float(length), v_max, a_max, j_max))
        else:
            raise InvalidInputError(f"profile must be 'trapezoid' or 's-curve', got {kind!r}",
                                    name="kind")
    return ChainedProfile(tuple(pieces))
