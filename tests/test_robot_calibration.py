"""A robot calibrated from its sessions (issue 24, items 4-6): FIGAROH's static-posture files
imported, the models registration / offsets / full / significant / auto, other sessions
predicted with the training estimate by posture group, and the corrected URDF written back;
on FIGAROH's real TIAGo sessions and on a simulated arm of known truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import kinverify as kv
from clitools import run, run_json
from kinverify.calibration.models import expand_names, model_parameters
from kinverify.calibration.sessions import GROUPS, posture_groups, session_errors
from kinverify.errors import InvalidInputError
from kinverify.mechanism import Coordinate
from kinverify.testing import CHECK_NAMES, mechanism_checks
from urdf_text import urdf_of

pytest.importorskip("pinocchio", reason="URDF robots need pinocchio (kinverify[urdf])")

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real" / "tiago"
CHAIN = REAL / "tiago48_schunk_chain_to_arm7.json"
TRAINING = REAL / "qualisys_2021-11-30_static_postures.csv"
VALIDATION = REAL / "qualisys_2021-11-26_static_postures.csv"
README = " ".join((Path(__file__).resolve().parent.parent / "README.md").read_text(
    encoding="utf-8").split())
needs_tiago = pytest.mark.skipif(not CHAIN.exists(), reason=f"the TIAGo sessions (FIGAROH's, "
                                                           f"Apache-2.0) are not at {REAL}")


# ------------------------------------------------------------------ the parts
def test_glob_patterns_name_parameters_and_a_pattern_matching_none_is_refused():
    names = ("base.x", "j1.offset", "j1.dx", "j2.offset", "marker.T.x")
    assert expand_names(names, ["*.offset", "marker.*", "j1.dx"], "free") == (
        "j1.offset", "j2.offset", "marker.T.x", "j1.dx")
    assert expand_names(names, ["j?.d*"], "fix") == ("j1.dx",)
    with pytest.raises(InvalidInputError, match="'arm_\\*' matches no parameter"):
        expand_names(names, ["arm_*"], "fix")


def test_posture_groups_follow_the_thresholds_in_si_units():
    inputs = (Coordinate("a", "rad"), Coordinate("t", "mm"))
    training = np.array([[0.0, 0.0], [1.0, 100.0]])
    postures = np.array([
        [0.009, 9.0],       # within 0.01 rad and 0.01 m of the first: repeated
        [0.5, 50.0],        # inside the range, near none: new
        [1.04, 100.0],      # beyond the range by less than 0.05: new
        [1.06, 100.0],      # beyond by more: out of range
        [0.5, 151.0],       # the prismatic joint beyond by 51 mm > 0.05 m: out of range
        [1.011, 100.0],     # 0.011 from the second: not repeated (new, within the margin)
    ])
    assert posture_groups(training, postures, inputs).tolist() == [
        GROUPS[0], GROUPS[1], GROUPS[1], GROUPS[2], GROUPS[2], GROUPS[1]]


# ------------------------------------------------------------------ a simulated arm
def _arm_table() -> dict:
    lim = {"lower": -2.8, "upper": 2.8}
    joint = {"type": "revolute", "axis": [0, 0, 1], "limit": lim}
    return {"root_link": "base", "tip_link": "l3", "joints": [
        dict(joint, name="j1", parent="base", child="l1", origin_xyz=[0, 0, 0.3],
             origin_rpy=[0, 0, 0]),
        dict(joint, name="j2", parent="l1", child="l2", origin_xyz=[0.05, 0, 0.1],
             origin_rpy=[1.5707963267948966, 0, 0]),
        dict(joint, name="j3", parent="l2", child="l3", origin_xyz=[0.4, 0, 0],
             origin_rpy=[0, 0, 0])]}


def _arm_files(tmp_path: Path, markers: str) -> Path:
    (tmp_path / "arm.urdf").write_text(urdf_of(_arm_table(), "arm"), encoding="utf-8")
    device = tmp_path / "arm.toml"
    device.write_text(f'name = "arm"\n[mechanism]\nkind = "urdf"\nurdf = "arm.urdf"\n'
                      f'base = "base"\ntip = "l3"\n[markers]\n{markers}\n', encoding="utf-8")
    return device


def _session(path: Path, robot, truth, q: np.ndarray, rng, sigma: float = 0.01) -> None:
    """A session of postures of the true robot, in an instrument frame turned about z by 0.3
    rad and moved by (100, -50, 20) mm, with noise (several markers: a row per marker)."""
    rot = np.array([[np.cos(0.3), -np.sin(0.3), 0], [np.sin(0.3), np.cos(0.3), 0], [0, 0, 1]])
    names = [c.name for c in robot.inputs if c.name != "marker"]
    lines = [",".join([*names, *(["marker"] if len(robot.marker_names) > 1 else []),
                       "measured_x", "measured_y", "measured_z"])]
    for posture in q:
        for k, m in enumerate(robot.marker_names):
            full = np.append(posture, k) if len(robot.marker_names) > 1 else posture
            p, ok = truth.forward(full)
            assert ok
            seen = rot @ p + np.array([100.0, -50.0, 20.0]) + rng.normal(0, sigma, 3)
            cells = [repr(float(np.degrees(v))) for v in posture]
            if len(robot.marker_names) > 1:
                cells.append(m)
            lines.append(",".join([*cells, *(repr(float(v)) for v in seen)]))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def test_a_simulated_arm_of_two_markers_is_calibrated_to_its_truth(tmp_path, capsys):
    device = _arm_files(tmp_path, "A = [10.0, 0.0, 5.0]\nB = [0.0, 30.0, 0.0]")
    robot = kv.load_device(device).mechanism
    names = robot.parameters.names
    truth_values = robot.parameters.to_vector()
    truth_values[names.index("j2.offset")] = 0.004
    truth_values[names.index("j3.dx")] = 0.8
    truth_values[names.index("marker.A.x")] = 11.5
    truth_values[names.index("marker.B.y")] = 28.0
    truth = robot.with_parameters(truth_values)
    rng = np.random.default_rng(5)
    q = rng.uniform(-2.5, 2.5, (40, 3))
    _session(tmp_path / "train.csv", robot, truth, q, rng)
    _session(tmp_path / "hold.csv", robot, truth, rng.uniform(-2.5, 2.5, (15, 3)), rng)
    doc = run_json(capsys, "calibrate", tmp_path / "train.csv", "--device", device,
                   "--model", "full", "--instrument-sigma", "0.01", "--holdout",
                   tmp_path / "hold.csv", "--folds", "0")
    p = doc["parameters"]
    assert p["marker.B.y"]["estimate"] == pytest.approx(28.0, abs=5 * p["marker.B.y"]
                                                        ["std_error"] + 1e-3)
    # the hold-out session is predicted by the calibrated arm to the noise, not by the nominal
    s = doc["validation"]["sessions"][0]
    assert s["role"] == "holdout" and s["n"] == 30
    assert s["calibrated_rms"] < 0.05 < 1.0 < s["nominal_rms"]
    # the observations with the marker column: every posture twice, once per marker
    m = kv.load_measurements(tmp_path / "train.csv", device=device)
    assert len(m) == 80 and m.point[:2] == ("P1.A", "P1.B")
    assert set(m.inputs[:, -1]) == {0.0, 1.0}


def test_each_model_names_what_it_estimates(tmp_path):
    robot = kv.load_device(_arm_files(tmp_path, "A = [10.0, 0.0, 5.0]")).mechanism
    markers = ("marker.A.x", "marker.A.y", "marker.A.z")
    offsets = ("j1.offset", "j2.offset", "j3.offset")
    assert model_parameters(robot, "registration") == (markers, markers)
    free, candidates = model_parameters(robot, "offsets")
    assert set(free) == set(candidates) == {*markers, *offsets}
    free, candidates = model_parameters(robot, "full")
    assert free == candidates and len(free) == 3 * 7 + 3     # no base frame: the gauge's
    assert not any(n.startswith("base.") for n in free)
    free, candidates = model_parameters(robot, "significant")
    assert free == markers and set(candidates) == set(model_parameters(robot, "full")[1])
    with pytest.raises(InvalidInputError, match="model must be one of"):
        model_parameters(robot, "everything")


def test_session_errors_are_the_frame_applied_to_the_calibrated_forward(tmp_path):
    device = _arm_files(tmp_path, "A = [10.0, 0.0, 5.0]")
    robot = kv.load_device(device).mechanism
    rng = np.random.default_rng(2)
    _session(tmp_path / "s.csv", robot, robot, rng.uniform(-2, 2, (20, 3)), rng, sigma=0.2)
    m = kv.load_measurements(tmp_path / "s.csv", device=device)
    cal = kv.calibrate(m, device, instrument_sigma=0.2, fix=("*",), free=("marker.*",))
    f = cal.frame
    c, s = np.cos(np.radians(f["rotation_deg"])), np.sin(np.radians(f["rotation_deg"]))
    rx = np.array([[1, 0, 0], [0, c[0], -s[0]], [0, s[0], c[0]]])
    ry = np.array([[c[1], 0, s[1]], [0, 1, 0], [-s[1], 0, c[1]]])
    rz = np.array([[c[2], -s[2], 0], [s[2], c[2], 0], [0, 0, 1]])
    p, _ = cal.calibrated.forward(m.inputs)
    direct = np.linalg.norm(m.measured - (p @ (rz @ ry @ rx).T + f["translation"]), axis=1)
    np.testing.assert_allclose(session_errors(cal, m), direct, atol=1e-9)
    assert np.sqrt(np.mean(direct ** 2)) == pytest.approx(0.2 * np.sqrt(3), rel=0.35)



# ------------------------------------------------------------------ the real TIAGo
@pytest.fixture(scope="module")
def tiago(tmp_path_factory) -> dict[str, Path]:
    if not CHAIN.exists():
        pytest.skip(f"the TIAGo sessions (FIGAROH's, Apache-2.0) are not at {REAL}")
    folder = tmp_path_factory.mktemp("tiago")
    table = json.loads(CHAIN.read_text())
    (folder / "tiago.urdf").write_text(urdf_of(table, "tiago"), encoding="utf-8")
    device = folder / "tiago.toml"
    device.write_text('name = "TIAGo"\n[mechanism]\nkind = "urdf"\nurdf = "tiago.urdf"\n'
                      'base = "base_footprint"\ntip = "arm_7_link"\n[markers]\n'
                      'BL = [0.0, 0.0, 0.0]\n', encoding="utf-8")
    files = {"device": device, "train": folder / "train.csv", "val": folder / "val.csv"}
    for key, source in (("train", TRAINING), ("val", VALIDATION)):
        from kinverify.cli import main

        assert main(["import", "figaroh", str(source), "--device", str(device), "--out",
                     str(files[key])]) == 0
    return files


@needs_tiago
def test_figarohs_files_import_with_their_units_changed_and_said(tiago, capsys):
    text = tiago["train"].read_text()
    assert "# torso_lift_joint <- torso_lift_joint x 1000 (m -> mm)" in text
    assert "# left out: x2, y2, z2" in text and "b6c0051e20c6a077a6d2" in text
    m = kv.load_measurements(tiago["train"], device=tiago["device"])
    raw = np.genfromtxt(TRAINING, delimiter=",", names=True)
    np.testing.assert_allclose(m.inputs[:, 0], 1000 * raw["torso_lift_joint"], rtol=1e-15)
    np.testing.assert_allclose(m.inputs[:, 5], raw["arm_5_joint"], rtol=1e-14)
    np.testing.assert_allclose(m.measured, 1000 * np.column_stack([raw["x1"], raw["y1"],
                                                                   raw["z1"]]), rtol=1e-15)
    doc = run_json(capsys, "import", "figaroh", VALIDATION, "--device", tiago["device"],
                   "--out", tiago["val"].with_name("again.csv"))
    assert doc["rows"] == 62 and doc["taken"]["measured_x"] == "x1 x 1000 (m -> mm)"
    assert tiago["val"].with_name("again.csv").read_bytes() == tiago["val"].read_bytes()


@needs_tiago
@pytest.mark.parametrize(("model", "train", "val"), [("registration", 3.37, 4.87),
                                                     ("offsets", 2.88, 4.23)])
def test_figarohs_published_errors_from_the_command_line(tiago, capsys, model, train, val):
    doc = run_json(capsys, "calibrate", tiago["train"], "--device", tiago["device"],
                   "--model", model, "--validate", tiago["val"], "--loss", "linear",
                   "--instrument-sigma", "0.3", "--folds", "0")
    s = doc["validation"]["sessions"][0]
    assert (s["role"], s["n"]) == ("validate", 62)
    assert s["nominal_rms"] == pytest.approx(4.87, abs=0.05)   # registration alone
    assert s["calibrated_rms"] == pytest.approx(val, abs=0.05)
    assert doc["residuals"]["after"]["rms"] == pytest.approx(train, abs=0.05)
    groups = {g: v["n"] for g, v in s["groups"].items()}
    assert groups == {"repeated": 37, "new": 16, "out of range": 9}
    if model == "offsets":
        arm5 = doc["parameters"]["arm_5_joint.offset"]
        assert 1000 * arm5["estimate"] == pytest.approx(-49.8, abs=0.5)
        assert 1000 * arm5["std_error"] == pytest.approx(10.1, abs=0.5)
        held = doc["parameters"]["torso_lift_joint.offset"]
        assert held["fixed"] and "tz" in held["reason"]    # the frame absorbs it


@needs_tiago
def test_auto_chooses_without_looking_at_a_holdout_session(tiago, capsys):
    base = ("calibrate", tiago["train"], "--device", tiago["device"], "--model", "auto",
            "--loss", "linear", "--instrument-sigma", "0.3")
    alone = run_json(capsys, *base)
    held = run_json(capsys, *base, "--holdout", tiago["val"])
    assert alone["model"]["by"] == "the training session's k-fold held-out points"
    folds_width = alone["model"]["prior_width"]
    assert held["model"]["model"] == alone["model"]["model"]
    assert held["model"]["scores"] == alone["model"]["scores"]
    assert held["validation"]["sessions"][0]["role"] == "holdout"
    chosen = alone["model"]["model"]
    assert alone["model"]["scores"][chosen] == min(alone["model"]["scores"].values())
    # the figures the README states
    val = held["validation"]["sessions"][0]["calibrated_rms"]
    se = held["validation"]["sessions"][0]["calibrated_rms_se"]
    assert f"│ val.csv │ holdout │ all │ 62 │ 4.875 │ {val:.3f} │ {se:.2f} │" in README
    assert f"{val:.3f} mm on the validation session" in README
    assert held["model"]["why"] in README
    validated = run_json(capsys, *base, "--validate", tiago["val"])
    assert validated["model"]["by"].startswith("the validation session")
    scores = validated["model"]["scores"]
    assert validated["validation"]["sessions"][0]["calibrated_rms"] == pytest.approx(
        min(scores.values()))
    on_validation = validated["model"]["prior_widths"][f"{folds_width:g}"]
    assert f"they prefer {folds_width:g}, which gives {on_validation:.3f} mm" in README


@needs_tiago
def test_auto_on_the_validation_session_does_better_than_figarohs_full_model(tiago, capsys):
    doc = run_json(capsys, "calibrate", tiago["train"], "--device", tiago["device"],
                   "--model", "auto", "--validate", tiago["val"], "--loss", "linear",
                   "--instrument-sigma", "0.3", "--folds", "0")
    s = doc["validation"]["sessions"][0]
    model = doc["model"]
    assert model["model"] == "regularised" and s["role"] == "validate"
    # FIGAROH's full model (its 31 identifiable parameters) gives 3.07 mm on this session
    assert s["calibrated_rms"] < 3.07
    assert s["calibrated_rms"] == pytest.approx(min(model["scores"].values()), rel=1e-12)
    # the width is a true minimum of the path, not one of its ends (offsets-like or full-like)
    widths = {float(k): v for k, v in model["prior_widths"].items()}
    assert min(widths) < model["prior_width"] < max(widths)
    assert widths[model["prior_width"]] < min(widths[min(widths)], widths[max(widths)]) - 0.5
    # shrunk between the offsets model (2.88 mm in training, FIGAROH's too) and the full one
    assert 1.6 < doc["residuals"]["after"]["rms"] < 2.8
    assert doc["prior"] and not any(n.startswith("marker.") or n.endswith(".offset")
                                    for n in doc["prior"])
    assert doc["baseline"] == "the offsets model"
    assert f"{s['calibrated_rms']:.3f} mm on the validation session" in README
    assert f"a regularised model: {s['calibrated_rms']:.3f} mm against 3.07" in README
    assert model["why"].replace(str(tiago["val"]), "robot/val.csv") in README
    assert (f"{widths[1]:.3f} mm (width 1" in README and f"{widths[200]:.3f} mm (width 200"
            in README and f"known to {s['calibrated_rms_se']:.2f} mm" in README)
    out = s["groups"]["out of range"]["calibrated_rms"]
    assert f"out of range: {out:.3f} mm" in README


@needs_tiago
def test_the_corrected_urdf_read_back_is_the_calibration(tiago, capsys, tmp_path):
    out = tmp_path / "corrected.toml"
    code, stdout, err = run(capsys, "calibrate", tiago["train"], "--device", tiago["device"],
                            "--model", "offsets", "--validate", tiago["val"], "--loss",
                            "linear", "--instrument-sigma", "0.3", "--out", out,
                            "--date", "2026-12-25")
    assert code == 0, err
    assert "the validation session" in stdout and "proves the gain" in stdout
    urdf = tmp_path / "corrected.urdf"
    assert f"wrote {out} and {urdf}" in " ".join(stdout.split())
    text = urdf.read_text()
    assert "arm_5_joint.offset" in text and "-49.8" in text and "val.csv" in text
    corrected = kv.load_device(out).mechanism
    evidence = kv.load_device(out).calibration.get("evidence")
    assert any("proves the gain" in e for e in evidence), evidence
    assert any(e.startswith("validate ") and "4.229 mm" in e for e in evidence), evidence
    original = kv.load_device(tiago["device"]).mechanism
    assert corrected.markers["BL"] != original.markers["BL"]
    assert all(v == 0 for n, v in zip(corrected.parameters.names,
                                      corrected.parameters.to_vector(), strict=True)
               if not n.startswith("marker."))
    # read back, the corrected URDF and markers are the calibration (as the file rounds it)
    from kinverify.calibration.export import Export, rounded_parameters
    from kinverify.calibration.models import calibrate_sessions

    m = kv.load_measurements(tiago["train"], device=tiago["device"])
    done = calibrate_sessions(original, m, model="offsets", loss="linear",
                              instrument_sigma=0.3, folds=0)
    again = Export(done.calibration, campaign=tiago["train"], out=str(tmp_path / "lib.toml"),
                   force=True, date="2026-12-25")
    again.write(tmp_path / "lib.toml")
    calibrated = original.with_parameters(rounded_parameters(done.calibration))
    rng = np.random.default_rng(4)
    b = original.input_bounds
    q = rng.uniform(b[:, 0], b[:, 1], (500, len(b)))
    read = kv.load_device(tmp_path / "lib.toml").mechanism
    np.testing.assert_allclose(read.forward(q)[0], calibrated.forward(q)[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(corrected.forward(q)[0], calibrated.forward(q)[0], rtol=0,
                               atol=1e-9)
    # verify with the corrected device on the validation session: the calibrated error
    report = run_json(capsys, "verify", tiago["val"], "--device", out, "--out-dir",
                      tmp_path / "report")
    assert report["summary"]["measured_frame"]["how"] == "calibrated"
    results = json.loads((tmp_path / "report" / "results.json").read_text())
    e = results["analysis"]["error"]
    rms = float(np.sqrt(e["mean"] ** 2 + e["standard_deviation"] ** 2 * (e["count"] - 1)
                        / e["count"]))
    predicted = done.calibration    # the same fit as the command line's
    from kinverify.calibration.sessions import session_errors as errors_of

    expected = float(np.sqrt(np.mean(errors_of(predicted, kv.load_measurements(
        tiago["val"], device=tiago["device"])) ** 2)))
    assert rms == pytest.approx(expected, abs=1e-3)
    assert (f"(rms {rms:.3f} mm of `analysis.error` in `results.json`: the training frame "
            "and the corrected file give") in README


@needs_tiago
def test_the_validation_session_s_proof_is_said_without_out(tiago, capsys):
    # the training session's leave-one-out finds no gain; the validation session proves one,
    # and says so whether or not a corrected file is asked for
    code, out, _ = run(capsys, "calibrate", tiago["train"], "--device", tiago["device"],
                       "--model", "offsets", "--validate", tiago["val"], "--loss", "linear",
                       "--instrument-sigma", "0.3", "--folds", "0")
    assert code == 0 and "is as good" in out
    proof = [line for line in out.splitlines() if "proves the gain" in line]
    assert len(proof) == 1 and "written on that evidence" not in proof[0]
    assert "se: the calibrated rms's standard error" in out


@needs_tiago
def test_bad_sessions_are_refused_in_one_line(tiago, capsys, tmp_path):
    text = tiago["val"].read_text()
    header = next(ln for ln in text.splitlines() if not ln.startswith("#"))
    other = tmp_path / "other.csv"
    other.write_text(text.replace(header, header.replace("arm_7_joint", "gripper_joint")))
    code, _, err = run(capsys, "calibrate", tiago["train"], "--device", tiago["device"],
                       "--holdout", other)
    assert code == 2 and "gripper_joint" in err and len(err.strip().splitlines()) == 1
    beyond = tmp_path / "beyond.csv"
    lines = text.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("P3,"))
    cells = lines[k].split(",")
    cells[1] = "400.0"    # the torso, 400 mm: beyond its 350 mm and the 1 % slack
    lines[k] = ",".join(cells)
    beyond.write_text("\n".join(lines) + "\n")
    code, _, err = run(capsys, "calibrate", beyond, "--device", tiago["device"])
    assert code == 2 and "torso_lift_joint = 400" in err and f"line {k + 1}" in err
    code, _, err = run(capsys, "calibrate", tiago["train"], "--device", tiago["device"],
                       "--fix", "*.bogus")
    assert code == 2 and "matches no parameter" in err


def test_a_robots_session_of_repeated_postures_is_verified(tmp_path, capsys):
    """verify on a session: the measured points brought into the device frame (by the
    registration: the device has no calibrated frame), ISO 9283's AP and RP at each repeated
    posture against a simulation of known scatter, the verdict."""
    device = _arm_files(tmp_path, "A = [10.0, 0.0, 5.0]")
    robot = kv.load_device(device).mechanism
    rng = np.random.default_rng(11)
    postures = rng.uniform(-2.0, 2.0, (5, 3))
    q = np.repeat(postures, 30, axis=0)             # ISO 9283: 30 cycles at each pose
    _session(tmp_path / "s.csv", robot, robot, q, rng, sigma=0.05)
    doc = run_json(capsys, "verify", tmp_path / "s.csv", "--device", device, "--out-dir",
                   tmp_path / "report", "--tolerance", "1.0", "--instrument-sigma", "0.05")
    s = doc["summary"]
    assert s["measured_frame"]["how"] == "registered"
    assert doc["verdict"]["outcome"] == "PASS"
    results = json.loads((tmp_path / "report" / "results.json").read_text())
    iso = results["analysis"]["iso9283"] if "analysis" in results else results["iso9283"]
    assert set(iso) == {f"P{k}" for k in range(1, 6)}
    # RP = mean distance to the barycentre + 3 sd: for isotropic noise of 0.05 mm per axis,
    # distances follow a Maxwell law: mean 0.05 * 2 sqrt(2/pi), sd 0.05 * sqrt(3 - 8/pi)
    expected = 0.05 * (2 * np.sqrt(2 / np.pi) + 3 * np.sqrt(3 - 8 / np.pi))
    for v in iso.values():
        assert v["rp"] == pytest.approx(expected, rel=0.35) and v["n"] == 30
        assert v["ap"] < 0.1


@needs_tiago
def test_the_four_points_of_the_hand_import_as_four_markers(tiago, capsys, tmp_path):
    device = tiago["device"].with_name("tiago4.toml")
    device.write_text(tiago["device"].read_text().replace(
        "BL = [0.0, 0.0, 0.0]", "BL = [0.0, 0.0, 0.0]\nB2 = [0.0, 0.0, 0.0]\n"
        "B3 = [0.0, 0.0, 0.0]\nB4 = [0.0, 0.0, 0.0]"), encoding="utf-8")
    out = tmp_path / "four.csv"
    names = ("BL", "B2", "B3", "B4")
    markers = [a for k, n in enumerate(names, start=1)
               for a in ("--marker", f"{n}=x{k},y{k},z{k}")]
    doc = run_json(capsys, "import", "figaroh", TRAINING, "--device", device, "--out", out,
                   *markers)
    assert (doc["rows"], doc["observations"]) == (37, 148)
    m = kv.load_measurements(out, device=device)
    assert m.point[:4] == ("P1.BL", "P1.B2", "P1.B3", "P1.B4")
    raw = np.genfromtxt(TRAINING, delimiter=",", names=True)
    np.testing.assert_allclose(m.measured[3], 1000 * np.array([raw["x4"][0], raw["y4"][0],
                                                               raw["z4"][0]]), rtol=1e-15)
    reg = run_json(capsys, "calibrate", out, "--device", device, "--model", "registration",
                   "--loss", "linear", "--instrument-sigma", "0.3", "--folds", "0")
    markers = {n: reg["parameters"][f"marker.{n}.z"]["estimate"] for n in ("BL", "B2", "B3")}
    # the hand's body: its points a few cm apart, all found on the tip link
    assert len({round(v) for v in markers.values()}) == 3
    assert reg["residuals"]["after"]["rms"] < 5.0


@needs_tiago
@pytest.mark.parametrize("check", CHECK_NAMES)
def test_the_tiago_read_from_its_urdf_keeps_the_contract(tiago, check):
    dict(mechanism_checks(kv.load_device(tiago["device"]).mechanism))[check]()


def test_an_rms_standard_error_is_the_spread_of_the_rms_over_repeated_sessions():
    from kinverify.calibration.sessions import rms_standard_error

    rng = np.random.default_rng(4)
    # 3-D errors of isotropic normal coordinates (sd 2 mm): 40 postures a session
    sessions = np.linalg.norm(rng.normal(0, 2.0, (4000, 40, 3)), axis=2)
    rms = np.sqrt(np.mean(sessions ** 2, axis=1))
    se = np.array([rms_standard_error(e) for e in sessions[:200]])
    assert np.median(se) == pytest.approx(np.std(rms), rel=0.1)
    # e^2 / 4 is chi-square with 3 dof: rms^2 = 4 mean(chi2_3) has sd 4 sqrt(6 / 40) about
    # 4 x 3 = 12, so the rms's sd is 4 sqrt(6 / 40) / (2 sqrt(12)) (the delta method)
    assert np.std(rms) == pytest.approx(4 * np.sqrt(6 / 40) / (2 * np.sqrt(12)), rel=0.05)
    assert rms_standard_error(np.array([1.0])) is None
    assert rms_standard_error(np.zeros(5)) == 0.0
