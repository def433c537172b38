"""Every command that needs a model, on the five-bar's device file: inputs and outputs by name,
the same JSON keys as the joint cutter's (inputs, position, valid), plans, setpoints, and the
whole verification report of the shipped five-bar campaign."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import kinverify as kv
from clitools import run, run_json
from kinverify.campaign.files import load_measurements

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
DEVICE = EXAMPLES / "five_bar.toml"
CAMPAIGN = EXAMPLES / "five_bar_campaign.csv"
H = math.sqrt(150.0**2 - 50.0**2)


def test_the_examples_are_what_their_script_writes(tmp_path):
    subprocess.run([sys.executable, str(EXAMPLES / "make_five_bar_example.py"), "--out",
                    str(tmp_path)], check=True, capture_output=True)
    for name in ("five_bar.toml", "five_bar_campaign.csv"):
        assert (tmp_path / name).read_bytes() == (EXAMPLES / name).read_bytes(), name


def test_device_shows_the_five_bar(capsys):
    doc = run_json(capsys, "device", "--device", DEVICE)
    assert doc["kind"] == "five_bar" and doc["working_mode"] == 1
    assert doc["leg_modes"] == [1, -1] and doc["stroke_deg"] == [[-10.0, 190.0]] * 2
    assert doc["parameters"]["l21"]["nominal"] == 150.0
    assert doc["parameters"]["q1_offset"]["display_tolerance"] == pytest.approx(0.05)
    assert doc["workspace_area_mm2"] > 50_000
    code, out, _ = run(capsys, "device", "--device", DEVICE)
    assert code == 0 and "working mode" in out and "five-bar" in out and "0.05 " in out


def test_fk_and_ik_by_name(capsys):
    doc = run_json(capsys, "fk", "--device", DEVICE, "--q1", "90", "--q2", "90")
    assert doc["valid"] is True and doc["kind"] == "five_bar"
    assert doc["inputs"] == {"q1_deg": 90.0, "q2_deg": 90.0}
    assert doc["position"] == pytest.approx({"x": 50.0, "y": 120.0 + H}, abs=1e-9)
    assert doc["details"]["singularity_distance"] == pytest.approx(1 / 3, rel=1e-9)
    back = run_json(capsys, "ik", "--device", DEVICE, "--x", "50", "--y", str(120.0 + H))
    assert back["inputs"] == pytest.approx({"q1_deg": 90.0, "q2_deg": 90.0}, abs=1e-9)
    assert back["position"] == pytest.approx(doc["position"], abs=1e-12)


def test_the_joint_cutter_json_has_the_same_keys(capsys):
    doc = run_json(capsys, "fk", "--e1", "8620", "--e2", "5413")
    assert doc["valid"] is True and doc["kind"] == "joint_cutter"
    assert doc["inputs"] == {"e1": 8620.0, "e2": 5413.0}
    assert doc["position"] == pytest.approx({"x": doc["c_device"][0], "z": doc["c_device"][1]})
    assert doc["position_frames"]["home"] == pytest.approx({"x": doc["c_home"][0],
                                                            "z": doc["c_home"][1]})


@pytest.mark.parametrize(("args", "message"), [
    (["ik", "--x", "50", "--z", "200"], "places a point in its x-y plane: give --x --y"),
    (["ik", "--x", "50", "--y", "200", "--point", "E"], "--point E is the joint cutter's"),
    (["ik", "--x", "500", "--y", "0"], "out of reach of leg 1: |A1P| = 500.0000 mm"),
    (["ik", "--x", "50", "--y", "200", "--frame", "home"], "frame must be one of device"),
    (["fk", "--e1", "1", "--e2", "2"], "takes --q1 X --q2 X; got --e1 --e2"),
    (["fk", "--q1", "-20", "--q2", "90"], "needs q1 = -20.0000 deg, below its stroke"),
    (["fk", "--q1", "inf", "--q2", "90"], "inputs must be finite, got (inf, 90.0) deg"),
    # an angle the inverse knows modulo 360 deg is measured to the nearer limit
    (["ik", "--x", "237.79", "--y", "127.87"], "needs q2 = -10.0021 deg, below its stroke "
                                                "[-10, 190] deg by 0.0021 deg"),
    (["plan", "--out", "sp.csv"], "give a PATH: the embedded joint-cut template is the joint"),
    (["simulate", str(EXAMPLES / "five_bar_path.toml")], "is a five_bar device file"),
])
def test_errors_are_one_line(capsys, tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *args, "--device", DEVICE)
    assert code == 2 and err.count("\n") == 1 and message in err


def test_workspace_figure(capsys, tmp_path):
    doc = run_json(capsys, "workspace", "--device", DEVICE, "--out", tmp_path / "ws.png")
    assert (tmp_path / "ws.png").read_bytes()[:4] == b"\x89PNG"
    assert doc["kind"] == "five_bar" and doc["condition_inputs"]["min"] >= 1.0
    assert "working mode +1" in doc["limited_by"]


def test_design_commands_angles_in_degrees(capsys, tmp_path):
    out = tmp_path / "plan.csv"
    doc = run_json(capsys, "design", "--device", DEVICE, "--out", out, "--seed", "4",
                   "--replicates", "3", "--center", "2")
    assert doc["frame"] == "device" and set(doc) >= {"x_levels", "y_levels"}
    assert "q1,q2" in out.read_text().splitlines()[2]
    fb = kv.load_mechanism(DEVICE)
    text = out.read_text().replace(",,,,device", ",0,0,0,device")  # measured cells filled in
    out.write_text(text)
    m = load_measurements(out, inputs=fb.inputs)
    assert m.input_names == ("q1", "q2") and len(m) == 14
    placed, ok = fb.forward(m.inputs)  # the nominal is the FK of the commanded angles
    assert ok.all()
    np.testing.assert_allclose(placed, m.nominal[:, :2], atol=6e-5)
    assert np.all(np.abs(np.degrees(m.inputs) * 1000 - np.round(np.degrees(m.inputs) * 1000))
                  < 1e-6)  # on the 0.001 deg command resolution
    levels = run_json(capsys, "design", "--device", DEVICE, "--out", out, "--force",
                      "--x-levels", "0,100", "--y-levels", "150,200")
    assert levels["x_levels"] == [0.0, 100.0] and levels["y_levels"] == [150.0, 200.0]


def test_plan_a_five_bar_path(capsys, tmp_path):
    out = tmp_path / "sp.csv"
    doc = run_json(capsys, "plan", EXAMPLES / "five_bar_path.toml", "--device", DEVICE, "--out",
                   out)
    assert doc["speed_unit"] == "deg/s" and doc["limits_checked"] is True
    assert doc["corners"] == 0 and doc["samples"] > 1000
    lines = out.read_text().splitlines()
    assert lines[0] == "t,x,y,q1,q2"
    data = np.array([[float(c) for c in line.split(",")] for line in lines[1:]])
    fb = kv.load_mechanism(DEVICE)
    placed, ok = fb.forward(data[:, 3:5])  # the commanded angles put P on the path
    assert ok.all()
    assert np.abs(placed - data[:, 1:3]).max() < 0.01  # within the 0.001 deg resolution
    assert data[:, 2].min() == pytest.approx(150.0, abs=1e-6)
    assert data[:, 1].max() == pytest.approx(125.0, abs=1e-3)  # the arc's far side


def test_verify_the_five_bar_campaign(capsys, tmp_path):
    out = tmp_path / "report"
    code, _, err = run(capsys, "verify", CAMPAIGN, "--device", DEVICE, "--out-dir", out)
    assert code == 0, err
    doc = json.loads((out / "results.json").read_text())
    assert doc["device"]["kind"] == "five_bar" and doc["analysis"]["n"] == 25
    assert set(doc["figures"]) == {"workspace", "error_order", "normal_probability",
                                   "residual_plots", "error_vectors", "point_spread",
                                   "effects", "effects_pareto", "effects_normal",
                                   "error_map", "uncertainty_map",
                                   "uncertainty_budget", "uncertainty_ellipses"}
    cmd = doc["commands"]
    assert cmd["frame"] == "device" and [c["name"] for c in cmd["inputs"]] == ["q1", "q2"]
    assert all(p["reachable"] for p in cmd["points"])
    fb = kv.load_mechanism(DEVICE)
    m = load_measurements(CAMPAIGN, inputs=fb.inputs)
    first = {p: m.inputs[m.point.index(p)] for p in m.points}
    for p in cmd["points"]:  # the IK of each nominal point gives back the commanded angles
        assert [p["inputs"]["q1"], p["inputs"]["q2"]] == pytest.approx(
            np.degrees(first[p["point"]]).tolist(), abs=1e-3)
    html = (out / "report.html").read_text()
    assert "five-bar" in html and "l21" in html and "q1 (deg)" in html
    # the campaign's truth (its script's constants): the frame's out-of-plane part, which no
    # parameter of a planar mechanism can mimic, is what the registration finds
    script = _example_script()
    reg = doc["analysis"]["registration"]
    truth = dict(zip(("rx", "ry"), script.FRAME_ROTATION_DEG[:2], strict=True))
    truth["tz"] = script.FRAME_TRANSLATION_MM[2]
    found = {"rx": reg["rotation_deg"][0], "ry": reg["rotation_deg"][1],
             "tz": reg["translation"][2]}
    for dof, value in truth.items():
        assert abs(found[dof] - value) < 3 * reg["standard_errors"][dof], dof
    assert doc["summary"]["frame_share"] > 0.9


def _example_script():
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_five_bar_example",
                                                  EXAMPLES / "make_five_bar_example.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
