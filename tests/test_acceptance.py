"""The verdict: ISO 14253-1's decision rules at their boundaries, each observation's U against
the matrix it stands for, the tolerance from --tolerance or [acceptance], PASS/FAIL/NOT
DECIDED in the terminal, the report and results.json, and --fail-on-reject."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import kinverify as kv
from clitools import run, run_json
from kinverify.errors import InvalidInputError
from kinverify.uncertainty.campaign import CampaignUncertainty, observation_U
from kinverify.verification.acceptance import Acceptance, decide


def test_iso_14253_decides_at_its_boundaries():
    """error + U <= T conforms; error - U > T does not; between, not decided; without U
    nothing is proven: every observation is not decided, however far from the tolerance."""
    acc = Acceptance(1.0)
    point = ("a", "a", "b", "c")
    e = np.array([0.7, 0.69, 1.25, 1.05])
    U = np.array([0.3, 0.3, 0.25, 0.1])
    v = decide(point, e, U, acc, ap={"a": (0.1, 0.05), "b": (1.25, 0.25), "c": (1.05, 0.1)})
    by = {p.point: p for p in v.points}
    assert by["a"].decision == "conforms"            # 0.7 + 0.3 = 1.0 <= 1.0
    assert by["b"].decision == "not decided"          # 1.25 - 0.25 = 1.0, not > 1.0
    assert by["c"].decision == "not decided"
    assert (v.conforming, v.nonconforming, v.undecided) == (2, 0, 2)
    assert v.outcome == "NOT DECIDED"
    v2 = decide(point, e, U * 0.5, acc, ap={"a": (0.1, 0.05), "b": (1.25, 0.1), "c": (1.0, 0.1)})
    assert v2.outcome == "FAIL" and {p.point: p.decision for p in v2.points}["b"] == \
        "does not conform"
    v3 = decide(point, e, None, acc, ap={"a": (0.1, None), "b": (0.1, None), "c": (0.1, None)})
    assert (v3.conforming, v3.nonconforming, v3.undecided) == (0, 0, 4)
    assert not v3.with_uncertainty and v3.outcome == "NOT DECIDED"
    assert "U unknown" in v3.sentence and "`instrument_sigma`" in v3.sentence
    assert "--" not in v3.sentence            # the library names its parameter, not an option
    far = decide(("a", "b"), np.array([0.001, 50.0]), None, Acceptance(1.0, ap=1.0, rp=0.5),
                 ap={"a": (0.001, None), "b": (50.0, None)}, rp={"a": 0.1, "b": 0.9})
    assert [(p.decision, p.ap_decision) for p in far.points] == [("not decided",) * 2] * 2
    # RP is a spread, judged as measured: known with or without U
    assert [p.rp_decision for p in far.points] == ["conforms", "does not conform"]
    ok = decide(("a",), np.array([0.5]), np.array([0.2]), acc, ap={"a": (0.5, 0.2)})
    assert ok.outcome == "PASS" and ok.sentence.startswith("PASS: of 1 observations")


def test_ap_and_rp_limits_are_judged_per_point():
    acc = Acceptance(5.0, ap=0.5, rp=0.2)
    v = decide(("a", "b"), np.array([0.3, 0.4]), np.array([0.05, 0.05]), acc,
               ap={"a": (0.3, 0.1), "b": (0.7, 0.1)}, rp={"a": 0.1, "b": 0.3})
    by = {p.point: p for p in v.points}
    assert by["a"].ap_decision == "conforms" and by["a"].rp_decision == "conforms"
    assert by["b"].ap_decision == "does not conform" and by["b"].rp_decision == \
        "does not conform"
    assert by["b"].decision == "conforms" and by["b"].worst == "does not conform"
    assert v.outcome == "FAIL"


def test_each_observations_u_is_its_ellipsoids_radius():
    """Sherman-Morrison's closed form against the matrix: sigma^2 I + u_s^2 m m^T."""
    rng = np.random.default_rng(3)
    m = rng.uniform(-400, 400, (50, 3))
    nominal = m - rng.normal(0, 0.5, (50, 3))
    unc = CampaignUncertainty((), 0.115, "gauge", 0.0049, None, {}, 12.0, 9.5)  # type: ignore[arg-type]
    got = observation_U(unc, m, nominal)
    for k in range(50):
        e = m[k] - nominal[k]
        d = e / np.linalg.norm(e)
        cov = 0.115**2 * np.eye(3) + 0.0049**2 * np.outer(m[k], m[k])
        assert got[k] == pytest.approx(math.sqrt(9.5 / (d @ np.linalg.inv(cov) @ d)), rel=1e-10)
    assert observation_U(CampaignUncertainty((), None, "", None, None, {}), m, nominal) is None


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, 2e4])
def test_a_tolerance_is_a_positive_length(bad):
    with pytest.raises(InvalidInputError, match="length in"):
        Acceptance(bad)


