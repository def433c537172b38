"""The whole analysis: the paper's campaign, non-factorial campaigns, conclusions that follow
the numbers, and the gauge and analyze commands."""

from __future__ import annotations

import json

import numpy as np
import pytest

from clitools import run
from kinverify.campaign.files import load_measurements
from kinverify.campaign.records import MeasurementSet
from kinverify.examples import COORDINATES_FILE, example_path
from kinverify.verification.analysis import analyze


@pytest.fixture(scope="module")
def paper():
    return analyze(load_measurements(example_path(COORDINATES_FILE)))


def test_paper_analysis_numbers(paper):
    d = paper.as_dict()
    assert d["error"]["max"] == pytest.approx(2.3147673749, abs=1e-9)
    assert d["error"]["worst"] == {"point": "8", "replicate": 4, "error": d["error"]["max"]}
    assert d["factorial"]["rows"]["curvature"]["p"] < 0.01
    assert d["registration"]["residual"]["rms"] < 0.5 * d["registration"]["before"]["rms"]
    assert d["tolerance_bound"] == pytest.approx(1.34049 + 3.15796 * 0.53392, abs=1e-4)
    assert set(d["iso9283"]) == {"6", "7", "8", "9", "10"}
    assert paper.notes == {}


def test_conclusions_are_computed_from_the_numbers(paper):
    text = " ".join(paper.conclusions)
    assert "largest, 2.315 mm, is at point 8 (replicate 4)" in text
    assert "Curvature is significant" in text and "AB (x x z) (p = 0.667)" in text
    assert f"removes {paper.registration.explained_share:.1%}" in text
    # a campaign with an interaction and no curvature says so instead
    rng = np.random.default_rng(2)
    pts, roles, nom, mea = [], [], [], []
    for (a, b) in [(-1, -1), (1, -1), (-1, 1), (1, 1), (0, 0)]:
        for _ in range(5):
            x, z = 30.0 * a, 30.0 * b
            err = 1.0 + 0.4 * a * b + rng.normal(0, 0.02)  # pure interaction, centre = mean
            pts.append(f"{a}{b}")
            roles.append("center" if a == b == 0 else "corner")
            nom.append((x, 0.0, z))
            mea.append((x, err, z))
    a = analyze(MeasurementSet.from_arrays(pts, roles, nom, mea))
    text = " ".join(a.conclusions)
    assert "significant at alpha = 0.01: AB (x x z)" in text
    assert "Curvature is not significant" in text


def test_a_random_campaign_still_gets_an_analysis():
    rng = np.random.default_rng(3)
    nom = np.column_stack([rng.uniform(-30, 30, 20), np.zeros(20), rng.uniform(-40, 30, 20)])
    m = MeasurementSet.from_arrays(range(20), ["other"] * 20, nom,
                                   nom + rng.normal(0, 0.3, (20, 3)))
    a = analyze(m)
    assert a.factorial is None and "needs 4 corner points" in a.notes["factorial"]
    assert a.iso is None and "needs at least 2" in a.notes["iso9283"]
    assert a.regression is not None and a.registration is not None
    assert json.dumps(a.as_dict(), allow_nan=False)


def test_analyze_json_keys(capsys):
    code, out, err = run(capsys, "analyze", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert set(d["error"]) >= {"mean", "min", "max", "range"}
    assert d["error"]["range"] == pytest.approx(1.882, abs=5e-4)
    for term in ("const", "x", "z"):
        assert set(d["regression"]["terms"][term]) == {"coef", "se", "t", "p", "ci", "vif"}
    assert d["regression"]["s"] == pytest.approx(0.160285, abs=1e-6)
    assert d["regression"]["r_squared"] == pytest.approx(0.917, abs=5e-4)
    for row in ("A", "B", "AB", "curvature", "error"):
        assert set(d["factorial"]["rows"][row]) == {"df", "ss", "ms", "f", "p"}
    assert set(d["anderson_darling"]) >= {"a2", "p"}
    assert set(d["iso9283"]["8"]) >= {"ap", "rp"}
    reg = d["registration"]
    assert set(reg) >= {"rotation_deg", "translation", "scale", "residual"}
    assert set(reg["residual"]) == {"mean", "max", "rms"}
    assert isinstance(d["tolerance_bound"], float)


def test_analyze_human_output_and_a_file(capsys, tmp_path):
    code, out, _ = run(capsys, "analyze", str(example_path(COORDINATES_FILE)))
    assert code == 0 and "S = 0.160285" in out and "Curvature" in out and "Conclusions" in out
    locked = json.loads(run(capsys, "analyze", "--json", "--lock", "rx,ry,rz")[1])
    assert locked["registration"]["rotation_deg"] == [0.0, 0.0, 0.0]


def test_gauge_json_keys(capsys):
    code, out, _ = run(capsys, "gauge", "--json")
    assert code == 0
    d = json.loads(out)
    assert list(d) == ["P1_P2", "P1_P3", "P2_P3"]
    keys = {"mean", "standard_error", "median", "mode", "standard_deviation", "sample_variance",
            "kurtosis", "skewness", "range", "minimum", "maximum", "sum", "count",
            "confidence_level"}
    assert all(keys <= set(v) for v in d.values())
    assert d["P1_P2"]["confidence_level"] == pytest.approx(0.270, abs=0.005)
    code, out, _ = run(capsys, "gauge")
    assert code == 0 and "Confidence level (99.0 %)" in out and "reads short" in out


@pytest.mark.parametrize(("args", "message"), [
    (["analyze", "/nonexistent.csv"], "cannot read"),
    (["analyze", "--alpha", "2"], "Invalid value for '--alpha'"),
    (["analyze", "--lock", "rq"], "unknown degree of freedom 'rq'"),
    (["gauge", "--confidence", "0"], "Invalid value for '--confidence'"),
])
def test_analysis_errors_exit_2(capsys, args, message):
    code, _, err = run(capsys, *args)
    assert code == 2 and message in err and err.count("\n") == 1


def test_bad_csv_through_the_cli(capsys, tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("point,role,replicate,nominal_x,nominal_y,nominal_z,measured_x,measured_y,"
                 "measured_z\n1,corner,1,0,0,0,abc,0,0\n")
    code, _, err = run(capsys, "analyze", str(p))
    assert code == 2 and "line 2, column measured_x: 'abc' is not a number" in err
