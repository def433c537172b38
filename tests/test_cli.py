"""The command line: every command, its JSON, negative numbers, and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from clitools import run, run_json
from conftest import toml_of


def test_fk_counts_with_negative_value(capsys):
    doc = run_json(capsys, "fk", "--e1", "8620", "--e2", "-8625")
    assert doc["e1_counts"] == 8620 and doc["e2_counts"] == -8625
    assert doc["r2_mm"] == pytest.approx(150 + 0.0025 * -8625, abs=1e-12)
    for key in ("theta1_deg", "theta2_deg", "r1_mm", "r2_mm", "e1_counts", "e2_counts",
                "c_device", "c_home", "e_device"):
        assert key in doc
    assert doc["c_home"] == pytest.approx([doc["c_device"][0] - 200, doc["c_device"][1] - 150])


def test_fk_lengths_and_angles_agree(capsys):
    a = run_json(capsys, "fk", "--r1", "201.5512031152463", "--r2", "163.5318493487327")
    assert a["c_home"] == pytest.approx([24.987, 25.354], abs=1e-9)
    b = run_json(capsys, "fk", "--theta1", str(a["theta1_deg"]), "--theta2",
                 str(a["theta2_deg"]))
    assert b["c_home"] == pytest.approx([24.987, 25.354], abs=1e-9)


def test_ik_point_6_home_frame(capsys):
    doc = run_json(capsys, "ik", "--x", "24.987", "--z", "25.354", "--frame", "home")
    assert round(doc["theta1_deg"], 3) == 10.341 and round(doc["theta2_deg"], 3) == -7.987
    assert round(doc["e1_counts"], 2) == 8620.48 and (doc["e1_whole"], doc["e2_whole"]) == \
        (8620, 5413)
    assert doc["c_device"] == pytest.approx([224.987, 175.354], abs=1e-12)


def test_ik_edge_negative_coordinates(capsys):
    doc = run_json(capsys, "ik", "--x", "-10", "--z", "-5", "--point", "E", "--frame", "home")
    assert doc["e_home"] == pytest.approx([-10, -5], abs=1e-9)


def test_human_output(capsys):
    code, out, _ = run(capsys, "ik", "--x", "224.987", "--z", "175.354")
    assert code == 0 and "10.341500" in out and "8620" in out
    code, out, _ = run(capsys, "device")
    assert code == 0 and "216.333" in out and "not the paper's device" in out


def test_device_json_and_custom_file(capsys, tmp_path):
    from kinverify import default_geometry

    path = tmp_path / "d.toml"
    path.write_text(toml_of(default_geometry().replace(R=160.0, r2_max=190.0)))
    doc = run_json(capsys, "device", "--device", str(path))
    assert doc["R"] == 160.0 and doc["r2_home"] == 160.0 and doc["centre_home"] == [200, 160]
    ik = run_json(capsys, "ik", "--x", "0", "--z", "0", "--frame", "home", "--device", str(path))
    assert ik["c_device"] == pytest.approx([200, 160], abs=1e-12)


def test_workspace_writes_the_figure(capsys, tmp_path):
    out = tmp_path / "ws.png"
    doc = run_json(capsys, "workspace", "--out", str(out))
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert doc["area_mm2"] > 8000 and doc["fold_free"] is True


@pytest.mark.parametrize(("args", "message"), [
    (["ik", "--x", "500", "--z", "0"], "out of reach: |OC| = 500.0000 mm"),
    (["ik", "--x", "50", "--z", "60", "--frame", "home"], "needs r1 = 231.8164 mm, beyond"),
    (["fk", "--e1", "0", "--e2", "40000"], "needs r2 = 250.0000 mm, beyond the stroke"),
    (["fk", "--e1", "1"], "takes --e1 X --e2 X, or --r1 X --r2 X"),
    (["fk", "--e1", "abc", "--e2", "1"], "'abc' is not a valid float"),
    (["ik", "--x", "nan", "--z", "0"], "x must be finite, got nan"),
    (["ik", "--x", "1"], "its x-z plane: give --x --z"),
    (["ik", "--x", "1", "--z", "1", "--point", "Q"], "'Q' is not one of 'C', 'E'"),
    (["device", "--device", "/nonexistent.toml"], "cannot read device file"),
    (["workspace", "--out", "x.jpg"], "must end in .png or .svg"),
    (["nosuch"], "No such command 'nosuch'"),
])
def test_errors_are_one_line_exit_2(capsys, args, message):
    code, out, err = run(capsys, *args)
    assert code == 2
    assert err.startswith("kinverify: error: ") and err.count("\n") == 1
    assert message in err
    assert "Traceback" not in err + out


def test_bad_device_file_via_cli(capsys, tmp_path):
    from kinverify import default_geometry

    path = tmp_path / "bad.toml"
    path.write_text(toml_of(default_geometry()).replace("R = 150.0", "R = -1"))
    code, _, err = run(capsys, "device", "--device", str(path))
    assert code == 2 and "geometry.R = -1.0: must be a positive length" in err


def test_console_script_exit_code():
    """The installed entry point itself: real process, real exit code, no traceback."""
    proc = subprocess.run([sys.executable, "-m", "kinverify", "ik", "--x", "500", "--z", "0"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2 and proc.stderr.startswith("kinverify: error: target C")
    ok = subprocess.run([sys.executable, "-m", "kinverify", "fk", "--e1", "0", "--e2", "-8625",
                         "--json"], capture_output=True, text=True, check=False)
    assert ok.returncode == 0 and json.loads(ok.stdout)["e2_counts"] == -8625


@pytest.mark.parametrize("args", [
    ["workspace", "--out", "{file}/ws.png"],
    ["design", "--out", "{file}/plan.csv"],
    ["plan", "--joint", "-2,-9", "--out", "{file}/sp.csv"],
    ["verify", "--out-dir", "{file}/report"],
    ["frame", "--x1", "0,0,0", "--x2", "10,0,0", "--y1", "0,10,0", "--rapid-out", "{file}/w.mod"],
])
def test_an_unwritable_output_is_one_line_not_a_traceback(capsys, tmp_path, args):
    blocker = tmp_path / "afile"
    blocker.write_text("I am a file")
    code, _, err = run(capsys, *[a.format(file=blocker) for a in args])
    assert code == 2 and err.count("\n") == 1
    assert f"cannot write {blocker}/" in err and f"{blocker} is a file, not a folder" in err
    assert blocker.read_text() == "I am a file"  # nothing lost
