"""A large campaign gets a report a person can open (issue 13, item 11): per-point tables,
figures that draw evenly spaced subsets (and rasterise dense marks), results.json without
per-observation arrays beyond OBSERVATIONS_LISTED, every observation in observations.csv on
request. The 10^6-observation budget is bench/bench_report.py's (not a timed test)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from kinverify.campaign.records import MeasurementSet
from kinverify.device_file import load_mechanism
from kinverify.report import build_report
from kinverify.verification.analysis import OBSERVATIONS_LISTED

CORNERS = np.array([[24.987, 0, 25.354], [22.617, 0, -45.517], [-36.368, 0, -46.908],
                    [-33.941, 0, 25.797], [-2.927, 0, -9.005]])


@pytest.fixture(scope="module")
def large(tmp_path_factory):
    rng = np.random.default_rng(11)
    reps = OBSERVATIONS_LISTED // 5 + 400          # 12,000 observations: past the limit
    idx = np.tile(np.arange(5), reps)
    nominal = CORNERS[idx]
    measured = nominal + np.array([0.2, 0.5, 0.6]) + 0.15 * rng.standard_normal(nominal.shape)
    m = MeasurementSet.from_arrays([str(6 + k) for k in idx],
                                   ["center" if k == 4 else "corner" for k in idx], nominal,
                                   measured, replicate=np.repeat(np.arange(1, reps + 1), 5))
    out = tmp_path_factory.mktemp("large") / "report"
    rep = build_report(m, load_mechanism(None), out, data_label="large", gauge_label=None,
                       device_label="default", observations_csv=True)
    return m, rep, out


def test_results_json_summarises_per_point(large):
    m, _, out = large
    doc = json.loads((out / "results.json").read_text())
    a = doc["analysis"]
    assert a["n"] == len(m) > OBSERVATIONS_LISTED
    assert a["observations_listed"] is False and a["observations"] == []
    e = np.linalg.norm(m.measured - m.nominal, axis=1)
    per = {q["point"]: q for q in a["per_point"]}
    assert sum(q["n"] for q in per.values()) == len(m)
    for p in m.points:
        k = m.indices(p)
        assert per[p]["mean_error"] == pytest.approx(e[k].mean(), rel=1e-12)
        assert per[p]["max_error"] == pytest.approx(e[k].max(), rel=1e-12)
    plot = a["anderson_darling"]["plot"]
    assert plot["sampled"] and len(plot["value"]) <= 2000
    assert plot["value"] == sorted(plot["value"])
    assert (out / "results.json").stat().st_size < 1_000_000


def test_the_page_and_figures_stay_small(large):
    _, _, out = large
    page = (out / "report.html").read_text()
    assert "A large campaign (12000 observations)" in page
    assert page.count("<tr>") < 200                       # no row per observation
    assert (out / "report.html").stat().st_size < 3_000_000
    for svg in (out / "figures").glob("*.svg"):
        assert svg.stat().st_size < 2_000_000, svg.name


def test_every_observation_is_in_observations_csv_on_request(large):
    m, _, out = large
    with (out / "observations.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(m)
    delta = np.array([[float(r[f"delta_{a}"]) for a in "xyz"] for r in rows])
    error = np.array([float(r["error"]) for r in rows])
    assert np.allclose(delta, m.measured - m.nominal, atol=1e-6)
    assert np.allclose(error, np.linalg.norm(delta, axis=1), atol=2e-6)
    assert [r["point"] for r in rows] == list(m.point)


def test_many_points_are_analysed_in_linear_time():
    """20,000 points x 5 replicates through analyze and its document (issue 14's check that no
    analysis scans every observation once per point: quadratic, this took 15 minutes; linear,
    a couple of seconds). The per-point summary is checked against a direct recount."""
    from kinverify.verification.analysis import analyze

    rng = np.random.default_rng(3)
    points, reps = 20_000, 5
    nominal = rng.uniform(-40, 40, (points, 3))
    nominal[:, 1] = 0.0
    idx = np.repeat(np.arange(points), reps)
    measured = nominal[idx] + 0.1 + 0.05 * rng.standard_normal((points * reps, 3))
    m = MeasurementSet.from_arrays([f"p{k}" for k in idx], ["other"] * len(idx), nominal[idx],
                                   measured, replicate=np.tile(np.arange(1, reps + 1), points))
    a = analyze(m)
    doc = a.as_dict()
    assert a.iso is not None and len(a.iso) == points
    per = doc["per_point"]
    assert len(per) == points and all(q["n"] == reps for q in per)
    e = np.linalg.norm(measured - nominal[idx], axis=1).reshape(points, reps)
    k = 12_345
    assert per[k]["point"] == f"p{k}"
    assert per[k]["max_error"] == pytest.approx(e[k].max(), rel=1e-12)
