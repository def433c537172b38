"""A device's history as a Minitab user reads it (issue 22, item 13): the I-MR chart's limits
by hand, each run rule triggered by a series made for it and not by its near miss, the page
with the campaigns' dates and the tolerance, and EWMA limits that no longer collapse onto the
centre line when the baseline campaigns happen to agree."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import itertools
import json
import re

import numpy as np
import pytest

import kinverify as kv
from clitools import run, run_json
from kinverify.campaign.design import design_campaign
from kinverify.campaign.store import MeasuringSession, campaign_info, connect, ledger, new_campaign
from kinverify.device_file import device_source_text
from kinverify.errors import InvalidInputError
from kinverify.verification.history import device_history
from kinverify.verification.stats.control import individuals_chart, run_rules

NAME = kv.load_mechanism(None).name


def test_imr_limits_by_hand():
    """x = 0.30, 0.32, 0.29, 0.35, 0.31 mm: moving ranges 0.02, 0.03, 0.06, 0.04, MR-bar
    0.0375, sigma 0.0375 / 1.128 = 0.033245, centre 0.314, limits 0.314 -/+ 0.099734,
    the moving ranges' upper limit 3.267 x 0.0375 = 0.122513."""
    c = individuals_chart([0.30, 0.32, 0.29, 0.35, 0.31])
    assert c.moving_ranges == pytest.approx([0.02, 0.03, 0.06, 0.04])
    assert c.mr_bar == pytest.approx(0.0375)
    assert c.sigma == pytest.approx(0.0332447, abs=1e-7)
    assert c.centre == pytest.approx(0.314)
    assert (c.lower, c.upper) == pytest.approx((0.2142660, 0.4137340), abs=1e-7)
    assert c.mr_upper == pytest.approx(0.1225125)
    assert c.breaks == () and c.mr_beyond == []
    flat = individuals_chart([0.3, 0.3, 0.3])        # no spread: no limits, no rule
    assert flat.sigma is None and flat.upper is None and flat.breaks == ()
    with pytest.raises(InvalidInputError, match="two values or more"):
        individuals_chart([0.3])


@pytest.mark.parametrize(("rule", "series", "near_miss", "at", "points"), [
    (1, [0.0, 0.5, 3.1], [0.0, 0.5, 2.99], 2, (2,)),
    (2, [0.5, 2.1, -0.3, 2.2], [2.1, 0.5, -0.3, 2.2], 3, (1, 3)),
    (3, [1.2, 1.5, 0.2, 1.1, 1.3], [1.2, 1.5, 0.2, 0.9, 1.3], 4, (0, 1, 3, 4)),
    (4, [0.5] * 8, [0.5] * 7 + [-0.1], 7, tuple(range(8))),
])
def test_each_run_rule_and_its_near_miss(rule, series, near_miss, at, points):
    """Centre 0, sigma 1: each series breaks its rule once, at the point that completes it,
    above; its near miss (2.99 sigma; 2 beyond 2 sigma but 3 apart; 3 of 5 beyond 1 sigma; 7
    in a row) breaks none. Mirrored, the same rule is broken below."""
    (b,) = [b for b in run_rules(series, 0.0, 1.0) if b.rule == rule]
    assert (b.index, b.side, b.points) == (at, 1, points)
    assert all(r.rule == rule for r in run_rules(series, 0.0, 1.0))    # no other rule
    assert run_rules(near_miss, 0.0, 1.0) == ()
    (m,) = [b for b in run_rules(-np.asarray(series), 0.0, 1.0) if b.rule == rule]
    assert (m.index, m.side) == (at, -1) and "(below)" in m.description


def test_run_rules_count_sides_and_the_centre_line():
    """Two beyond 2 sigma on opposite sides is no rule 2; a point on the centre line is on
    neither side (it breaks a run of eight); a point far beyond breaks rule 1 only where it
    is."""
    assert run_rules([0.5, 2.1, -2.2], 0.0, 1.0) == ()
    assert run_rules([0.5] * 4 + [0.0] + [0.5] * 3, 0.0, 1.0) == ()
    hits = run_rules([0.1, -0.2, 5.0, 0.3], 0.0, 1.0)
    assert [(b.rule, b.index) for b in hits] == [(1, 2)]
    with pytest.raises(InvalidInputError, match="sigma must be positive"):
        run_rules([1.0], 0.0, 0.0)


