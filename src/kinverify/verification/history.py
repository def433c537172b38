"""A device's campaigns over time, and whether it has drifted: an individuals and
moving-range (I-MR) chart of each campaign's mean position error with the run rules, and an
EWMA chart of it.

Per campaign (oldest first, by when it started): when it was measured (its last measurement
that is not a correction, UTC), the observations measured, the mean and largest position error
|measured - nominal| (mm, the nominal predicted by the campaign's device version from the
commanded inputs), ISO 9283's AP and RP (the largest over the points, when every point has two
replicates or more), the replicates' scatter of the errors (their pooled within-point standard
deviation), and, when the campaign's device version came from a calibration, the parameters
it estimated with their values.

The I-MR chart (:mod:`kinverify.verification.stats.control`, as Minitab draws it): centre the
mean of every campaign's mean error, sigma = MR-bar / 1.128, limits +/- 3 sigma, the moving
ranges' upper limit 3.267 MR-bar, the Western Electric rules 1-4 and a moving range beyond its
limit flagged.

The EWMA chart (Montgomery, *Introduction to Statistical Quality Control*, 9.2): z_i = lambda
x_i + (1 - lambda) z_{i-1}, z_0 = mu_0, with limits mu_0 +/- L sigma sqrt(lambda / (2 -
lambda) (1 - (1 - lambda)^(2 i))), lambda = 0.2 and L = 3 by default. mu_0 is the mean of the
first ``baseline`` campaigns' means. sigma is the larger of their sample standard deviation
(with three baseline campaigns or more) and the campaigns' own measurement noise, the
replicates' pooled scatter of the errors over sqrt(n): a mean of n errors cannot vary less
from one campaign to the next than its own noise lets it. (The standard deviation of three
means has two degrees of freedom: one time in five it is below half the true one, and then the
limits collapsed onto the centre line, and the next ordinary campaign was a "drift".) Without
replicates, two baseline campaigns take the pooled within-campaign standard deviation of the
errors over sqrt(n). A device has drifted when z leaves its limits: the first such campaign is
named.

The tolerance drawn on the charts is the one given, else the newest campaign's device file's
``[acceptance] max_position_error_mm``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from sqlalchemy import Engine, select

from ..campaign.prediction import predicted_campaign
from ..campaign.store.ledger import campaign_info, current_observations, measurement_set
from ..campaign.store.schema import campaigns, device_versions
from ..errors import StoreError
from .acceptance import acceptance_for
from .stats.control import IndividualsChart, individuals_chart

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
    measured_to: str | None = None
    repeatability: float | None = None
    repeatability_df: int = 0

    @property
    def date(self) -> str:
        """The campaign's day (YYYY-MM-DD): of its last measurement, else of its start."""
        return (self.measured_to or self.started)[:10]

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self) | {"date": self.date}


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
    sigma_from: str = ""
    noise: float | None = None
    imr: IndividualsChart | None = None
    tolerance: float | None = None
    tolerance_from: str | None = None

    @property
    def charted(self) -> list[CampaignSummary]:
        """The campaigns with a measurement (those the chart has a point for)."""
        return [c for c in self.campaigns if c.mean_error is not None]

    @property
    def drifted_at(self) -> CampaignSummary | None:
        """The first campaign whose EWMA lies beyond its limits (None: in control, or no
        chart)."""
        if not self.ewma:
            return None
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

    @property
    def flagged(self) -> list[tuple[CampaignSummary, str]]:
        """Each campaign at which the I-MR chart's run rules are broken, with the rules'
        descriptions, in order."""
        if self.imr is None:
            return []
        rows = self.charted
        out: dict[int, list[str]] = {}
        for b in self.imr.breaks:
            out.setdefault(b.index, []).append(f"rule {b.rule}: {b.description}")
        for i in self.imr.mr_beyond:
            out.setdefault(i, []).append("moving range beyond its upper limit (MR chart)")
        return [(rows[i], "; ".join(d)) for i, d in sorted(out.items())]

    @property
    def imr_conclusion(self) -> str:
        """The I-MR chart in one sentence."""
        if self.imr is None:
            return "an I-MR chart needs two measured campaigns or more"
        if self.imr.sigma is None:
            return "every campaign's mean error is the same: no I-MR limits can be drawn"
        flagged = self.flagged
        if not flagged:
            return (f"no run rule is broken over {len(self.charted)} campaigns (Western "
                    "Electric rules 1-4 on the I chart, no moving range beyond its limit)")
        names = ", ".join(f"{c.campaign} ({c.date})" for c, _ in flagged)
        return (f"run rules broken at {len(flagged)} campaign(s): {names} (Western Electric "
                "rules 1-4 on the I chart, a moving range beyond its limit)")

    def as_dict(self) -> dict[str, Any]:
        return {"device": self.device, "campaigns": [c.as_dict() for c in self.campaigns],
                "ewma": {"lambda": self.lam, "L": self.width, "baseline": self.baseline,
                         "centre": self.centre, "sigma": self.sigma,
                         "sigma_from": self.sigma_from, "noise": self.noise,
                         "z": list(self.ewma), "lower": list(self.lower),
                         "upper": list(self.upper)},
                "imr": None if self.imr is None else self.imr.as_dict() | {
                    "campaigns": [c.campaign for c in self.charted],
                    "flagged": [c.campaign for c, _ in self.flagged]},
                "tolerance": self.tolerance, "tolerance_from": self.tolerance_from,
                "drifted_at": None if self.drifted_at is None else self.drifted_at.campaign,
                "conclusion": self.conclusion, "imr_conclusion": self.imr_conclusion}


