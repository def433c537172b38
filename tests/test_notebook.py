"""A notebook's view of the results (issue 22, item 8): the jobs at the top of the library
take paths or objects alike; every result has a short repr, an HTML table that is
well-formed and escaped and holds the result's numbers, and a frame whose columns are the
result's own arrays."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import kinverify as kv
from kinverify._display import HTML_ROWS, Table, cell_text
from kinverify.campaign.records import MeasurementSet
from kinverify.errors import InvalidInputError
from kinverify.formatting import typeset

FIVE_BAR = "examples/five_bar.toml"
FIVE_BAR_CAMPAIGN = "examples/five_bar_campaign.csv"


def parsed(html: str) -> ET.Element:
    """The HTML as XML: it must be well-formed (every cell escaped)."""
    return ET.fromstring(html)


def main_table(html: str) -> tuple[list[str], list[list[str]], ET.Element]:
    """The header and the rows' cell texts of the main table."""
    root = parsed(html)
    table = root.find("table[@class='kinverify-table']")
    assert table is not None
    header = [th.text or "" for th in table.iter("th") if th.get("scope") == "col"]
    rows = [[c.text or "" for c in tr] for tr in table.find("tbody")]
    return header, rows, root


def summary(html: str) -> dict[str, str]:
    table = parsed(html).find("table[@class='kinverify-summary']")
    assert table is not None
    return {tr[0].text or "": tr[1].text or "" for tr in table.find("tbody")}


def assert_html_is_the_frame(result) -> None:
    """The HTML's main table is the frame's first rows, each cell as the helper writes it."""
    frame = result.to_frame()
    header, rows, root = main_table(result._repr_html_())
    flat = frame.reset_index() if frame.index.name is not None else frame
    assert header == list(flat.columns)
    assert len(rows) == min(len(flat), HTML_ROWS)
    for i, row in enumerate(rows):
        assert row == [typeset(cell_text(v)) for v in flat.iloc[i].tolist()], i
    more = [p.text for p in root.iter("p") if p.text and "more rows" in p.text]
    assert bool(more) == (len(flat) > HTML_ROWS)
    if more:
        assert more[0].startswith(f"… {len(flat) - HTML_ROWS:,} more rows")


def assert_short(text: str, kind: str) -> None:
    lines = text.splitlines()
    assert text.startswith(f"<{kind}: ") and text.endswith(">")
    assert 1 <= len(lines) <= 5 and all(len(line) < 220 for line in lines), text
    assert "array(" not in text and "dtype" not in text


@pytest.fixture(scope="module")
def analysis():
    return kv.analyze()


# ------------------------------------------------------------------ the helper
def test_the_table_escapes_every_cell_and_counts_the_rows_it_leaves_out():
    nasty = "<script>alert('&')</script>"
    t = Table(f"title {nasty}", {"name": [nasty] * 25, "value": np.arange(25) / 3},
              [(nasty, nasty)], notes=[nasty])
    html = t.html()
    assert "<script>" not in html
    root = parsed(html)
    assert root.find("table/caption").text == f"title {nasty}"
    assert summary(html) == {nasty: nasty}
    header, rows, _ = main_table(html)
    assert header == ["name", "value"] and len(rows) == HTML_ROWS
    assert rows[4] == [nasty, f"{4 / 3:.6g}"]
    texts = [p.text for p in root.iter("p")]
    assert texts == ["… 5 more rows: to_frame() has every row", nasty]
    frame = t.frame()
    assert len(frame) == 25 and np.array_equal(frame["value"], np.arange(25) / 3)


def test_a_cell_is_written_as_the_helper_says():
    assert [cell_text(v) for v in (None, np.nan, True, np.bool_(False), 3, np.int64(4),
                                   1 / 3, np.float64(2e-9), "x")] == [
        "-", "-", "yes", "no", "3", "4", "0.333333", "2e-09", "x"]


def test_columns_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match="differ in length"):
        Table("t", {"a": [1, 2], "b": [1]}).html()


# ------------------------------------------------------------------ the analysis
def test_the_analysis_frame_is_its_arrays(analysis):
    a, m = analysis, analysis.measurements
    f = a.to_frame()
    assert len(f) == len(m) == 25
    assert list(f["point"]) == list(m.point) and np.array_equal(f["replicate"], m.replicate)
    assert np.array_equal(f["error"], a.error)
    for k, axis in enumerate("xyz"):
        assert np.array_equal(f[f"nominal_{axis}"], m.nominal[:, k])
        assert np.array_equal(f[f"measured_{axis}"], m.measured[:, k])
        assert np.array_equal(f[f"delta_{axis}"], m.errors[:, k])
    assert_html_is_the_frame(a)
    s = summary(a._repr_html_())
    assert s["mean error"] == f"{a.error.mean():.4f} mm"
    assert s["largest error"].startswith(f"{a.error.max():.4f} mm at point 8 (replicate 4)")
    assert s[typeset("significant at alpha = 0.01")] == "A (x), B (z), curvature"


