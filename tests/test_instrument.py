"""The gauge study in the conclusions (issue 13, item 2) and the predicted-error map over the
measured region only (item 5)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinverify.campaign.files import load_gauge_study, load_measurements
from kinverify.campaign.records import GaugeStudy, MeasurementSet
from kinverify.cli import main
from kinverify.examples import COORDINATES_FILE, GAUGE_FILE, example_path
from kinverify.report.figures import error_map_figure, measured_hull
from kinverify.verification.analysis import analyze
from kinverify.verification.instrument import assess_instrument
from kinverify.verification.stats.gauge import gauge_study


def test_the_paper_gauge_beside_the_paper_errors():
    g = gauge_study(load_gauge_study(example_path(GAUGE_FILE)))
    rng = np.random.default_rng(0)
    e = rng.uniform(0.2, 3.0, 200)
    a = assess_instrument(g, e, tolerance=2.5)
    # the paper's Table 2: P1_P2's 99 % interval for the bias reaches -1.1085 mm
    assert a.distance == "P1_P2" and a.bias_bound == pytest.approx(1.10854035, abs=1e-7)
    assert a.bias == pytest.approx(-0.8398, abs=1e-9) and a.significant
    dev = load_gauge_study(example_path(GAUGE_FILE)).deviations
    assert a.spread == pytest.approx(np.std(dev, axis=0, ddof=1).max(), rel=1e-12)
    assert a.near_tolerance == sum(abs(x - 2.5) <= a.bias_bound for x in e)
    assert a.share_of_mean_error == pytest.approx(a.bias_bound / e.mean())
    words = a.sentences()
    assert "reads short by up to 1.109 mm" in words[0]
    assert f"{a.near_tolerance} of 200 observations" in words[1]


def _gauge(bias: float, spread: float) -> GaugeStudy:
    rng = np.random.default_rng(1)
    actual = np.array([100.0, 50.0])
    dev = bias + spread * rng.standard_normal((8, 2))
    return GaugeStudy(("A", "B"), actual, actual + dev)


def test_a_good_instrument_leaves_the_errors_to_the_device():
    g = gauge_study(_gauge(0.0, 0.002))
    a = assess_instrument(g, np.full(10, 1.0), tolerance=5.0)
    assert not a.significant and a.bias_bound < 0.01
    assert "mostly the device's" in a.sentences()[0]
    assert "cannot change any judgement" in a.sentences()[1] and a.near_tolerance == 0
    assert assess_instrument(g, np.zeros(3)).share_of_mean_error is None
    assert len(assess_instrument(g, np.full(3, 1.0)).sentences()) == 1   # no tolerance


def test_the_report_and_the_terminal_conclude_on_the_instrument(tmp_path, capsys):
    assert main(["verify", "--out-dir", str(tmp_path / "r"), "--tolerance", "2.5"]) == 0
    out = capsys.readouterr().out
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    assert doc["instrument"]["near_tolerance"] == sum(
        abs(o["error"] - 2.5) <= doc["instrument"]["bias_bound"]
        for o in doc["analysis"]["observations"])
    assert "instrument: the instrument reads short by up to 1.109 mm" in out
    html = (tmp_path / "r" / "report.html").read_text()
    assert html.count("reads short by up to 1.109 mm") >= 3   # conclusions, gauge section, table


def _grid_campaign(errors: dict[tuple[float, float], float]) -> MeasurementSet:
    """Points in the x-z plane whose measured point lies errors[(x, z)] mm above in y."""
    pts, nom, meas = [], [], []
    for rep in range(3):
        for (x, z), e in errors.items():
            pts.append(f"{x:g},{z:g}")
            nom.append((x, 0.0, z))
            meas.append((x, e + 1e-3 * rep, z))
    return MeasurementSet.from_arrays(pts, ["corner"] * len(pts), np.array(nom),
                                      np.array(meas))


def test_the_measured_region_is_the_convex_hull_of_the_points():
    paper_measurements = load_measurements(example_path(COORDINATES_FILE))
    a = analyze(paper_measurements)
    hull = measured_hull(a)
    corners = {tuple(np.round(paper_measurements.nominal[paper_measurements.indices(p)[0]]
                              [[0, 2]], 6)) for p in ("6", "7", "8", "9")}
    assert hull is not None and {tuple(np.round(v, 6)) for v in hull} == corners  # 10 inside
    line = _grid_campaign({(0, 0): 1.0, (10, 10): 1.5, (20, 20): 2.0, (30, 30): 2.5})
    assert measured_hull(analyze(line)) is None          # on one line: no region


def test_the_map_is_never_negative_and_stays_inside_the_region():
    # errors 0 at three corners and 3 mm at the fourth: the plane fitted goes below 0
    m = _grid_campaign({(-20, -20): 0.0, (20, -20): 0.0, (-20, 20): 0.0, (20, 20): 3.0,
                        (0, 0): 0.5})
    a = analyze(m)
    assert a.regression is not None
    assert float(a.regression.predict(x=np.array(-20.0), z=np.array(-20.0))) < 0
    fig = error_map_figure(a)
    cs = fig.axes[0].collections[0]
    assert min(cs.levels) >= 0.0
    assert cs.get_clip_path() is not None             # clipped to the hull, smooth edges
    xlo, xhi = fig.axes[0].get_xlim()
    assert xlo >= -20.5 and xhi <= 20.5                # nothing drawn beyond the points


def test_a_collinear_campaign_gets_no_map(tmp_path):
    from kinverify.device_file import load_mechanism
    from kinverify.report import build_report

    m = _grid_campaign({(0, 0): 1.0, (10, 10): 1.5, (20, 20): 2.0, (30, 30): 2.5})
    rep = build_report(m, load_mechanism(None), tmp_path / "r", data_label="line",
                       gauge_label=None, device_label="default")
    assert "error_map" not in rep.document["figures"]
