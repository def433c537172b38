"""The calibration from the command line and its files: the shipped examples (their truth
recovered, their script reproducible), the corrected device file (round trip, provenance,
refusals), the optimal design, and the device's prediction in analyze and verify."""

from __future__ import annotations

import hashlib
import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import kinverify as kv
from calsim import campaign, five_bar_in_gauge, random_inputs
from clitools import run, run_json
from kinverify.calibration import calibrate
from kinverify.calibration.design import candidate_postures, design_calibration
from kinverify.calibration.export import Export, calibration_date
from kinverify.campaign.files import load_measurements, write_plan
from kinverify.campaign.prediction import predicted_campaign
from kinverify.errors import CalibrationRefusedError, DatasetError, InvalidInputError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FIVE_BAR = EXAMPLES / "five_bar.toml"
JC_CAMPAIGN = EXAMPLES / "joint_cutter_calibration.csv"
FB_CAMPAIGN = EXAMPLES / "five_bar_calibration.csv"


def _script():
    spec = importlib.util.spec_from_file_location("make_calibration_examples",
                                                  EXAMPLES / "make_calibration_examples.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_examples_are_what_their_script_writes(tmp_path):
    subprocess.run([sys.executable, str(EXAMPLES / "make_calibration_examples.py"), "--out",
                    str(tmp_path)], check=True, capture_output=True)
    for name in ("joint_cutter_calibration.csv", "five_bar_calibration.csv"):
        assert (tmp_path / name).read_bytes() == (EXAMPLES / name).read_bytes(), name


@pytest.mark.parametrize("which", ["joint_cutter", "five_bar"])
def test_the_examples_recover_their_truth_and_fall_five_fold(capsys, which):
    script = _script()
    if which == "joint_cutter":
        mech = kv.load_mechanism(None)
        truth = script.joint_cutter_truth(mech)
        args = [JC_CAMPAIGN, "--instrument-sigma", script.JOINT_CUTTER_NOISE_MM]
    else:
        mech = kv.load_mechanism(FIVE_BAR)
        truth = five_bar_in_gauge(script.five_bar_truth(mech))
        args = [FB_CAMPAIGN, "--device", FIVE_BAR, "--instrument-sigma",
                script.FIVE_BAR_NOISE_MM]
    doc = run_json(capsys, "calibrate", *args)
    assert doc["status"] == "converged" and doc["gain"] is True
    assert doc["inputs_from"].startswith("the campaign's commanded inputs")
    estimated = [n for n, p in doc["parameters"].items() if not p["fixed"]]
    assert len(estimated) >= 3
    for k, name in enumerate(mech.parameters.names):
        p = doc["parameters"][name]
        assert set(p) >= {"nominal", "estimate", "std_error", "fixed"}
        if not p["fixed"]:
            assert abs(p["estimate"] - truth[k]) <= 3 * p["std_error"], name
        else:
            assert p["estimate"] == p["nominal"] and name in doc["identifiability"]["fixed"]
    h = doc["validation"]["holdout"]
    assert h["nominal_rms"] >= 5 * h["calibrated_rms"]
    assert set(h) >= {"nominal_rms", "calibrated_rms", "nominal_max", "calibrated_max"}
    assert set(doc["identifiability"]) >= {"rank", "condition_number", "fixed", "correlated"}
    assert len(doc["frame"]["rotation_deg"]) == 3 and len(doc["frame"]["translation"]) == 3
    # the frame: the misalignment the script applied (the five-bar's rz also turns by its gauge)
    rot = doc["frame"]["rotation_deg"]
    se = doc["frame"]["std_errors"]
    assert abs(rot[0] - script.FRAME_ROTATION_DEG[0]) <= 3 * se["rx"] + 1e-3


def test_calibrate_prints_tables_and_the_verdict(capsys):
    code, out, err = run(capsys, "calibrate", JC_CAMPAIGN, "--instrument-sigma", "0.01")
    assert code == 0, err
    for text in ("kinverify calibrate", "identifiable:", "held:", "Rc: does not move",
                 "held-out error (leave-one-point-out", "the calibration helps", "L2"):
        assert text in out, text


def test_the_corrected_file_round_trips_and_records_its_provenance(capsys, tmp_path,
                                                                   monkeypatch):
    out = tmp_path / "corrected.toml"
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1765670400")  # 2025-12-14 00:00 UTC
    doc = run_json(capsys, "calibrate", FB_CAMPAIGN, "--device", FIVE_BAR,
                   "--instrument-sigma", "0.02", "--out", out)
    assert doc["out"] == str(out) and "+++ " in doc["diff"]
    device = kv.load_device(out)
    corrected = device.mechanism
    names = corrected.parameters.names
    for k, name in enumerate(names):  # each estimate to 1/20000 of its uncertainty
        p = doc["parameters"][name]
        assert abs(corrected.parameters.to_vector()[k] - p["estimate"]) <= (
            0.0 if p["fixed"] else 5e-5 * p["std_error"]), name
    record = device.calibration
    prov = record.as_table()
    assert prov["date"] == "2025-12-14" == record.date
    assert prov["campaign_sha256"] == hashlib.sha256(FB_CAMPAIGN.read_bytes()).hexdigest()
    assert prov["observations"] == 30 and prov["gain"] is True
    assert prov["holdout_rms_after_mm"] == pytest.approx(
        doc["validation"]["holdout"]["calibrated_rms"], rel=1e-5)
    assert set(prov["estimated"]) == {n for n, p in doc["parameters"].items() if not p["fixed"]}
    # typed once, as read: the estimates and their standard errors in the library's units
    assert set(record.estimated) == set(prov["estimated"]) and set(record.held) == set(
        prov["held"])
    for k, name in enumerate(record.estimated):
        p = doc["parameters"][name]
        assert record.estimates[name] == corrected.parameters[name].nominal
        assert record.std_errors[k] == pytest.approx(p["std_error"], rel=1e-5), name
    text = out.read_text()
    assert "l11 was 120 mm, now" in text and "+/-" in text
    # the whole file again: what was read is what is written (the calibration included)
    again = kv.device_file_text(device)
    assert kv.load_device(_write(tmp_path / "again.toml", again)).calibration == record
    assert "[calibration]" not in kv.device_file_text(corrected)   # the kinematics alone
    # every section of the input is kept
    for section in ("[mechanism]", "[geometry]", "[encoders]", "[stroke]", "[parameters]",
                    "[limits]", "[calibration]"):
        assert section in text, section
    # an existing output is not overwritten without --force
    code, _, err = run(capsys, "calibrate", FB_CAMPAIGN, "--device", FIVE_BAR,
                       "--instrument-sigma", "0.02", "--out", out)
    assert code == 2 and "exists" in err and err.count("\n") == 1


def _write(path, text):
    path.write_text(text)
    return path


def test_the_corrected_device_verifies_better_on_another_campaign(capsys, tmp_path):
    """The five-bar's corrected device, on the campaign the calibration did not use: its error
    after a best-fit frame falls from the nominal device's to the instrument's noise."""
    out = tmp_path / "corrected.toml"
    run_json(capsys, "calibrate", FB_CAMPAIGN, "--device", FIVE_BAR, "--instrument-sigma",
             "0.02", "--out", out, "--date", "2026-12-14")
    other = EXAMPLES / "five_bar_campaign.csv"
    before = run_json(capsys, "analyze", other, "--device", FIVE_BAR)
    after = run_json(capsys, "analyze", other, "--device", out)
    assert after["nominal_from"]["source"] == "device"
    assert after["nominal_from"]["planned_difference_mm"] > 0.3
    assert before["registration"]["residual"]["rms"] > 0.15
    assert after["registration"]["residual"]["rms"] < 0.05


def test_no_gain_refuses_the_file_unless_forced(capsys, tmp_path):
    out = tmp_path / "c.toml"
    code, stdout, err = run(capsys, "calibrate", "--out", out)  # the paper's five points
    # a result, not a bad input (issue 22, item 11): exit 1, one line, the verdict once
    assert code == 1 and not out.exists()
    assert err.count("\n") == 1 and "not written: no held-out gain" in err and "--force" in err
    assert "on a bound of 10 tolerances, where no estimate is trusted" in stdout
    assert stdout.count("where no estimate is trusted") == 1 and "verdict:" in stdout
    code, _, err = run(capsys, "calibrate", "--out", out, "--force", "--date", "2026-12-14")
    assert code == 0, err
    prov = kv.load_device(out).calibration.as_table()
    assert prov["gain"] is False and prov["inputs"] == "inverse kinematics of the nominal points"
    kept = run_json(capsys, "calibrate")["estimated"]
    assert prov["estimated"] == kept and len(prov["frame"]["rotation_deg"]) == 3


def test_export_refuses_a_calibration_that_did_not_converge(tmp_path):
    import dataclasses

    fb = kv.load_mechanism(FIVE_BAR)
    m = campaign(fb, fb, random_inputs(fb, 12, seed=1), noise=0.01, seed=1)
    cal = dataclasses.replace(calibrate(fb, m, instrument_sigma=0.01, validate=False),
                              status="not converged", message="max_nfev reached")
    with pytest.raises(CalibrationRefusedError, match="did not converge"):
        Export(cal, campaign=FB_CAMPAIGN, force=True)


@pytest.mark.parametrize(("date", "env", "expected"), [
    ("2026-01-31", {}, "2026-01-31"),
    (None, {"SOURCE_DATE_EPOCH": "0"}, "1970-01-01"),
    (None, {"SOURCE_DATE_EPOCH": "1765670400"}, "2025-12-14"),
])
def test_calibration_date(date, env, expected):
    assert calibration_date(date, env) == expected


@pytest.mark.parametrize(("date", "env"), [("31/01/2026", {}), (None, {"SOURCE_DATE_EPOCH":
                                                                          "yesterday"})])
def test_bad_dates_are_refused(date, env):
    with pytest.raises(InvalidInputError):
        calibration_date(date, env)


@pytest.mark.parametrize(("args", "message"), [
    (["--fix", "nope"], "nope"),
    (["--free", "R,zzz"], "zzz"),
    (["--instrument-sigma", "-1"], "Invalid value for '--instrument-sigma'"),
    (["--loss", "cauchy"], "cauchy"),
    (["--date", "2026-13-01", "--out", "X"], "YYYY-MM-DD"),
])
def test_bad_options_are_one_line(capsys, tmp_path, args, message):
    args = [str(tmp_path / "o.toml") if a == "X" else a for a in args]
    code, _, err = run(capsys, "calibrate", JC_CAMPAIGN, "--instrument-sigma", "0.01", *args)
    assert code == 2 and message in err and err.count("\n") == 1 and "Traceback" not in err


def test_a_file_that_is_not_utf8_is_one_line(capsys, tmp_path):
    bad = tmp_path / "latin1.csv"
    bad.write_bytes(JC_CAMPAIGN.read_bytes().replace(b"D-optimal", b"D-\xe9ptimal", 1))
    for args in (["calibrate", bad, "--instrument-sigma", "0.01"], ["analyze", bad],
                 ["verify", bad, "--out-dir", tmp_path / "r"],
                 ["calibrate", JC_CAMPAIGN, "--gauge", bad]):
        code, _, err = run(capsys, *args)
        assert code == 2 and "not UTF-8" in err and err.count("\n") == 1, args


def test_a_bad_date_is_refused_before_the_work(capsys):
    code, out, err = run(capsys, "calibrate", JC_CAMPAIGN, "--date", "soon")
    assert code == 2 and "YYYY-MM-DD" in err and out == ""


def test_a_device_file_with_a_bad_calibration_table_is_refused(tmp_path):
    text = kv.device_file_text(kv.load_mechanism(None)) + "\n[calibration]\ndate = { a = 1 }\n"
    with pytest.raises(kv.DeviceFileError, match=r"calibration\.date"):
        kv.load_mechanism(_write(tmp_path / "d.toml", text))


def test_new_parameter_values_drop_the_calibration_record_and_a_new_servo_keeps_it(tmp_path):
    text = kv.device_file_text(kv.load_mechanism(None)) + '\n[calibration]\ndate = "2026-12-14"\n'
    dev = kv.load_device(_write(tmp_path / "d.toml", text))
    assert dev.calibration.date == "2026-12-14"
    jc = dev.mechanism
    assert dev.with_mechanism(jc.replace(servo=None)).calibration == dev.calibration
    values = jc.parameters.to_vector()
    values[0] += 0.01
    assert dev.with_mechanism(jc.with_parameters(values)).calibration is None


# ------------------------------------------------------------------ optimal design
@pytest.mark.parametrize("criterion", ["D", "A", "E"])
def test_the_optimal_design_beats_random_postures(criterion):
    """The criterion of the chosen plan against 10 random plans of as many postures from the
    same candidates, for the same unknowns (the design's base set, scaled as it scales
    them)."""
    from kinverify.calibration import Problem, observations
    from kinverify.calibration.solver import scales_of

    fb = kv.load_mechanism(FIVE_BAR)
    d = design_calibration(fb, 20, criterion=criterion, instrument_sigma=0.01)
    q = d.plan.inputs
    assert len(q) == 20 and len({tuple(r) for r in q}) == 20
    free = [fb.parameters.index(n) for n in d.base[6:]]

    def criterion_of(inputs):
        m = campaign(fb, fb, inputs, noise=0.0, seed=0, rotation_deg=(0, 0, 0),
                     translation=(0, 0, 0))
        problem = Problem(fb, observations(m, fb), free)
        x = np.concatenate([np.zeros(6), fb.parameters.to_vector()[free]])
        j = problem.jacobian(x) * scales_of(problem)
        info = j.T @ j
        if criterion == "D":
            return float(np.linalg.slogdet(info)[1])
        if criterion == "A":
            return -float(np.trace(np.linalg.inv(info)))
        return float(np.linalg.eigvalsh(info)[0])

    pool, _ = candidate_postures(fb, 2000)
    rng = np.random.default_rng(0)
    best = criterion_of(q)
    assert all(best > criterion_of(pool[rng.choice(len(pool), 20, replace=False)])
               for _ in range(10))


def test_the_design_predicts_the_calibrations_standard_errors(tmp_path):
    """Predicted sigmas against those of calibrating the plan measured with that noise."""
    fb = kv.load_mechanism(FIVE_BAR)
    d = design_calibration(fb, 25, instrument_sigma=0.02, rng=np.random.default_rng(1))
    true = fb.with_parameters(fb.parameters.to_vector() + np.r_[0, 0, 0.1, 0, 0.2, -0.1,
                                                                  0.15, -0.2, 1e-3, -1e-3])
    m = campaign(fb, true, d.plan.inputs, noise=0.02, seed=3)
    held = tuple(n for n in d.held if n not in fb.calibration_gauge())
    cal = calibrate(fb, m, instrument_sigma=0.02, loss="linear", fix=held)
    assert set(cal.estimated) == set(d.predicted_sigma)
    for name, predicted in d.predicted_sigma.items():
        assert cal.parameters[name].std_error == pytest.approx(predicted, rel=0.35), name
    assert cal.validation.holdout.calibrated_rms == pytest.approx(d.predicted_holdout_rms,
                                                                  rel=0.35)


def test_the_plan_file_is_ready_to_measure(tmp_path):
    jc = kv.load_mechanism(None)
    d = design_calibration(jc, 12, criterion="A", instrument_sigma=0.01, candidates=400)
    path = write_plan(d.plan, tmp_path / "plan.csv", measured=d.plan.nominal)
    assert "A-optimal calibration design, 12 postures" in path.read_text()
    m = load_measurements(path, inputs=jc.inputs)
    assert (m.inputs == np.rint(m.inputs)).all()              # whole counts
    placed, ok = jc.forward(m.inputs)
    assert ok.all()
    assert jc.embed(placed - jc.frame_origin("home")) == pytest.approx(m.nominal, abs=6e-5)


def test_design_optimal_from_the_command_line(capsys, tmp_path):
    doc = run_json(capsys, "design", "--optimal", "14", "--criterion", "E", "--device",
                   FIVE_BAR, "--out", tmp_path / "p.csv", "--seed", "4")
    assert doc["postures"] == 14 and doc["criterion"] == "E" and doc["seed"] == 4
    assert set(doc["predicted_sigma"]) == {"a2x", "l11", "l12", "l21", "l22", "q1_offset",
                                           "q2_offset"}
    code, _, err = run(capsys, "design", "--optimal", "3", "--out", tmp_path / "q.csv")
    assert code == 2 and "ask for at least" in err


def test_design_honours_free_as_calibrate_does():
    jc = kv.load_mechanism(None)
    d = design_calibration(jc, 30, free=("kappa1",))
    assert "kappa1" in d.predicted_sigma and "kappa1" not in d.held
    assert "R1" in d.held  # exactly confounded with kappa1: the other one of the pair goes


# ------------------------------------------------------------------ the device's prediction
def test_the_prediction_says_which_nominal_is_used():
    fb = kv.load_mechanism(FIVE_BAR)
    m = load_measurements(FB_CAMPAIGN, inputs=fb.inputs)
    p = predicted_campaign(m, fb)
    assert p.source == "device" and p.planned_difference < 1e-4
    import dataclasses
    bare = dataclasses.replace(m, inputs=None, input_names=())
    assert predicted_campaign(bare, fb).source == "file"
    inputs = m.inputs.copy()
    inputs[3] = [math.radians(250.0), 0.0]
    with pytest.raises(DatasetError, match="cannot be taken"):
        predicted_campaign(dataclasses.replace(m, inputs=inputs), fb)


def test_verify_reports_the_prediction(capsys, tmp_path):
    doc = run_json(capsys, "verify", FB_CAMPAIGN, "--device", FIVE_BAR, "--out-dir", tmp_path / "r")
    results = (tmp_path / "r" / "results.json").read_text()
    assert '"source": "device"' in results and doc["summary"]["mean_error"] > 0
    html = (tmp_path / "r" / "report.html").read_text()
    assert "Nominal points: the device&#39;s prediction from the commanded inputs" in html


def test_verify_calibrate_adds_the_calibration_section(capsys, tmp_path):
    out = tmp_path / "r"
    doc = run_json(capsys, "verify", JC_CAMPAIGN, "--calibrate", "--instrument-sigma", "0.01",
                   "--out-dir", out)
    assert doc["calibration"]["gain"] is True and "L2" in doc["calibration"]["estimated"]
    import json

    results = json.loads((out / "results.json").read_text())
    cal = results["calibration"]
    assert cal["parameters"]["L2"]["display"]["unit"] == "mm"
    assert cal["validation"]["holdout"]["method"] == "leave-one-point-out"
    for name in ("calibration_correlation", "calibration_singular_values",
                 "calibration_points"):
        assert (out / "figures" / f"{name}.png").exists(), name
        assert results["figures"][name] == f"figures/{name}.png"
    html = (out / "report.html").read_text()
    for text in ('<section id="calibration">', "Held at the nominal values", "Rc</strong>",
                 "Held-out comparison", "leave-one-point-out, 36 folds"):
        assert text in html, text
    # without --calibrate: no section, and its options are refused alone
    code, _, err = run(capsys, "verify", JC_CAMPAIGN, "--fix", "R", "--out-dir", tmp_path / "s")
    assert code == 2 and "need --calibrate" in err


def test_an_angle_parameter_is_shown_in_degrees_in_the_report(capsys, tmp_path):
    import json

    run_json(capsys, "verify", FB_CAMPAIGN, "--device", FIVE_BAR, "--calibrate",
             "--instrument-sigma", "0.02", "--out-dir", tmp_path / "r")
    results = json.loads((tmp_path / "r" / "results.json").read_text())
    p = results["calibration"]["parameters"]["q2_offset"]
    assert p["display"]["unit"] == "deg"
    assert p["display"]["estimate"] == pytest.approx(math.degrees(p["estimate"]))


def test_nothing_estimated_prints_and_reports_one_model_not_a_pair(capsys, tmp_path):
    everything = ",".join(kv.load_mechanism(None).parameters.names)
    code, out, err = run(capsys, "calibrate", JC_CAMPAIGN, "--instrument-sigma", "0.01",
                         "--fix", everything)
    assert code == 0, err
    lines = [line for line in out.splitlines() if "error" in line and "rms" in line]
    assert lines and all("->" not in line for line in lines), lines
    assert "nothing estimated" in out
    code, _, err = run(capsys, "verify", JC_CAMPAIGN, "--calibrate", "--instrument-sigma",
                       "0.01", "--fix", everything, "--out-dir", tmp_path / "r")
    assert code == 0, err
    page = (tmp_path / "r" / "report.html").read_text()
    assert "Nothing estimated: the nominal device with its best-fit frame" in page
    for pair in ("rms, calibrated", "nominal → calibrated", "before and after the calibration",
                 "The calibrated parameters", "calibrated on the other points"):
        assert pair not in page, pair


@pytest.mark.parametrize("args", [
    ("calibrate", JC_CAMPAIGN, "--instrument-sigma", "0.01"),
    ("calibrate",),
    ("analyze",),
    ("gauge",),
    ("uncertainty", "--at", "0,300"),
    ("design", "--optimal", "12", "--instrument-sigma", "0.01"),
    ("device",),
    ("plan", "--out", "-"),
    ("analyze", JC_CAMPAIGN),
])
def test_every_commands_terminal_has_one_typography(capsys, args):
    """The terminal writes what the report writes (→, ±, α, A², "99 %"), tables included."""
    from typography import ascii_forms
    code, out, err = run(capsys, *args)
    assert code in (0, 2), err
    assert ascii_forms(out) == [], ascii_forms(out)[:3]


def test_calibrate_writes_each_estimate_to_the_digits_its_uncertainty_deserves(capsys):
    """GUM 7.2.6: the standard uncertainty with two significant digits, the estimate and its
    change to the same decimal (the JSON keeps every digit)."""
    code, out, err = run(capsys, "calibrate", JC_CAMPAIGN, "--instrument-sigma", "0.01")
    assert code == 0, err
    doc = run_json(capsys, "calibrate", JC_CAMPAIGN, "--instrument-sigma", "0.01")
    for name in doc["estimated"]:
        row = next(line for line in out.splitlines() if line.startswith(f"│ {name} "))
        cells = [c.strip() for c in row.strip("│").split("│")]
        estimate, change, u = cells[3], cells[4], cells[5]
        digits = u.replace("-", "").replace(".", "").lstrip("0")
        assert len(digits) == 2, (name, u)
        decimals = len(u.split(".")[1]) if "." in u else 0
        for shown in (estimate, change):
            assert (len(shown.split(".")[1]) if "." in shown else 0) == decimals, (name, row)
        p = doc["parameters"][name]
        assert float(estimate) == pytest.approx(p["estimate"], abs=0.51 * 10**-decimals)
