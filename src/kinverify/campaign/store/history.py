"""A device's campaigns over time, and whether it has drifted: an EWMA control chart of each
campaign's mean position error.

Per campaign (oldest first, by when it started): the observations measured, the mean and
largest position error |measured - nominal| (mm, the nominal predicted by the campaign's
device version from the commanded inputs), ISO 9283's AP and RP (the largest over the points,
when every point has two replicates or more), and, when the campaign's device version came
from a calibration, the parameters it estimated with their values.

The chart (Montgomery, *Introduction to Statistical Quality Control*, 9.2): z_i = lambda x_i +
(1 - lambda) z_{i-1}, z_0 = mu_0, with limits mu_0 +/- L sigma sqrt(lambda / (2 - lambda)
(1 - (1 - lambda)^(2 i))), lambda = 0.2 and L = 3 by default. mu_0 and sigma come from the
first ``baseline`` campaigns (their mean and sample standard deviation of the campaign means;
with fewer than three of them, sigma is the pooled within-campaign standard deviation of the
errors over sqrt(n), a lower bound that flags sooner). A device has drifted when z leaves its
limits: the first such campaign is named.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from sqlalchemy import Engine, select

from ...device_file import mechanism_from_text
from ...errors import StoreError
from ..prediction import predicted_campaign
from .ledger import campaign_info, measurement_set
from .schema import campaigns, device_versions

__all__ = ["CampaignSummary", "DeviceHistory", "device_history"]


@dataclasses.dataclass(frozen=True)
class CampaignSummary:
    """One campaign of a device's history (errors in mm)."""

    campaign: int
    started: str
    device_sha256: str
    observations: int
    planned: int
    mean_error: float | None
    max_error: float | None
    sd_error: float | None
    ap: float | None
    rp: float | None
    calibrated: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class DeviceHistory:
    """A device's campaigns and its EWMA chart of the mean error."""

    device: str
    campaigns: tuple[CampaignSummary, ...]
    lam: float
    width: float
    baseline: int
    centre: float | None
    sigma: float | None
    ewma: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @property
    def charted(self) -> list[CampaignSummary]:
        """The campaigns with a measurement (those the chart has a point for)."""
        return [c for c in self.campaigns if c.mean_error is not None]

    @property
    def drifted_at(self) -> CampaignSummary | None:
        """The first campaign whose EWMA lies beyond its limits (None: in control)."""
        for c, z, lo, hi in zip(self.charted, self.ewma, self.lower, self.upper, strict=True):
            if z > hi or z < lo:
                return c
        return None

    @property
    def conclusion(self) -> str:
        """In one sentence."""
        n = len(self.charted)
        if self.centre is not None and self.sigma is None:
            return (f"the {min(self.baseline, n)} baseline campaigns of {self.device} have no "
                    "spread: no control limits can be drawn")
        if self.sigma is None or self.centre is None:
            return (f"{n} measured campaign(s) of {self.device}: too few for a control chart "
                    "(two or more are needed)")
        d = self.drifted_at
        if d is None:
            return (f"{self.device} is in control over {n} campaigns: the EWMA of the mean error "
                    f"stays within {self.centre:.3f} +/- its limits (baseline: the first "
                    f"{min(self.baseline, n)})")
        side = "above" if d.mean_error is not None and d.mean_error > self.centre else "below"
        return (f"{self.device} has drifted: at campaign {d.campaign} ({d.started[:10]}) the "
                f"EWMA of the mean error left its control limits ({side}; mean error "
                f"{d.mean_error:.3f} mm against a baseline of {self.centre:.3f} mm)")

    def as_dict(self) -> dict[str, Any]:
        return {"device": self.device, "campaigns": [c.as_dict() for c in self.campaigns],
                "ewma": {"lambda": self.lam, "L": self.width, "baseline": self.baseline,
                         "centre": self.centre, "sigma": self.sigma, "z": list(self.ewma),
                         "lower": list(self.lower), "upper": list(self.upper)},
                "drifted_at": None if self.drifted_at is None else self.drifted_at.campaign,
                "conclusion": self.conclusion}