def test_the_verdict_on_the_paper_data(capsys, tmp_path):
    """The paper's campaign (largest error 2.315 mm) with its gauge study: 3.5 mm passes,
    2.5 mm cannot be decided for the two largest errors, 1 mm fails; --fail-on-reject exits 1
    on FAIL only; the verdict opens the report and is in results.json."""
    doc = run_json(capsys, "verify", "--tolerance", "3.5", "--out-dir", tmp_path / "a")
    assert doc["verdict"]["outcome"] == "PASS"
    mid = run_json(capsys, "verify", "--tolerance", "2.5", "--out-dir", tmp_path / "b")["verdict"]
    assert mid["outcome"] == "NOT DECIDED" and mid["observations"]["undecided"] == 2
    code, out, _ = run(capsys, "verify", "--tolerance", "1", "--fail-on-reject", "--out-dir",
                       tmp_path / "c")
    assert code == 1 and "verdict: FAIL" in out
    assert run(capsys, "verify", "--tolerance", "3.5", "--fail-on-reject", "--out-dir",
               tmp_path / "d")[0] == 0
    html = (tmp_path / "c" / "report.html").read_text()
    assert html.index('id="verdict"') < html.index('id="summary"') and ">FAIL<" in html
    results = json.loads((tmp_path / "c" / "results.json").read_text())
    assert results["verdict"]["outcome"] == "FAIL"
    worst = max(results["verdict"]["points"], key=lambda p: p["max_error"])
    assert worst["point"] == "8" and worst["max_error"] == pytest.approx(2.315, abs=5e-4)
    code, _, err = run(capsys, "verify", "--fail-on-reject", "--out-dir", tmp_path / "e")
    assert code == 2 and "needs a tolerance" in err


def test_the_device_files_acceptance_table(tmp_path, capsys):
    text = kv.device_file_text(kv.load_mechanism(None))
    good = tmp_path / "d.toml"
    good.write_text(text + "\n[acceptance]\nmax_position_error_mm = 3.5\nrp_mm = 0.5\n")
    dev = kv.load_device(good)
    assert dev.acceptance == Acceptance(3.5, None, 0.5, f"{good} [acceptance]")
    assert dev.acceptance.as_table() == {"max_position_error_mm": 3.5, "rp_mm": 0.5}
    again = tmp_path / "e.toml"
    again.write_text(kv.device_file_text(dev))
    assert kv.load_device(again).acceptance.as_table() == dev.acceptance.as_table()
    mech = dev.mechanism
    assert dev.with_mechanism(mech.with_parameters(mech.parameters.to_vector())).acceptance \
        == dev.acceptance
    v = run_json(capsys, "verify", "--device", good, "--out-dir", tmp_path / "r")["verdict"]
    assert v["acceptance"]["source"].endswith("[acceptance]") and v["acceptance"]["rp_mm"] == 0.5
    v = run_json(capsys, "verify", "--device", good, "--tolerance", "1", "--out-dir",
                 tmp_path / "r2")["verdict"]
    assert v["acceptance"]["max_position_error_mm"] == 1.0 and v["outcome"] == "FAIL"
    for body, message in (("max_position_error_mm = -1", "length in"),
                          ("max_error = 2", "unknown key"), ("ap_mm = 1", "is required")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text + f"\n[acceptance]\n{body}\n")
        code, _, err = run(capsys, "verify", "--device", bad, "--out-dir", tmp_path / "x")
        assert code == 2 and message in err and err.count("\n") == 1, err
        with pytest.raises(kv.DeviceFileError, match=message):
            kv.load_device(bad)
        # the kinematics alone do not need the acceptance (its owner checks it)
        assert kv.load_mechanism(bad).parameters == mech.parameters


