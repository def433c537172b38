"""A campaign of many points gets figures, tables and lines a person can read (issue 22,
items 5 and 6): past kinverify._listing.EACH_POINT_UP_TO points each per-point figure draws an
aggregate whose artists do not grow with the campaign, labels the worst points (the right
ones) and its caption says so; the page's tables and the terminal's lists name the worst 20
and count the rest; results.json keeps every point. That the work is linear is checked by
counting (calls, sizes), never by timing: the time goals are bench/bench_verify_scale.py's."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clitools import run
from kinverify._json import ROWS_INLINE_ABOVE
from kinverify._json import dumps as json_text
from kinverify._listing import EACH_POINT_UP_TO, WORST_NAMED, named, worst
from kinverify.campaign.prediction import predicted_campaign
from kinverify.campaign.records import Grouping, MeasurementSet
from kinverify.device_file import load_mechanism
from kinverify.report.build import _figures, _uncertainty_figures
from kinverify.report.document import results_document
from kinverify.report.figures._aggregate import group_quantiles, largest_per_cell
from kinverify.uncertainty.campaign import campaign_uncertainty
from kinverify.verification.analysis import analyze

PER_POINT_FIGURES = ("error_order", "error_vectors", "point_spread", "error_map",
                     "uncertainty_ellipses", "workspace", "uncertainty_map")


def campaign(points: int, reps: int, seed: int) -> MeasurementSet:
    """Random points of the default device's workspace (home frame, mm), ``reps`` replicates
    each, errors like the paper's (an offset of about 0.8 mm and 0.15 mm of noise)."""
    rng = np.random.default_rng(seed)
    nominal = np.column_stack([rng.uniform(-36, 25, points), np.zeros(points),
                               rng.uniform(-47, 26, points)])
    idx = np.tile(np.arange(points), reps)
    measured = nominal[idx] + np.array([0.2, 0.5, 0.6]) + 0.15 * rng.standard_normal(
        (idx.size, 3))
    return MeasurementSet.from_arrays([f"P{k}" for k in idx], ["other"] * idx.size,
                                      nominal[idx], measured,
                                      replicate=np.repeat(np.arange(1, reps + 1), points))


def drawn_figures(points: int, reps: int = 3, seed: int = 5):
    mech = load_mechanism(None)
    m = predicted_campaign(campaign(points, reps, seed), mech).campaign
    a = analyze(m)
    ws = mech.workspace()
    unc = campaign_uncertainty(m, mech)
    makers = _figures(a, mech, ws) | _uncertainty_figures(unc, mech, ws, m)
    return m, a, {name: (caption, draw()) for name, (caption, draw) in makers.items()}


@pytest.fixture(scope="module")
def many():
    return {n: drawn_figures(n) for n in (200, 2000)}


def artists(fig) -> int:
    """What a figure draws (marks, labels, patches, collections, images, legend entries; not
    the axes' own ticks)."""
    count = len(fig.texts)
    for ax in fig.axes:
        count += (len(ax.texts) + len(ax.patches) + len(ax.lines) + len(ax.collections)
                  + len(ax.images))
        legend = ax.get_legend()
        count += 0 if legend is None else len(legend.get_texts())
    return count


def test_every_per_point_figure_draws_as_much_at_2000_points_as_at_200(many):
    for name in PER_POINT_FIGURES:
        small, large = (artists(many[n][2][name][1]) for n in (200, 2000))
        assert small == large, name
        assert large < 200, (name, large)


def test_a_campaign_of_up_to_50_points_is_drawn_point_by_point():
    """At EACH_POINT_UP_TO points one label per point (as the paper's five); one more point,
    and only the worst are named."""
    _, _, few = drawn_figures(EACH_POINT_UP_TO, reps=2)
    _, _, over = drawn_figures(EACH_POINT_UP_TO + 1, reps=2)
    labels = [t.get_text() for t in few["error_vectors"][1].axes[0].texts]
    assert len(labels) == EACH_POINT_UP_TO and all("Δy" in t for t in labels)
    assert len(few["point_spread"][1].axes) == 1
    assert len(over["error_vectors"][1].axes[0].texts) == WORST_NAMED
    assert len(over["point_spread"][1].axes) == 2


