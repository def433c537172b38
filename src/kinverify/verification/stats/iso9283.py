"""ISO 9283 pose accuracy AP and pose repeatability RP, per commanded point (positions only).

For a point commanded at c and reached n times at x_i (here: commanded = nominal):
barycentre x̄ = mean(x_i); AP = |x̄ - c| with components AP_x = x̄_x - c_x, ...;
l_i = |x_i - x̄|, RP = mean(l) + 3 S_l with S_l the sample standard deviation of l.
ISO 9283 prescribes 30 cycles; with fewer, RP is computed all the same and flagged.
The per-axis spread ``3 s_x`` is reported beside RP (ISO 9283 defines no per-axis RP).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from ...campaign.records import MeasurementSet

__all__ = ["ISO_CYCLES", "PoseStatistics", "iso9283", "spread"]

#: The number of cycles ISO 9283 prescribes for AP and RP.
ISO_CYCLES = 30


@dataclasses.dataclass(frozen=True)
class PoseStatistics:
    """AP, RP and their components at one point, mm."""

    point: str
    n: int
    ap: float
    ap_xyz: tuple[float, float, float]
    rp: float
    l_mean: float
    l_sd: float
    spread_xyz: tuple[float, float, float]
    barycentre: tuple[float, float, float]

    @property
    def iso_cycles(self) -> bool:
        """Whether the point has the 30 cycles ISO 9283 prescribes."""
        return self.n >= ISO_CYCLES

    def as_dict(self) -> dict:
        """AP, RP and components as a JSON-ready dict (mm)."""
        return {"ap": self.ap, "ap_x": self.ap_xyz[0], "ap_y": self.ap_xyz[1],
                "ap_z": self.ap_xyz[2], "rp": self.rp, "l_mean": self.l_mean, "s_l": self.l_sd,
                "spread_3s": list(self.spread_xyz), "barycentre": list(self.barycentre),
                "n": self.n, "iso_cycles": self.iso_cycles}


def spread(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], float,
                                                   NDArray[np.float64]]:
    """ISO 9283's repeatability terms of repeated positions, shape (n, 3), mm (n >= 2).

    Returns the barycentre, the distances l_i to it, their sample standard deviation S_l, and
    the per-axis spread 3 s_x, 3 s_y, 3 s_z; RP = mean(l) + 3 S_l.
    """
    bary = points.mean(axis=0)
    dist = np.linalg.norm(points - bary, axis=1)
    return bary, dist, float(np.std(dist, ddof=1)), 3.0 * points.std(axis=0, ddof=1)


def _triple(v: list[float]) -> tuple[float, float, float]:
    return v[0], v[1], v[2]


def iso9283(m: MeasurementSet) -> dict[str, PoseStatistics]:
    """AP and RP of every point of a campaign (each point's sums in one pass over all).

    Raises
    ------
    DatasetError
        A point with fewer than 2 replicates (RP needs a spread).
    """
    m.require_replicates(2, "ISO 9283 repeatability")
    g = m.grouping
    n = g.counts
    c = m.nominal[g.order[g.bounds[:-1]]]                # each point's first nominal
    bary = g.means(m.measured)
    deviation = m.measured - bary[g.code]
    dist = np.linalg.norm(deviation, axis=1)
    l_mean = g.means(dist)
    s_l = np.sqrt(g.sums((dist - l_mean[g.code]) ** 2) / (n - 1))
    axes = 3.0 * np.sqrt(g.sums(deviation ** 2) / (n - 1)[:, None])
    ap_xyz = bary - c
    ap = np.linalg.norm(ap_xyz, axis=1)
    rp = l_mean + 3.0 * s_l
    columns = zip(g.names, n.tolist(), ap.tolist(), ap_xyz.tolist(), rp.tolist(),
                  l_mean.tolist(), s_l.tolist(), axes.tolist(), bary.tolist(), strict=True)
    return {p: PoseStatistics(point=p, n=k, ap=a, ap_xyz=_triple(axyz), rp=r, l_mean=lm,
                              l_sd=sl, spread_xyz=_triple(ax), barycentre=_triple(b))
            for p, k, a, axyz, r, lm, sl, ax, b in columns}