def test_a_campaign_of_one_point_still_gets_its_report(tmp_path, capsys):
    """ISO 9283's basic test is one pose, repeated: no coordinate varies, so the regression
    and the factorial say why they are absent, and the rest (and the verdict) is there."""
    text = Path("src/kinverify/data/paper_coordinate_measurements.csv").read_text()
    rows = [x for x in text.splitlines() if not x.startswith("#")]
    one = tmp_path / "one.csv"
    one.write_text("\n".join([rows[0], *[r for r in rows[1:] if r.split(",")[0] == "6"]]) + "\n")
    doc = run_json(capsys, "verify", one, "--tolerance", "3", "--out-dir", tmp_path / "r")
    assert doc["verdict"]["outcome"] == "PASS"
    results = json.loads((tmp_path / "r" / "results.json").read_text())
    assert "nothing to regress" in results["analysis"]["notes"]["regression"]


def test_per_point_deviations_after_the_best_fit(capsys, tmp_path):
    """A campaign that is a known rigid motion of its nominal points plus one point's 0.2 mm
    offset: the 4x4 transform recovers the motion where the offset leaves it, every residual
    is measured - T nominal, and each point's deviation is the mean of its residuals."""
    from scipy.spatial.transform import Rotation

    from kinverify.verification.registration import register

    rng = np.random.default_rng(8)
    nominal = np.repeat(rng.uniform(-50, 50, (6, 3)), 3, axis=0)
    rot = Rotation.from_euler("xyz", [0.3, -0.2, 0.5], degrees=True).as_matrix()
    t = np.array([0.4, -0.1, 0.25])
    measured = nominal @ rot.T + t
    reg = register(nominal, measured)
    assert np.allclose(reg.transform[:3, :3], rot, atol=1e-9)
    assert np.allclose(reg.transform[:3, 3], t, atol=1e-9)
    ids = tuple(str(k // 3) for k in range(len(nominal)))
    assert all(d["deviation"] < 1e-9 for d in reg.deviations(ids))
    measured[:3] += [0.2, 0.0, 0.0]                       # point 0 off by 0.2 mm
    reg = register(nominal, measured)
    home = np.c_[nominal, np.ones(len(nominal))] @ reg.transform.T
    assert np.allclose(measured - home[:, :3], reg.residuals, atol=1e-12)
    devs = {d["point"]: d for d in reg.deviations(ids)}
    assert devs["0"]["deviation"] == pytest.approx(
        float(np.linalg.norm(reg.residuals[:3].mean(axis=0))))
    assert devs["0"]["deviation"] == max(d["deviation"] for d in devs.values())
    run_json(capsys, "verify", "--out-dir", tmp_path / "r")
    results = json.loads((tmp_path / "r" / "results.json").read_text())
    g = results["analysis"]["registration"]
    assert [d["point"] for d in g["deviations"]] == ["6", "7", "8", "9", "10"]
    assert len(g["transform_4x4"]) == 4 and g["transform_4x4"][3] == [0.0, 0.0, 0.0, 1.0]
    html = (tmp_path / "r" / "report.html").read_text()
    assert "deviation after the best-fit alignment" in html


def test_results_are_traceable_and_reproducible(tmp_path, monkeypatch, capsys):
    """SHA-256 of every input and of the device file, the version, a date only from --date or
    SOURCE_DATE_EPOCH, no absolute path anywhere, and the same bytes twice."""
    import hashlib

    import kinverify as kv_

    data = Path("src/kinverify/data/paper_coordinate_measurements.csv").resolve()
    gauge = Path("src/kinverify/data/paper_gauge_study.csv").resolve()
    monkeypatch.chdir(tmp_path)                   # the inputs now lie outside the folder
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    for out in ("a", "b"):
        run_json(capsys, "verify", data, "--gauge", gauge, "--out-dir", out)
    a, b = Path("a/results.json").read_bytes(), Path("b/results.json").read_bytes()
    assert a == b and str(tmp_path) not in a.decode() and str(data.parent) not in a.decode()
    doc = json.loads(a)
    t = doc["traceability"]
    assert t["sha256"]["data"] == hashlib.sha256(data.read_bytes()).hexdigest()
    assert t["sha256"]["gauge"] == hashlib.sha256(gauge.read_bytes()).hexdigest()
    default = kv_.device_file_text(kv_.load_mechanism(None)).encode()
    assert t["sha256"]["device"] == hashlib.sha256(default).hexdigest()
    assert t["date"] is None and t["kinverify"] == kv_.__version__
    run_json(capsys, "verify", data, "--out-dir", "c", "--date", "2026-12-14")
    assert json.loads(Path("c/results.json").read_text())["traceability"]["date"] == "2026-12-14"
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1765670400")
    run_json(capsys, "verify", data, "--out-dir", "d")
    assert json.loads(Path("d/results.json").read_text())["traceability"]["date"] == "2025-12-14"
    code, _, err = run(capsys, "verify", data, "--out-dir", "e", "--date", "14/12/2026")
    assert code == 2 and "YYYY-MM-DD" in err


def test_no_verdict_on_an_unknown_uncertainty_and_a_stated_one_decides(capsys, tmp_path):
    """No gauge study, no replicates (36 postures, one each): --tolerance 1 is NOT DECIDED on
    every observation; --instrument-sigma (no --calibrate needed) gives each observation U =
    sqrt(chi2_3(95.45 %)) sigma (sigma^2 I, no scale term), and the decisions follow
    ISO 14253-1 from the errors and that U."""
    from scipy import stats

    data = Path("examples/joint_cutter_calibration.csv")
    doc = run_json(capsys, "verify", data, "--tolerance", "1", "--out-dir", tmp_path / "a")
    v = doc["verdict"]
    assert v["outcome"] == "NOT DECIDED" and not v["with_uncertainty"]
    assert v["observations"] == {"conforming": 0, "nonconforming": 0, "undecided": 36}
    html = (tmp_path / "a" / "report.html").read_text()
    assert ">NOT DECIDED<" in html and ">PASS<" not in html
    code, out, _ = run(capsys, "verify", data, "--tolerance", "1", "--out-dir", tmp_path / "t")
    assert code == 0 and "verdict: NOT DECIDED" in out and "U unknown" in out
    sigma = 0.01
    doc = run_json(capsys, "verify", data, "--tolerance", "1", "--instrument-sigma", sigma,
                   "--out-dir", tmp_path / "b")
    v = doc["verdict"]
    assert v["with_uncertainty"]
    results = json.loads((tmp_path / "b" / "results.json").read_text())
    assert results["uncertainty"]["instrument_sigma"] == sigma
    assert "as stated" in results["uncertainty"]["instrument_from"]
    U = math.sqrt(stats.chi2.ppf(math.erf(2 / math.sqrt(2)), 3)) * sigma
    errors = np.array([o["error"] for o in results["analysis"]["observations"]])
    for p in v["points"]:
        assert p["U"] == pytest.approx(U, rel=1e-9)
    for tol in (1.0, float(np.median(errors))):
        want = {"conforms": int(np.sum(errors + U <= tol)),
                "does not conform": int(np.sum(errors - U > tol))}
        got = run_json(capsys, "verify", data, "--tolerance", tol, "--instrument-sigma", sigma,
                       "--out-dir", tmp_path / "c")["verdict"]["observations"]
        assert (got["conforming"], got["nonconforming"], got["undecided"]) == (
            want["conforms"], want["does not conform"],
            36 - want["conforms"] - want["does not conform"])
    assert want["conforms"] > 0 and want["does not conform"] > 0
