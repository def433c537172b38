"""The conclusions never contradict the numbers they are worded from (issue 15): over random
campaigns of 2 to 2,000 observations, with overwhelming effects (p underflows to 0), no
effect, zero error and huge F, a term is listed as significant exactly when its p < alpha."""

from __future__ import annotations

import re

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinverify.campaign.records import MeasurementSet
from kinverify.report.document import analysis_document
from kinverify.verification.analysis import analyze

CORNERS = np.array([[24.987, 0.0, 25.354], [22.617, 0.0, -45.517], [-36.368, 0.0, -46.908],
                    [-33.941, 0.0, 25.797], [-2.927, 0.0, -9.005]])
ROLES = ["corner"] * 4 + ["center"]


def _campaign(seed: int, reps: int, points: int, effects: tuple[float, float, float],
              sigma: float, zero: bool) -> MeasurementSet:
    rng = np.random.default_rng(seed)
    idx = np.tile(np.arange(points), reps)
    nominal = CORNERS[idx]
    sx = np.sign(nominal[:, 0] - CORNERS[4, 0])
    sz = np.sign(nominal[:, 2] - CORNERS[4, 2])
    a, b, ab = effects
    size = 1.0 + a * sx + b * sz + ab * sx * sz + sigma * rng.standard_normal(len(idx))
    direction = np.array([0.6, 0.0, 0.8])
    measured = nominal if zero else nominal + np.abs(size)[:, None] * direction
    return MeasurementSet.from_arrays([str(k) for k in idx], [ROLES[k] for k in idx], nominal,
                                      measured, replicate=np.repeat(np.arange(1, reps + 1),
                                                                    points))


def _listed(text: str, start: str) -> set[str]:
    """The terms a conclusion lists after ``start`` (up to '; not significant' or the end)."""
    tail = text.split(start, 1)[1]
    tail = re.split(r"; not significant|\.$", tail)[0].strip()
    return set() if tail == "none" else {t.strip() for t in tail.split(", ")}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31), reps=st.integers(1, 400), points=st.sampled_from([2, 4, 5]),
       effects=st.tuples(*[st.sampled_from([0.0, 1e-4, 0.05, 0.3]) for _ in range(3)]),
       sigma=st.sampled_from([0.0, 1e-9, 1e-3, 0.1, 0.5]), zero=st.booleans(),
       alpha=st.sampled_from([0.01, 0.05]))
def test_conclusions_follow_the_p_values(seed, reps, points, effects, sigma, zero, alpha):
    m = _campaign(seed, reps, points, effects, sigma, zero and points == 5)
    a = analyze(m, alpha=alpha)
    doc = analysis_document(a, None)
    text = " ".join(a.conclusions)
    assert "p = nan" not in text and "p = 0.000" not in text and "p = 1.000" not in text
    if a.factorial is not None:
        rows = a.factorial.rows
        expected = {a.term_label(k) for k in ("A", "B", "AB")
                    if k in rows and rows[k].p is not None and rows[k].p < alpha}
        sentence = next(c for c in a.conclusions if c.startswith("Factorial analysis"))
        assert _listed(sentence, f"significant at alpha = {alpha:g}: ") == expected
        assert set(a.significant_terms()) - {"curvature"} == expected
        for k in ("A", "B", "AB"):
            if k in rows and rows[k].p is not None:
                assert doc["factorial"]["rows"][k]["p"] == rows[k].p
    if a.regression is not None:
        r = a.regression
        expected = {k for k in r.predictors if r.terms[k].p < alpha}
        sentence = next(c for c in a.conclusions if c.startswith("Regression of the error"))
        if expected:
            listed = sentence.split("the error depends on position: ", 1)[1]
            listed = listed.split(f" significant at alpha = {alpha:g}", 1)[0]
            assert set(listed.split(", ")) == expected
        else:
            assert f"no coordinate is significant at alpha = {alpha:g}" in sentence
        if a.factorial is None:
            assert set(a.significant_terms()) == expected


def test_an_overwhelming_effect_is_significant_everywhere():
    """p underflows to 0 (F in the millions): significant, and written p < 0.001."""
    m = _campaign(1, 20_000, 5, (0.3, 0.2, 0.0), 1e-3, False)
    a = analyze(m)
    rows = a.factorial.rows
    assert rows["A"].p == 0.0 and rows["B"].p == 0.0
    assert {"A (x)", "B (z)"} <= set(a.significant_terms())
    sentence = next(c for c in a.conclusions if c.startswith("Factorial analysis"))
    assert {"A (x)", "B (z)"} <= _listed(sentence, "significant at alpha = 0.01: ")
    assert "p < 0.001" in " ".join(a.conclusions)
    assert analysis_document(a, None)["factorial"]["rows"]["A"]["p"] == 0.0


def test_p_values_are_never_written_as_0_or_1():
    from kinverify.formatting import p_clause, p_value

    assert [p_value(p) for p in (0.0, 5e-324, 0.0004, 0.0123, 0.9994, 0.9996, 1.0, None)] == \
        ["< 0.001", "< 0.001", "< 0.001", "0.012", "0.999", "> 0.999", "> 0.999", "-"]
    assert [p_clause(p) for p in (0.0, 0.25, 1.0, float("nan"))] == \
        ["p < 0.001", "p = 0.250", "p > 0.999", "p not defined"]


def test_verify_on_a_large_campaign_says_it_in_every_output(tmp_path, capsys):
    """10^5 observations with strong effects of x and z: p = 0 reads as significant in the
    terminal, results.json and the page."""
    import csv
    import html
    import json

    from clitools import run

    m = _campaign(5, 20_000, 5, (0.3, 0.2, 0.0), 1e-3, False)
    data = tmp_path / "large.csv"
    with data.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["point", "role", "replicate", "nominal_x", "nominal_y", "nominal_z",
                    "measured_x", "measured_y", "measured_z"])
        for k in range(len(m)):
            w.writerow([m.point[k], m.role[k], int(m.replicate[k]), *m.nominal[k].round(6),
                        *m.measured[k].round(6)])
    code, out, err = run(capsys, "verify", str(data), "--out-dir", str(tmp_path / "report"))
    assert code == 0, err
    doc = json.loads((tmp_path / "report" / "results.json").read_text())
    rows = doc["analysis"]["factorial"]["rows"]
    assert rows["A"]["p"] == 0.0 and rows["B"]["p"] == 0.0
    sentence = next(c for c in doc["analysis"]["conclusions"]
                    if c.startswith("Factorial analysis"))
    assert {"A (x)", "B (z)"} <= _listed(sentence, "significant at alpha = 0.01: ")
    alpha = "\N{GREEK SMALL LETTER ALPHA}"                       # the terminal typesets
    assert f"significant at {alpha} = 0.01: A (x), B (z)" in " ".join(out.split())
    from kinverify.formatting import typeset

    assert html.escape(typeset(sentence)) in (tmp_path / "report" / "report.html").read_text()
