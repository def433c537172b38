"""Shewhart's individuals and moving-range (I-MR) chart, and the run rules read on it.

The chart, as Minitab draws it by default (Montgomery, *Introduction to Statistical Quality
Control*, 6.4): the centre line is the mean of the individuals x_1..x_n, sigma = MR-bar / d2
with the moving ranges MR_i = |x_i - x_(i-1)| and d2 = 1.128 (two observations per range);
the individuals' limits centre +/- 3 sigma, the moving ranges' centre MR-bar, upper limit
D4 MR-bar (D4 = 3.267) and lower limit 0 (D3 = 0); a moving range beyond its limit is flagged
too (the MR chart's rule 1).

The run rules are the Western Electric rules 1-4 (the *Statistical Quality Control Handbook*,
1956), Nelson's tests 1, 5, 6 and 2 and Minitab's tests 1, 5, 6 and 2, with zones of sigma
about the centre line:

1. one point beyond 3 sigma;
2. two of three points in a row beyond 2 sigma, on one side;
3. four of five points in a row beyond 1 sigma, on one side;
4. eight points in a row on one side of the centre line.

A pattern is flagged at the point that completes it, and only if that point is itself one of
the pattern's (beyond the rule's zone, on its side): so every flagged point is one a person
can see off. A point on the centre line is on neither side.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import InvalidInputError

__all__ = ["D2", "D4", "RULES", "IndividualsChart", "RuleBreak", "individuals_chart",
           "run_rules"]

#: d2 and D4 of a moving range of two observations (ASTM E2587, Montgomery Appendix VI).
D2 = 1.128
D4 = 3.267

#: Each rule's number and what it says.
RULES = {1: "one point beyond 3 sigma",
         2: "2 of 3 points in a row beyond 2 sigma, on one side",
         3: "4 of 5 points in a row beyond 1 sigma, on one side",
         4: "8 points in a row on one side of the centre line"}
#: Per rule: the window of points in a row, how many of them must lie beyond, and the zone
#: (sigmas from the centre line) they must lie beyond.
_WINDOWS = {1: (1, 1, 3.0), 2: (3, 2, 2.0), 3: (5, 4, 1.0), 4: (8, 8, 0.0)}


@dataclasses.dataclass(frozen=True)
class RuleBreak:
    """A run rule broken: ``rule`` (1-4, :data:`RULES`) at the point ``index`` (0-based) that
    completes the pattern, on ``side`` (+1 above the centre line, -1 below); ``points``: the
    pattern's points beyond the rule's zone."""

    rule: int
    index: int
    side: int
    points: tuple[int, ...]

    @property
    def description(self) -> str:
        return RULES[self.rule] + (" (above)" if self.side > 0 else " (below)")

    def as_dict(self) -> dict[str, Any]:
        return {"rule": self.rule, "index": self.index, "side": self.side,
                "points": list(self.points), "description": self.description}


def run_rules(x: ArrayLike, centre: float, sigma: float) -> tuple[RuleBreak, ...]:
    """The run rules 1-4 broken by the individuals ``x``, ordered by point, then by rule.

    Parameters
    ----------
    x : array_like, shape (n,)
        The individuals in time order.
    centre, sigma : float
        The chart's centre line and sigma (the zones are multiples of it), sigma > 0.

    Raises
    ------
    InvalidInputError
        A value that is not finite, or sigma not positive.
    """
    v = np.asarray(x, dtype=np.float64).ravel()
    if not (np.isfinite(v).all() and np.isfinite(centre) and np.isfinite(sigma)):
        raise InvalidInputError("the individuals, centre and sigma must be finite", name="x")
    if sigma <= 0:
        raise InvalidInputError(f"sigma must be positive, got {sigma!r}", name="sigma")
    z = (v - centre) / sigma
    found = []
    for i in range(v.size):
        for rule, (window, need, zone) in _WINDOWS.items():
            if i + 1 < window:
                continue
            span = z[i + 1 - window:i + 1]
            for side in (1, -1):
                beyond = side * span > zone
                if beyond[-1] and int(beyond.sum()) >= need:
                    points = tuple(int(i + 1 - window + k) for k in np.flatnonzero(beyond))
                    found.append(RuleBreak(rule, i, side, points))
    return tuple(found)


@dataclasses.dataclass(frozen=True)
class IndividualsChart:
    """An I-MR chart (units of the individuals).

    Attributes
    ----------
    x : ndarray, shape (n,)
        The individuals.
    centre : float
        Their mean.
    moving_ranges : ndarray, shape (n - 1,)
        |x_i - x_(i-1)|.
    mr_bar : float
        The moving ranges' mean.
    sigma : float or None
        MR-bar / d2; None when every moving range is 0 (no limits can be drawn).
    breaks : tuple of RuleBreak
        The run rules broken (none without sigma).
    """

    x: NDArray[np.float64]
    centre: float
    moving_ranges: NDArray[np.float64]
    mr_bar: float
    sigma: float | None
    breaks: tuple[RuleBreak, ...]

    @property
    def upper(self) -> float | None:
        """The individuals' upper control limit, centre + 3 sigma."""
        return None if self.sigma is None else self.centre + 3.0 * self.sigma

    @property
    def lower(self) -> float | None:
        """The individuals' lower control limit, centre - 3 sigma."""
        return None if self.sigma is None else self.centre - 3.0 * self.sigma

    @property
    def mr_upper(self) -> float:
        """The moving ranges' upper control limit, D4 MR-bar."""
        return D4 * self.mr_bar

    @property
    def mr_beyond(self) -> list[int]:
        """The points (0-based, of ``x``) whose moving range from the point before lies
        beyond the moving ranges' upper limit (the MR chart's rule 1)."""
        if self.sigma is None:
            return []
        return [i + 1 for i in np.flatnonzero(self.moving_ranges > self.mr_upper).tolist()]

    @property
    def flagged(self) -> list[int]:
        """The points (0-based) at which a rule is broken on the I chart, each once, in
        order."""
        return sorted({b.index for b in self.breaks})

    def as_dict(self) -> dict[str, Any]:
        return {"centre": self.centre, "sigma": self.sigma, "upper": self.upper,
                "lower": self.lower, "mr_bar": self.mr_bar, "mr_upper": self.mr_upper,
                "moving_ranges": self.moving_ranges.tolist(), "d2": D2, "D4": D4,
                "rules": {str(k): v for k, v in RULES.items()},
                "breaks": [b.as_dict() for b in self.breaks], "mr_beyond": self.mr_beyond}


def individuals_chart(x: ArrayLike) -> IndividualsChart:
    """The I-MR chart of individuals in time order (two or more, finite), with its run rules.

    Raises
    ------
    InvalidInputError
        Fewer than two values, or one that is not finite.
    """
    v = np.asarray(x, dtype=np.float64).ravel()
    if v.size < 2:
        raise InvalidInputError(f"an I-MR chart needs two values or more, got {v.size}",
                                name="x")
    if not np.isfinite(v).all():
        raise InvalidInputError("the individuals must be finite", name="x")
    mr = np.abs(np.diff(v))
    mr_bar = float(mr.mean())
    centre = float(v.mean())
    sigma = mr_bar / D2 if mr_bar > 1e-12 * max(1.0, abs(centre)) else None
    breaks = run_rules(v, centre, sigma) if sigma is not None else ()
    return IndividualsChart(v, centre, mr, mr_bar, sigma, breaks)