def test_the_analysis_repr_is_its_key_numbers(analysis):
    text = repr(analysis)
    assert_short(text, "Analysis")
    assert f"mean {analysis.error.mean():.3f}" in text and "max 2.315 at point 8" in text
    assert "25 observations of 5 points, home frame, mm" in text


def test_the_regression_factorial_and_registration_tables(analysis):
    r, f, g = analysis.regression, analysis.factorial, analysis.registration
    rf = r.to_frame()
    assert list(rf.index) == list(r.terms)
    assert np.array_equal(rf["coef"], [t.coef for t in r.terms.values()])
    assert np.array_equal(rf["p"], [t.p for t in r.terms.values()])
    ff = f.to_frame()
    assert list(ff.index) == list(f.rows)
    assert np.array_equal(ff["ss"], [row.ss for row in f.rows.values()])
    gf = g.to_frame()
    assert list(gf.index) == ["rx", "ry", "rz", "tx", "ty", "tz", "scale"]
    assert np.array_equal(gf["value"], [g.parameters[k] for k in gf.index])
    assert gf.loc["scale", "locked"] and np.isnan(gf.loc["scale", "std_error"])
    for result, kind in ((r, "Regression"), (f, "Factorial"), (g, "Registration")):
        assert_html_is_the_frame(result)
        assert_short(repr(result), kind)
    assert r.equation("y") in repr(r)
    assert f"{np.sqrt(np.mean(g.after**2)):.4f} mm" in repr(g)


def test_a_campaign_shows_its_observations():
    m = kv.load_measurements(FIVE_BAR_CAMPAIGN, device=FIVE_BAR)
    f = m.to_frame()
    assert np.array_equal(f[["q1", "q2"]].to_numpy(), m.inputs)
    assert np.array_equal(f["measured_y"], m.measured[:, 1])
    assert_html_is_the_frame(m)
    assert repr(m) == ("<MeasurementSet: 25 observations of 5 points, device frame, mm; "
                       "commanded inputs q1, q2\n  from examples/five_bar_campaign.csv>")
    g = kv.load_gauge_study()
    assert np.array_equal(g.to_frame().to_numpy(), g.measured)
    assert list(g.to_frame().columns) == list(g.names)
    assert_short(repr(g), "GaugeStudy")


def test_a_long_campaign_shows_twenty_rows_and_counts_the_rest():
    n = 57
    m = MeasurementSet.from_arrays([f"<p{k}>" for k in range(n)], ["other"] * n,
                                   np.arange(3 * n, dtype=float).reshape(n, 3),
                                   np.arange(3 * n, dtype=float).reshape(n, 3) + 0.5)
    assert_html_is_the_frame(m)
    assert "&lt;p0&gt;" in m._repr_html_()


# ------------------------------------------------------------------ the jobs
def test_a_path_or_an_object_is_the_same_job():
    by_path = kv.analyze(FIVE_BAR_CAMPAIGN, device=FIVE_BAR)
    m = kv.load_measurements(FIVE_BAR_CAMPAIGN, device=FIVE_BAR)
    by_object = kv.analyze(m, device=kv.load_mechanism(FIVE_BAR))
    assert np.array_equal(by_path.error, by_object.error)
    assert by_path.conclusions == by_object.conclusions


@pytest.mark.parametrize(("call", "name"), [
    (lambda: kv.analyze(42), "data"),
    (lambda: kv.analyze(device=3.5), "device"),
    (lambda: kv.calibrate(gauge=[1, 2]), "gauge"),
    (lambda: kv.uncertainty(at=(1.0, 2.0), campaign=FIVE_BAR_CAMPAIGN), "at"),
    (lambda: kv.uncertainty(at=(1.0, 2.0, 3.0)), "at"),
    (lambda: kv.uncertainty(frame_fit=True), "frame_fit"),
    (lambda: kv.uncertainty(trials=20_000), "trials"),
    (lambda: kv.uncertainty(inputs="R=0.1"), "inputs"),
    (lambda: kv.uncertainty(FIVE_BAR, campaign=FIVE_BAR_CAMPAIGN, frame="home"), "frame"),
])
def test_bad_arguments_are_named(call, name):
    with pytest.raises(InvalidInputError) as e:
        call()
    assert e.value.name == name


def test_the_calibration_shows_its_parameters():
    cal = kv.calibrate("examples/joint_cutter_calibration.csv", instrument_sigma=0.01,
                       folds=0)
    f = cal.to_frame()
    assert list(f.index) == list(cal.parameters)
    for column in ("nominal", "estimate", "change"):
        assert np.array_equal(f[column], [getattr(p, column) for p in cal.parameters.values()])
    se = [np.nan if p.std_error is None else p.std_error for p in cal.parameters.values()]
    assert np.array_equal(f["std_error"], se, equal_nan=True)
    assert list(f.index[~f["held"]]) == list(cal.estimated) == ["L2", "R1", "e2_offset"]
    assert_html_is_the_frame(cal)
    assert summary(cal._repr_html_())["verdict"] == typeset(cal.verdict)
    text = repr(cal)
    assert_short(text, "Calibration")
    assert "estimated: L2, R1, e2_offset" in text and "gain: yes" in text


