"""The measuring instrument beside the device: what a gauge study's bias and spread mean for
the device error a campaign measured, and for the verdict against a tolerance.

A campaign's error is the device's and the instrument's together. The gauge study
(:mod:`.stats.gauge`) bounds the instrument's bias on known distances (its confidence interval)
and gives its repeatability; this module sets those beside the campaign's mean and largest
error and, with a tolerance, counts the observations whose judgement the bias alone could
change: those within the bias bound of the tolerance, on either side. Its sentences are worded
from these numbers only.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .stats.gauge import GaugeResult

__all__ = ["InstrumentAssessment", "assess_instrument"]


@dataclasses.dataclass(frozen=True)
class InstrumentAssessment:
    """A gauge study set beside a campaign's errors (all mm).

    Attributes
    ----------
    distance : str
        The gauge distance with the largest possible bias.
    bias : float
        Its mean measured - actual distance (signed).
    bias_bound : float
        The largest magnitude of any distance's bias interval: how far the instrument may be
        off, at the study's confidence.
    significant : bool
        Whether any distance's bias is significant.
    spread : float
        The largest standard deviation of the repeated distances.
    mean_error, largest_error : float
        The campaign's mean and largest position error.
    tolerance : float or None
    near_tolerance : int or None
        Observations whose error lies within ``bias_bound`` of the tolerance (None without one).
    observations : int
    confidence : float
    """

    distance: str
    bias: float
    bias_bound: float
    significant: bool
    spread: float
    mean_error: float
    largest_error: float
    tolerance: float | None
    near_tolerance: int | None
    observations: int
    confidence: float

    @property
    def share_of_mean_error(self) -> float | None:
        """bias_bound / mean_error (None for a campaign without error)."""
        return self.bias_bound / self.mean_error if self.mean_error > 0 else None

    def sentences(self) -> list[str]:
        """The conclusions, worded from the numbers above."""
        c = f"{self.confidence:.0%}"
        way = "short" if self.bias < 0 else "long"
        if self.significant:
            head = (f"the instrument reads {way} by up to {self.bias_bound:.3f} mm ({c} bound; "
                    f"mean bias {self.bias:+.3f} mm on {self.distance})")
        else:
            head = (f"the instrument shows no significant bias at {c}, but may be off by up to "
                    f"{self.bias_bound:.3f} mm ({c} bound, on {self.distance})")
        head += f", with a repeatability (standard deviation) of {self.spread:.3f} mm"
        share = self.share_of_mean_error
        if share is None:
            head += "; the campaign measured no error to compare"
        elif share >= 0.5:
            head += (f": that is {share:.0%} of the device's mean error ({self.mean_error:.3f} "
                     "mm), so the errors measured are in good part the instrument's: calibrate "
                     "it before blaming the device")
        else:
            head += (f", {share:.0%} of the device's mean error ({self.mean_error:.3f} mm): the "
                     "errors measured are mostly the device's")
        out = [head]
        if self.tolerance is not None and self.near_tolerance is not None:
            if self.near_tolerance > 0:
                out.append(
                    f"for the verdict: {self.near_tolerance} of {self.observations} "
                    f"observations lie within {self.bias_bound:.3f} mm of the tolerance "
                    f"({self.tolerance:g} mm), where the instrument's bias alone could change "
                    "their judgement (the verdict's U holds the instrument's repeatability and, "
                    "as an uncorrected scale error, its bias)")
            else:
                out.append(
                    f"for the verdict: no observation lies within the bias bound "
                    f"{self.bias_bound:.3f} mm of the tolerance ({self.tolerance:g} mm): the "
                    "instrument's bias cannot change any judgement")
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"distance": self.distance, "bias": self.bias, "bias_bound": self.bias_bound,
                "significant": self.significant, "spread": self.spread,
                "confidence": self.confidence, "mean_error": self.mean_error,
                "largest_error": self.largest_error,
                "share_of_mean_error": self.share_of_mean_error, "tolerance": self.tolerance,
                "near_tolerance": self.near_tolerance, "observations": self.observations,
                "sentences": self.sentences()}


def assess_instrument(gauge: GaugeResult, errors: NDArray[np.float64],
                      tolerance: float | None = None) -> InstrumentAssessment:
    """Set a gauge study beside a campaign's position errors.

    Parameters
    ----------
    gauge : GaugeResult
        The instrument's gauge study.
    errors : (n,) array
        The campaign's position errors |measured - nominal|, mm (any frame: a length).
    tolerance : float, optional
        The largest position error allowed, mm.
    """
    e = np.asarray(errors, dtype=np.float64)
    bounds = [abs(d.worst_bias) for d in gauge.distances]
    worst = gauge.distances[int(np.argmax(bounds))]
    bound = float(max(bounds))
    near = (None if tolerance is None else
            int(np.count_nonzero(np.abs(e - tolerance) <= bound)))
    return InstrumentAssessment(
        distance=worst.name, bias=float(worst.stats.mean), bias_bound=bound,
        significant=any(d.significant for d in gauge.distances),
        spread=float(max(0.0 if d.stats.standard_deviation is None else
                         d.stats.standard_deviation for d in gauge.distances)),
        mean_error=float(e.mean()) if len(e) else 0.0,
        largest_error=float(e.max()) if len(e) else 0.0, tolerance=tolerance,
        near_tolerance=near, observations=len(e), confidence=gauge.confidence)
