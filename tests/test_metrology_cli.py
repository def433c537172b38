"""The metrology commands on CSV and RAPID input, their JSON, exports and errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from clitools import run, run_json
from kinverify.metrology.rapid import load_rapid
from kinverify.rotations import rapid_quaternion_from_rotation

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _pose_csv(tmp_path, tcp, point, rots):
    lines = ["name,x,y,z,q1,q2,q3,q4"]
    for i, r in enumerate(rots):
        p = point - r.apply(tcp)
        q = rapid_quaternion_from_rotation(r)
        lines.append(f"p{i},{','.join(repr(float(v)) for v in p)},"
                     f"{','.join(repr(float(v)) for v in q)}")
    path = tmp_path / "poses.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_tcp_from_csv_and_export(capsys, tmp_path):
    tcp, point = np.array([2.0, -3.0, 180.0]), np.array([500.0, 20.0, 300.0])
    rots = Rotation.from_euler("xyz", [[180, 0, 0], [150, 20, 0], [200, -20, 30],
                                       [170, 0, -40]], degrees=True)
    out = tmp_path / "tool.mod"
    d = run_json(capsys, "tcp", _pose_csv(tmp_path, tcp, point, rots), "--rapid-out", out,
                 "--name", "tTip")
    assert d["tcp"] == pytest.approx(tcp.tolist(), abs=1e-6)
    assert d["point"] == pytest.approx(point.tolist(), abs=1e-6)
    assert d["max_error"] < 1e-6 and len(d["errors"]) == 4
    module = load_rapid(out)
    tool = module.tools[0]
    assert tool.name == "tTip" and tool.tframe_trans == pytest.approx(tcp, abs=1e-6)
    # a module a controller loads, not a bare declaration (issue 22, item 9)
    lines = out.read_text().splitlines()
    assert module.modules == ("tool",) and lines[0] == "MODULE tool"
    assert lines[-1] == "ENDMODULE" and lines[1].lstrip().startswith("! kinverify")


def test_tcp_from_the_rapid_example(capsys):
    d = run_json(capsys, "tcp", EXAMPLES / "tcp_poses.mod")
    assert d["tcp"] == pytest.approx([1.2, -0.8, 210.5], abs=0.06)  # 0.02 mm noise, 6 poses
    code, out, _ = run(capsys, "tcp", EXAMPLES / "tcp_poses.mod")
    assert code == 0 and "PERS tooldata tPointer" in out


def test_tcp_refuses_tcp_poses(capsys, tmp_path):
    text = (EXAMPLES / "tcp_poses.mod").read_text().replace("tool0;", "tPointer;", 1)
    path = tmp_path / "bad.mod"
    path.write_text(text)
    code, _, err = run(capsys, "tcp", path)
    assert code == 2 and "used with tool tPointer, not tool0" in err


def test_frame_from_file_and_options(capsys, tmp_path):
    d = run_json(capsys, "frame", EXAMPLES / "wobj_points.csv")
    assert d["quaternion_rapid"] == pytest.approx(
        rapid_quaternion_from_rotation(Rotation.from_euler("x", 16, degrees=True)), abs=1e-5)
    d = run_json(capsys, "frame", "--x1", "-1,2,3", "--x2", "-1,2,50", "--y1", "-5,2,3")
    assert d["origin"] == [-1.0, 2.0, 3.0] and d["x_axis"] == pytest.approx([0, 0, 1])
    assert d["y_axis"] == pytest.approx([-1, 0, 0])
    rapid = tmp_path / "w.mod"
    run_json(capsys, "frame", "--x1", "0,0,0", "--x2", "10,0,0", "--y1", "0,10,0",
             "--rapid-out", rapid)
    w = load_rapid(rapid).wobjs[0]
    assert w.uframe_rot.tolist() == [1, 0, 0, 0]
    assert load_rapid(rapid).modules == ("w",) and rapid.read_text().endswith("ENDMODULE\n")
    # RAPID input with robtargets named X1, X2, Y1
    module = tmp_path / "pts.mod"
    module.write_text("\n".join(
        f"CONST robtarget {n}:=[[{p}],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];"
        for n, p in (("X1", "0,0,0"), ("X2", "10,0,0"), ("Y1", "0,0,10"))))
    d = run_json(capsys, "frame", module)
    assert d["y_axis"] == pytest.approx([0, 0, 1]) and d["z_axis"] == pytest.approx([0, -1, 0])


def test_frame_check_and_repeatability(capsys):
    d = run_json(capsys, "frame-check", EXAMPLES / "gauge_corners.csv")
    assert d["replicates"] == [1, 2, 3, 4, 5] and d["predicted"] == [152.4, 41.275, 0.0]
    assert 0 < d["mean"] < 0.2 and d["mean_upper_bound"] > d["mean"]
    d = run_json(capsys, "repeatability", EXAMPLES / "repeatability.csv", "--threshold", "0.05")
    assert d["n"] == 10 and d["passed"] is True
    d = run_json(capsys, "repeatability", EXAMPLES / "repeatability.csv", "--threshold", "0.01")
    assert d["passed"] is False


@pytest.mark.parametrize(("args", "message"), [
    (["frame", "--x1", "0,0,0", "--x2", "0.1,0,0", "--y1", "0,5,0"], "X1 and X2 coincide"),
    (["frame", "--x1", "0,0,0", "--x2", "100,0,0", "--y1", "50,1,0"], "collinear"),
    (["frame", "--x1", "0,0"], "'0,0' is not three finite numbers"),
    (["frame", "--x1", "0,0,0"], "give FILE, or all three"),
    (["tcp", "/nonexistent.mod"], "cannot read"),
])
def test_metrology_errors_exit_2(capsys, args, message):
    code, _, err = run(capsys, *args)
    assert code == 2 and message in err and err.count("\n") == 1


def test_bad_rapid_and_csv_through_the_cli(capsys, tmp_path):
    bad = tmp_path / "bad.mod"
    bad.write_text("MODULE M\n  CONST robtarget p:=[[1,2],[1,0,0,0],[0,0,0,0],"
                   "[9E9,9E9,9E9,9E9,9E9,9E9]];\nENDMODULE\n")
    code, _, err = run(capsys, "repeatability", bad)
    assert code == 2 and "bad.mod, line 2: robtarget p: expected position" in err
    csv = tmp_path / "g.csv"
    csv.write_text("name,x,y,z\nP1_1,0,0,0\nP2_1,1,0,0\n")
    code, _, err = run(capsys, "frame-check", csv)
    assert code == 2 and "replicate 1 lacks P3_1, P4_1" in err
    csv.write_text("x,y\n1,2\n")
    code, _, err = run(capsys, "repeatability", csv)
    assert code == 2 and "missing column 'z'" in err