def test_the_uncertainty_at_a_point_and_its_parts():
    study = kv.uncertainty(at=(24.987, 25.354), frame="home", monte_carlo=True,
                           trials=10_000)
    r = study.gum[0]
    assert np.array_equal(study.U[0], r.U) and study.names == ("point",)
    f = study.to_frame()
    assert f.loc["point", "U_x"] == r.U[0] and f.loc["point", "U_max"] == float(r.U_max)
    mc = study.monte_carlo[0]
    assert f.loc["point", "mc_low_z"] == mc.interval[1, 0]
    assert f.loc["point", "gum_valid"] is None   # 10,000 trials are too few to judge by
    budget = r.to_frame()
    assert list(budget.index) == list(r.budget.names)
    assert np.array_equal(budget["c_z"], r.sensitivity[1])
    assert np.array_equal(budget["share_x"], r.share[:, 0])
    assert np.allclose(budget[["share_x", "share_z"]].sum(), 1.0)
    m = mc.to_frame()
    assert list(m.index) == ["x", "z"] and np.array_equal(m["std"], mc.std)
    assert np.array_equal(study.budget.to_frame()["u"], study.budget.u)
    for result, kind in ((study, "UncertaintyStudy"), (r, "GumResult"),
                         (mc, "MonteCarloResult"), (study.budget, "Budget")):
        assert_html_is_the_frame(result)
        assert_short(repr(result), kind)
    assert "U(x) = 0.15, U(z) = 0.18 mm" in repr(study)
    assert "10,000 trials (fixed, seed 0), home frame" in repr(mc)


def test_the_uncertainty_over_a_campaign_and_a_map():
    study = kv.uncertainty(FIVE_BAR, campaign=FIVE_BAR_CAMPAIGN)
    m = kv.load_measurements(FIVE_BAR_CAMPAIGN, device=FIVE_BAR)
    assert study.names == tuple(m.points) and study.frame == m.frame
    f = study.to_frame()
    assert np.array_equal(f["U_max"], study.U_max) and list(f.index) == m.points
    from kinverify.uncertainty import gum_map

    _, grid = gum_map(kv.load_mechanism(FIVE_BAR), study.budget, 9)
    g = grid.to_frame()
    assert len(g) == 81 and np.array_equal(g["valid"], grid.valid.reshape(-1))
    assert np.array_equal(g["U_max"], np.asarray(grid.U_max).reshape(-1), equal_nan=True)
    assert_html_is_the_frame(grid)
    assert_short(repr(grid), "GumResult")


def test_the_job_at_the_top_is_the_package_called():
    import kinverify.uncertainty as package

    assert kv.uncertainty is package and callable(package)
    assert inspect.signature(kv.uncertainty) == inspect.signature(package.study.uncertainty)
    assert package.gum.__module__ == "kinverify.uncertainty.gum"   # its parts as they were
    assert dir(package) == sorted(package.__all__)
    for name in dir(package):
        assert getattr(package, name) is not None
    assert importlib.import_module("kinverify.uncertainty") is package


# ------------------------------------------------------------------ the report
@pytest.fixture(scope="module")
def report(tmp_path_factory):
    return kv.verify(tolerance=2.5, out=tmp_path_factory.mktemp("nb") / "report")


def test_the_report_shows_each_observation_judged(report):
    a = report.analysis
    f = report.to_frame()
    assert np.array_equal(f["error"], a.error) and np.array_equal(f["U"], report.U)
    assert list(f["decision"]) == list(report.verdict.decisions)
    doc = report.document["verdict"]["per_observation"]
    assert f["U"].tolist() == doc["U"] and f["decision"].tolist() == doc["decision"]
    assert np.array_equal(f["share_of_tolerance"], a.error / 2.5)
    assert_html_is_the_frame(report)
    s = summary(report._repr_html_())
    assert s["verdict"] == typeset(report.verdict.sentence)
    text = repr(report)
    assert_short(text, "Report")
    assert "verdict: NOT DECIDED (tolerance 2.5 mm)" in text
    assert "largest error 2.31 ± 0.39 mm at point 8 (replicate 4)" in text
    v = report.verdict
    vf = v.to_frame()
    assert list(vf.index) == [p.point for p in v.points]
    assert np.array_equal(vf["max_error"], [p.max_error for p in v.points])
    assert_html_is_the_frame(v)
    assert repr(v) == ("<Verdict: NOT DECIDED: tolerance 2.5 mm (the tolerance argument); of 25 "
                       "observations 23 within, 0 beyond, 2 not decided>")


def test_the_report_of_a_campaign_in_memory_says_it_has_no_file(report, tmp_path):
    m = kv.load_measurements()
    moved = dataclasses.replace(m, measured=m.measured + 0.001, source="<memory>")
    r = kv.verify(moved, device=kv.load_mechanism(), out=tmp_path / "r")
    t = r.document["traceability"]
    assert t["sha256"]["data"] is None and "in memory" in t["data_sha256_of"]
    assert t["sha256"]["device"] == report.document["traceability"]["sha256"]["device"]
    assert r.verdict is None and "decision" not in r.to_frame()
    assert "SHA-256: data none (given in memory)" in r.html.read_text(encoding="utf-8")