def test_the_worst_points_are_the_ones_named(many):
    m, a, figs = many[2000]
    g = m.grouping
    mean_error = np.array([a.error[g.order[g.bounds[k]:g.bounds[k + 1]]].mean()
                           for k in range(len(g.names))])
    want = {g.names[k] for k in np.argsort(-mean_error)[:WORST_NAMED]}
    vec = figs["error_vectors"][1].axes[0]
    assert {t.get_text() for t in vec.texts} == want
    on_map = {t.get_text().split(":")[0] for t in figs["error_map"][1].axes[0].texts}
    assert on_map == want
    largest = np.argsort(-a.error)[:WORST_NAMED]
    order_ax = figs["error_order"][1].axes[0]
    assert sorted(t.get_text() for t in order_ax.texts) == sorted(m.point[k] for k in largest)
    biggest = np.array([a.error[g.order[g.bounds[k]:g.bounds[k + 1]]].max()
                        for k in range(len(g.names))])
    boxes = figs["point_spread"][1].axes[1]
    assert [t.get_text() for t in boxes.get_xticklabels()] == [
        g.names[k] for k in np.argsort(-biggest, kind="stable")[:WORST_NAMED]]


def test_the_envelope_is_each_points_spread(many):
    """The left panel: each point's median, its smallest and its largest error, over the
    points ranked by their median; the worst points' largest errors ringed where they rank."""
    m, a, figs = many[200]
    g = m.grouping
    per = [a.error[g.order[g.bounds[k]:g.bounds[k + 1]]] for k in range(len(g.names))]
    lo, mid, hi = (np.array([f(e) for e in per]) for f in (np.min, np.median, np.max))
    rank = np.argsort(mid, kind="stable")
    ax = figs["point_spread"][1].axes[0]
    median_line = next(ln for ln in ax.lines if ln.get_label() == "median")
    assert np.allclose(median_line.get_xdata(), np.arange(1, 201))
    assert np.allclose(median_line.get_ydata(), mid[rank], rtol=1e-12)
    band = ax.collections[0].get_paths()[0].vertices        # smallest to largest
    top = {round(x): y for x, y in band if y >= np.interp(x, median_line.get_xdata(),
                                                          median_line.get_ydata())}
    assert np.allclose([top[x] for x in range(1, 201)], hi[rank], rtol=1e-12)
    bottom = {round(x): y for x, y in band if y < np.interp(x, median_line.get_xdata(),
                                                            median_line.get_ydata())}
    assert np.allclose([bottom[x] for x in range(1, 201) if x in bottom],
                       lo[rank][[x - 1 for x in range(1, 201) if x in bottom]], rtol=1e-12)
    ringed = next(ln for ln in ax.lines if ln.get_marker() == "o")
    worst_points = np.argsort(-hi, kind="stable")[:WORST_NAMED]
    place = np.empty(200, dtype=int)
    place[rank] = np.arange(1, 201)
    assert sorted(ringed.get_xdata()) == sorted(place[worst_points])
    assert np.allclose(sorted(ringed.get_ydata()), sorted(hi[worst_points]))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 6), st.floats(-1e3, 1e3)), min_size=1, max_size=80),
       st.sampled_from([(0.0, 0.5, 1.0), (0.25, 0.75), (0.1,)]))
def test_group_quantiles_are_numpys_per_group(rows, qs):
    keys = [f"k{k}" for k, _ in rows]
    values = np.array([v for _, v in rows])
    g = Grouping.of(keys)
    got = group_quantiles(g, values, qs)
    for k, name in enumerate(g.names):
        mine = values[[i for i, key in enumerate(keys) if key == name]]
        assert np.allclose(got[k], np.quantile(mine, qs), rtol=1e-12, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.floats(-10, 10), st.just(float("nan"))), max_size=60),
       st.integers(0, 25))