@pytest.fixture
def clock(monkeypatch):
    """The store's clock, one day per campaign from 2026-03-02: ``clock.day`` is advanced by
    the test; every time stamp within a day is a second later than the one before."""
    class Clock:
        day = 0
        tick = itertools.count()

        def now(self) -> str:
            t = (_dt.datetime(2026, 3, 2, 8, tzinfo=_dt.UTC) + _dt.timedelta(days=self.day)
                 + _dt.timedelta(seconds=next(self.tick)))
            return t.isoformat(timespec="microseconds")

    c = Clock()
    monkeypatch.setattr(ledger, "utc_now", c.now)
    return c


def _campaign(db, seed: int, offset: float, noise: np.ndarray) -> int:
    """A factorial campaign of the default device, each reading its nominal point + ``offset``
    mm in x + the next row of ``noise`` (mm)."""
    mech = kv.load_mechanism(None)
    plan = dataclasses.replace(design_campaign(mech, replicates=2, center=2,
                                               rng=np.random.default_rng(seed)), seed=seed)
    with connect(db, create=True) as engine:
        cid = new_campaign(engine, plan, device_name=mech.name, device_kind=mech.kind,
                           device_text=device_source_text(None), plan_source="test")
        s = MeasuringSession(engine, cid)
        k = 0
        while s.current is not None:
            reading = np.add(s.current.nominal, [offset, 0.0, 0.0]) + noise[k]
            assert s.offer(" ".join(map(repr, reading.tolist()))).kind == "committed"
            k += 1
    return cid


def test_ewma_limits_no_longer_collapse(tmp_path, clock):
    """Three baseline campaigns measured with the same noise (a device that repeats itself to
    the micrometre) agree to 1e-5 mm: their standard deviation, alone, put the limits within
    1e-5 mm of the centre line and called the fourth campaign, no different but for fresh
    noise, a drift. The limits now stand at the campaigns' own measurement noise."""
    db = tmp_path / "h.db"
    rng = np.random.default_rng(4)
    same = rng.normal(0.0, 0.02, (10, 3))
    for day, seed in enumerate((1, 2, 3)):
        clock.day = day
        _campaign(db, seed, 0.3, same)
    clock.day = 3
    _campaign(db, 4, 0.3, rng.normal(0.0, 0.02, (10, 3)))
    with connect(db) as engine:
        h = device_history(engine, NAME)
    x = np.array([c.mean_error for c in h.campaigns])
    spread = float(np.std(x[:3], ddof=1))
    assert spread < 1e-4                               # the baseline agrees: no spread
    assert abs(x[3] - x[:3].mean()) > 10 * spread      # the fourth: fresh noise, far off it
    assert h.noise is not None and h.sigma == pytest.approx(h.noise) and h.noise > 50 * spread
    assert "own measurement noise" in h.sigma_from and h.drifted_at is None
    # the noise is the replicates' pooled scatter of the errors over sqrt(n)
    reps = [c.repeatability for c in h.campaigns[:3]]
    assert h.noise == pytest.approx(np.sqrt(np.mean(np.square(reps)) / 10))
    assert all(c.repeatability_df == 5 for c in h.campaigns)
    half = h.upper[-1] - h.centre
    assert half == pytest.approx(3 * h.noise * np.sqrt(0.2 / 1.8 * (1 - 0.8 ** 8)))