def _summary(engine: Engine, cid: int) -> tuple[CampaignSummary, np.ndarray | None]:
    from ...verification.stats.iso9283 import iso9283

    info = campaign_info(engine, cid)
    mech = mechanism_from_text(info.device_text, f"campaign {cid}'s device")
    prov = mech.provenance
    calibrated = {}
    if isinstance(prov.get("estimated"), list):
        params = mech.parameters
        calibrated = {n: float(params[n].nominal) for n in prov["estimated"]
                      if isinstance(n, str) and n in params.names}
    if info.measured == 0:
        return CampaignSummary(cid, info.created_at, info.device_sha256, 0, info.planned, None,
                               None, None, None, None, calibrated), None
    m = predicted_campaign(measurement_set(engine, cid), mech).campaign
    e = np.linalg.norm(m.measured - m.nominal, axis=1)
    ap = rp = None
    counts = [len(m.indices(p)) for p in m.points]
    if min(counts) >= 2:
        stats = iso9283(m)
        ap = max(s.ap for s in stats.values())
        rp = max(s.rp for s in stats.values())
    sd = float(np.std(e, ddof=1)) if len(e) > 1 else None
    return CampaignSummary(cid, info.created_at, info.device_sha256, len(m), info.planned,
                           float(e.mean()), float(e.max()), sd, ap, rp, calibrated), e


def device_history(engine: Engine, device: str, *, lam: float = 0.2, width: float = 3.0,
                   baseline: int = 3) -> DeviceHistory:
    """The history of the device named ``device`` (every version of that name).

    Raises
    ------
    StoreError
        No campaign of a device of that name (the names the store knows are listed), or
        lambda, L or the baseline out of range.
    """
    if not (0 < lam <= 1) or not (width > 0 and math.isfinite(width)) or baseline < 2:
        raise StoreError(f"EWMA lambda in (0, 1], L > 0 and a baseline of >= 2 campaigns, got "
                         f"{lam}, {width}, {baseline}")
    with engine.connect() as conn:
        ids = conn.execute(
            select(campaigns.c.id)
            .join(device_versions, campaigns.c.device_version_id == device_versions.c.id)
            .where(device_versions.c.name == device)
            .order_by(campaigns.c.created_at, campaigns.c.id)).scalars().all()
        if not ids:
            names = conn.execute(select(device_versions.c.name).distinct()
                                 .order_by(device_versions.c.name)).scalars().all()
            raise StoreError(f"no campaign of a device named {device!r} in this store (devices: "
                             f"{'; '.join(names) or 'none yet'})")
    done = [_summary(engine, int(i)) for i in ids]
    rows = tuple(s for s, _ in done)
    measured = [(s, e) for s, e in done if e is not None]
    x = np.array([s.mean_error for s, _ in measured], dtype=np.float64)
    centre = sigma = None
    z: list[float] = []
    lo: list[float] = []
    hi: list[float] = []
    if len(x) >= 2:
        b = min(baseline, len(x))
        centre = float(x[:b].mean())
        if b >= 3:
            sigma = float(np.std(x[:b], ddof=1))
            if sigma <= 1e-9 * max(1.0, abs(centre)):   # identical baselines: no limits
                sigma = None
        else:
            pooled = np.concatenate([e - e.mean() for _, e in measured[:b]])
            n = np.mean([len(e) for _, e in measured[:b]])
            sigma = float(np.sqrt(np.sum(pooled**2) / max(len(pooled) - b, 1)) / math.sqrt(n))
        prev = centre
        for i, xi in enumerate(x if sigma is not None else [], start=1):
            assert sigma is not None   # the loop runs only with limits
            prev = lam * float(xi) + (1 - lam) * prev
            spread = lam / (2 - lam) * (1 - (1 - lam) ** (2 * i))
            half = width * sigma * math.sqrt(spread)
            z.append(prev)
            lo.append(centre - half)
            hi.append(centre + half)
    return DeviceHistory(device, rows, lam, width, baseline, centre, sigma, tuple(z), tuple(lo),
                         tuple(hi))