def test_worst_is_the_largest_first_then_the_earliest(values, most):
    got = worst(values, most).tolist()
    key = [(-np.inf if np.isnan(v) else v) for v in values]
    want = sorted(range(len(values)), key=lambda i: (-key[i], i))[:most]
    assert got == want


def test_largest_per_cell_is_each_cells_largest():
    rng = np.random.default_rng(2)
    xy = rng.uniform(0, 10, (500, 2))
    v = rng.standard_normal(500)
    got = largest_per_cell(xy, v, 4)
    cell = np.minimum((xy / (10.0 / 4)).astype(int), 3)       # the grid spans the points
    assert len(got) == len({tuple(c) for c in cell})
    for k in got:
        same = np.all(cell == cell[k], axis=1)
        assert v[k] == v[same].max()


def test_named_lists_every_name_up_to_50_and_counts_the_rest():
    ids = [f"P{k}" for k in range(2000)]
    assert named(ids[:EACH_POINT_UP_TO]) == ", ".join(ids[:EACH_POINT_UP_TO])
    text = named(ids)
    assert text == ", ".join(ids[:WORST_NAMED]) + " and 1,980 more"
    assert named(ids[:WORST_NAMED], total=2000) == text


_json = st.recursive(
    st.none() | st.booleans() | st.integers(-10**12, 10**12)
    | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=6) | st.dictionaries(st.text(max_size=5), inner,
                                                               max_size=6),
    max_leaves=30)


@settings(max_examples=200, deadline=None)
@given(_json)
def test_the_json_text_is_jsons_indented_text_for_short_lists(doc):
    assert json_text(doc) == json.dumps(doc, indent=2, allow_nan=False)


def test_a_long_table_is_one_compact_row_per_line_and_reads_back():
    rows = [{"point": f"P{k}", "n": k, "xyz": [k * 0.1, None, True], "note": "a, b: c"}
            for k in range(ROWS_INLINE_ABOVE + 1)]
    doc = {"rows": rows, "by_point": {r["point"]: r for r in rows}, "names": ["a"] * 60}
    text = json_text(doc)
    assert json.loads(text) == doc
    lines = text.splitlines()
    assert '    {"point": "P3", "n": 3, "xyz": [0.30000000000000004, null, true], ' \
           '"note": "a, b: c"},' in lines
    assert sum(line.strip() == '"a",' for line in lines) == 59   # scalars: one per line
    with pytest.raises(ValueError):
        json_text({"x": [float("nan")]})


def test_the_work_is_linear_in_the_points(monkeypatch):
    """No step looks a point up one by one (MeasurementSet.indices, a copy per call, made the
    analysis quadratic once), the device's budget is propagated to every point in one batch,
    and the document grows by the same amount per point at 200 and at 2,000 points."""
    from kinverify.uncertainty import campaign as unc_module

    calls = {"indices": 0, "gum": 0}
    original_indices, original_gum = MeasurementSet.indices, unc_module.gum

    def counted_indices(self, point):
        calls["indices"] += 1
        return original_indices(self, point)

    def counted_gum(*args, **kwargs):
        calls["gum"] += 1
        return original_gum(*args, **kwargs)

    monkeypatch.setattr(MeasurementSet, "indices", counted_indices)
    monkeypatch.setattr(unc_module, "gum", counted_gum)
    mech = load_mechanism(None)
    ws = mech.workspace()
    size = {}
    for n in (200, 2000):
        calls.update(indices=0, gum=0)
        m = predicted_campaign(campaign(n, 3, 9), mech).campaign
        a = analyze(m)
        unc = campaign_uncertainty(m, mech)
        doc = results_document(a, mech, ws, None, data_label="x", gauge_label=None,
                               device_label="d", uncertainty=unc)
        for _, draw in (_figures(a, mech, ws) | _uncertainty_figures(unc, mech, ws, m)).values():
            draw()   # each figure drawn (where it is encoded, in a report)
        assert calls == {"indices": 0, "gum": 1}, n
        assert len(doc["uncertainty"]["points"]) == len(doc["analysis"]["per_point"]) == n
        doc["uncertainty"]["position_budget"] = {}   # listed up to 1,000 points only
        size[n] = len(json_text(doc))
    per_point = (size[2000] - size[200]) / 1800
    assert 0.8 < per_point / (size[200] / 200) < 1.25