@dataclasses.dataclass(frozen=True)
class _Measured:
    """What one campaign gives the charts beyond its summary."""

    summary: CampaignSummary
    errors: np.ndarray | None
    tolerance: float | None


def _repeatability(points: tuple[str, ...], e: np.ndarray) -> tuple[float | None, int]:
    """The pooled within-point standard deviation of the errors and its degrees of freedom
    (None, 0 without replicates)."""
    ss = 0.0
    df = 0
    for p in dict.fromkeys(points):
        k = np.array([i for i, q in enumerate(points) if q == p])
        if k.size > 1:
            ss += float(np.sum((e[k] - e[k].mean()) ** 2))
            df += k.size - 1
    return (math.sqrt(ss / df), df) if df else (None, 0)


def _summary(engine: Engine, cid: int) -> _Measured:
    from .stats.iso9283 import iso9283

    info = campaign_info(engine, cid)
    read = info.device_document()
    mech = read.mechanism
    calibrated = dict(read.calibration.estimates) if read.calibration is not None else {}
    declared = acceptance_for(read.acceptance, None, f"campaign {cid}'s device [acceptance]")
    tolerance = declared.max_position_error if declared is not None else None
    if info.measured == 0:
        return _Measured(CampaignSummary(cid, info.created_at, info.device_sha256, 0,
                                         info.planned, None, None, None, None, None,
                                         calibrated), None, tolerance)
    m = predicted_campaign(measurement_set(engine, cid), mech).campaign
    e = np.linalg.norm(m.measured - m.nominal, axis=1)
    ap = rp = None
    counts = [len(m.indices(p)) for p in m.points]
    if min(counts) >= 2:
        stats = iso9283(m)
        ap = max(s.ap for s in stats.values())
        rp = max(s.rp for s in stats.values())
    sd = float(np.std(e, ddof=1)) if len(e) > 1 else None
    seen = current_observations(engine, cid).values()
    times = [o.measured_at for o in seen if o.reason is None] or [o.measured_at for o in seen]
    rep, rep_df = _repeatability(m.point, e)
    return _Measured(CampaignSummary(cid, info.created_at, info.device_sha256, len(m),
                                     info.planned, float(e.mean()), float(e.max()), sd, ap, rp,
                                     calibrated, max(times), rep, rep_df), e, tolerance)