def test_the_history_page(tmp_path, clock, capsys):
    """Five campaigns a day apart, the fifth 0.3 mm worse: the page names each by its date,
    draws the tolerance given, lists the campaigns that break a run rule (the fifth: beyond
    3 sigma), and says where the EWMA drifted; the terminal and --json agree."""
    db = tmp_path / "h.db"
    rng = np.random.default_rng(7)
    for day, (seed, offset) in enumerate([(1, 0.3), (2, 0.3), (3, 0.31), (4, 0.29),
                                          (5, 0.6)]):
        clock.day = day
        _campaign(db, seed, offset, rng.normal(0.0, 0.02, (10, 3)))
    out = tmp_path / "page"
    code, text, err = run(capsys, "history", "--db", db, "--device-name", NAME, "--out-dir",
                          out, "--tolerance", "0.5")
    assert code == 0, err
    assert "wrote" in text and "history.html" in text and "run rules broken at 1" in text
    page = (out / "history.html").read_text()
    assert '<span class="nb">2026-03-02</span>' in page         # a date kept on one line
    page = re.sub(r'<span class="nb">([^<]*)</span>', r"\1", page)
    dates = [f"2026-03-0{d}" for d in range(2, 7)]
    table = page.split("Each campaign, oldest first")[1]
    rows = re.findall(r"<tr><td>(\d+)</td><td>([\d-]+)</td>", table)
    assert rows == [(str(k), d) for k, d in enumerate(dates, 1)]   # each by its date
    assert f"{dates[0]} to {dates[-1]}" in page
    assert "Tolerance 0.5 mm (--tolerance)" in page
    assert "the largest error exceeds it in 1 campaign (5)" in page
    flagged = page.split("The campaigns that break a run rule")[1].split("</table>")[0]
    assert re.findall(r"<tr><td>(\d+)</td><td>([\d-]+)</td>", flagged) == [("5", dates[-1])]
    assert "rule 1: one point beyond 3 sigma (above)" in flagged
    assert "has drifted: at campaign 5" in page
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:|#)""", page)   # self-contained
    assert page.count("<img alt=") == 2
    for name in ("imr", "ewma"):
        assert (out / f"history_{name}.png").read_bytes()[:4] == b"\x89PNG"
    doc = run_json(capsys, "history", "--db", db, "--device-name", NAME, "--out-dir", out,
                   "--tolerance", "0.5")
    assert [c["date"] for c in doc["campaigns"]] == dates
    assert doc["imr"]["flagged"] == [5] and doc["tolerance"] == 0.5
    x = np.array([c["mean_error"] for c in doc["campaigns"]])
    assert doc["imr"]["centre"] == pytest.approx(x.mean())
    assert doc["imr"]["sigma"] == pytest.approx(np.abs(np.diff(x)).mean() / 1.128)
    assert doc["page"] == str(out / "history.html")


def test_the_history_figures_name_the_dates(tmp_path, clock):
    """The I-MR figure's axis names each campaign by its date and id; the I chart draws the
    tolerance and the limits, the MR chart D4 MR-bar."""
    from kinverify.report.figures.history import imr_figure

    db = tmp_path / "h.db"
    rng = np.random.default_rng(3)
    for day in range(3):
        clock.day = day
        _campaign(db, day + 1, 0.3, rng.normal(0.0, 0.02, (10, 3)))
    with connect(db) as engine:
        h = device_history(engine, NAME, tolerance=0.45)
        assert campaign_info(engine, 1).created_at.startswith("2026-03-02")
    ax_i, ax_m = imr_figure(h).axes
    labels = [t.get_text() for t in ax_m.get_xticklabels()]
    assert labels == [f"2026-03-0{2 + d}\n#{d + 1}" for d in range(3)]
    levels = {round(float(ln.get_ydata()[0]), 6) for ln in ax_i.lines
              if len(ln.get_ydata()) == 2 and ln.get_ydata()[0] == ln.get_ydata()[1]}
    assert {0.45, round(h.imr.upper, 6), round(h.imr.lower, 6)} <= levels
    mr = {round(float(ln.get_ydata()[0]), 6) for ln in ax_m.lines if len(ln.get_ydata()) == 2}
    assert round(h.imr.mr_upper, 6) in mr
    assert json.loads(json.dumps(h.as_dict()))["imr"]["d2"] == 1.128