@pytest.fixture(scope="module")
def verified(tmp_path_factory):
    """``kinverify verify`` of 200 points x 3 replicates, through the CLI."""
    folder = tmp_path_factory.mktemp("many")
    data = folder / "many.csv"
    m = campaign(200, 3, 7)
    with data.open("w") as fh:
        fh.write("point,role,replicate,nominal_x,nominal_y,nominal_z,measured_x,measured_y,"
                 "measured_z\n")
        for p, r, k, nom, meas in zip(m.point, m.role, m.replicate.tolist(), m.nominal,
                                      m.measured, strict=True):
            fh.write(f"{p},{r},{k},{nom[0]:.4f},{nom[1]:.4f},{nom[2]:.4f},{meas[0]:.4f},"
                     f"{meas[1]:.4f},{meas[2]:.4f}\n")
    return m, data, folder / "report"


def test_verify_of_many_points_names_the_worst_and_keeps_every_one(verified, capsys):
    m, data, out = verified
    code, stdout, err = run(capsys, "verify", data, "--out-dir", out, "--tolerance", "1.2")
    assert code == 0, err
    # the terminal: no line names more than the worst 20, and the rest is counted
    for line in stdout.splitlines():
        assert len(re.findall(r"\bP\d+\b", line)) <= WORST_NAMED + 1, line
    (unc_line,) = [ln for ln in stdout.splitlines() if ln.startswith("  uncertainty:")]
    assert "200 of 200 points' errors exceed" in unc_line and "and 180 more" in unc_line
    page = (out / "report.html").read_text()
    captions = dict(re.findall(r'<figure id="fig-([a-z_]+)">.*?<figcaption>(.*?)</figcaption>',
                               page))
    for name in ("error_vectors", "point_spread", "error_map", "uncertainty_ellipses"):
        assert "200 points, too many to draw one by one" in captions[name], name
    assert "the 20 points of largest mean error drawn in red and named" in \
        captions["error_vectors"]
    # coloured by the decisions, not by point: nothing to aggregate, nothing said
    assert "too many" not in captions["error_order"]
    # the page's tables of points: the worst 20 each, the rest counted
    rest = "… and 180 more points: results.json lists every one"
    assert page.count(rest) == 6   # verdict, commands, per point, ISO 9283, deviations, U
    assert "Each point's verdict: the 20 of 200 points of largest error, largest first" in page
    assert "per point: the 20 of 200 points of largest AP, largest first" in page
    assert page.count("<tr") < 400
    doc = json.loads((out / "results.json").read_text())
    a = doc["analysis"]
    assert a["n"] == len(m) and len(a["observations"]) == len(m)
    for rows in (a["per_point"], a["registration"]["deviations"], doc["uncertainty"]["points"],
                 doc["commands"]["points"], doc["verdict"]["points"]):
        assert [r["point"] for r in rows] == m.points
    assert set(a["iso9283"]) == set(m.points)
    assert doc["uncertainty"]["position_budget_listed"] is True
    assert set(doc["uncertainty"]["position_budget"]) == set(m.points)
    error = np.linalg.norm(m.measured - m.nominal, axis=1)
    assert np.allclose([o["error"] for o in a["observations"]], error, atol=2e-4)