def _sigma(x: np.ndarray, measured: list[_Measured], b: int, centre: float
           ) -> tuple[float | None, float | None, str]:
    """The EWMA's sigma from the first ``b`` campaigns, the measurement noise of a campaign's
    mean (None without replicates), and where sigma comes from."""
    base = [r.summary for r in measured[:b]]
    df = sum(c.repeatability_df for c in base)
    noise = None
    if df:
        pooled = sum(c.repeatability_df * (c.repeatability or 0.0) ** 2 for c in base) / df
        n = float(np.mean([c.observations for c in base if c.repeatability_df]))
        noise = math.sqrt(pooled / n)
    tiny = 1e-9 * max(1.0, abs(centre))
    spread = float(np.std(x[:b], ddof=1)) if b >= 3 else None
    if spread is not None and noise is not None and noise > spread:
        return noise, noise, (
            f"the campaigns' own measurement noise (the replicates' scatter of the errors "
            f"over sqrt(n), {noise:.4f} mm), larger than the {b} baseline campaigns' spread "
            f"({spread:.4f} mm, {b - 1} degrees of freedom)")
    if spread is not None and spread > tiny:
        return spread, noise, (f"the standard deviation of the first {b} campaigns' mean "
                               "errors")
    if noise is not None and noise > tiny:
        return noise, noise, ("the campaigns' own measurement noise (the replicates' scatter "
                              "of the errors over sqrt(n))")
    if spread is not None:          # identical baselines and no replicates: no limits
        return None, noise, ""
    errors = [r.errors for r in measured[:b] if r.errors is not None]
    within = np.concatenate([e - e.mean() for e in errors])
    n = float(np.mean([len(e) for e in errors]))
    sigma = float(np.sqrt(np.sum(within**2) / max(len(within) - b, 1)) / math.sqrt(n))
    if sigma <= tiny:
        return None, noise, ""
    return sigma, noise, ("the pooled within-campaign standard deviation of the errors over "
                          "sqrt(n) (two baseline campaigns, no replicates)")


def device_history(engine: Engine, device: str, *, lam: float = 0.2, width: float = 3.0,
                   baseline: int = 3, tolerance: float | None = None,
                   tolerance_from: str = "given") -> DeviceHistory:
    """The history of the device named ``device`` (every version of that name).

    Parameters
    ----------
    engine : Engine
        The store.
    device : str
        The device's name.
    lam, width, baseline
        The EWMA's lambda, its limits' width L (in sigmas) and the campaigns that set its
        centre and sigma (the first ones).
    tolerance : float, optional
        The tolerance on the position error to draw, mm (default: the newest campaign's
        device file's ``[acceptance] max_position_error_mm``, if any).
    tolerance_from : str
        Where a given tolerance comes from (said with it).

    Raises
    ------
    StoreError
        No campaign of a device of that name (the names the store knows are listed), or
        lambda, L, the baseline or the tolerance out of range.
    """
    if not (0 < lam <= 1) or not (width > 0 and math.isfinite(width)) or baseline < 2:
        raise StoreError(f"EWMA lambda in (0, 1], L > 0 and a baseline of >= 2 campaigns, got "
                         f"{lam}, {width}, {baseline}")
    if tolerance is not None and not (tolerance > 0 and math.isfinite(tolerance)):
        raise StoreError(f"the tolerance must be a positive number of mm, got {tolerance}")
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
    rows = tuple(r.summary for r in done)
    if tolerance is None and done[-1].tolerance is not None:
        tolerance = done[-1].tolerance
        tolerance_from = (f"the device file's [acceptance] (version "
                          f"{rows[-1].device_sha256[:8]})")
    measured = [r for r in done if r.errors is not None]
    x = np.array([r.summary.mean_error for r in measured], dtype=np.float64)
    centre = sigma = noise = None
    sigma_from = ""
    z: list[float] = []
    lo: list[float] = []
    hi: list[float] = []
    if len(x) >= 2:
        b = min(baseline, len(x))
        centre = float(x[:b].mean())
        sigma, noise, sigma_from = _sigma(x, measured, b, centre)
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
                         tuple(hi), sigma_from, noise,
                         individuals_chart(x) if len(x) >= 2 else None,
                         tolerance, tolerance_from if tolerance is not None else None)
