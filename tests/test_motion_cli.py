"""The plan, simulate and design commands."""

from __future__ import annotations

import pytest

from clitools import run, run_json


def test_plan_then_simulate(capsys, tmp_path):
    sp = tmp_path / "setpoints.csv"
    d = run_json(capsys, "plan", "--out", sp, "--joint", "-2,-9", "--scale", "1.1")
    assert d["samples"] == len(sp.read_text().splitlines()) - 1 and d["rate_hz"] == 1000
    assert d["corners"] == 2 and d["limits_checked"] is True
    s = run_json(capsys, "simulate", sp, "--out-dir", tmp_path / "servo")
    assert s["steady_state_error_counts"] == [0, 0] and max(s["max_abs_error_counts"]) <= 20
    for name in ("servo_counts", "servo_path"):
        assert (tmp_path / "servo" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    lines = (tmp_path / "servo" / "servo.csv").read_text().splitlines()
    assert lines[0] == "t,E1_desired,E2_desired,E1_actual,E2_actual,V1,V2"
    code, out, _ = run(capsys, "simulate", sp, "--out-dir", tmp_path / "servo2")
    assert code == 0 and "steady state 0 counts" in out


def test_plan_from_a_csv_path(capsys, tmp_path):
    path = tmp_path / "cut.csv"
    path.write_text("type,x,z,cx,cz,direction\nstart,-10,0,,,\nline,10,0,,,\n"
                    "arc,10,-20,10,-10,cw\n")
    d = run_json(capsys, "plan", path, "--out", tmp_path / "sp.csv", "--profile", "trapezoid")
    assert d["length_mm"] == pytest.approx(20 + 3.14159265 * 10, rel=1e-6)


def test_design_writes_a_plan_and_protects_it(capsys, tmp_path):
    out = tmp_path / "plan.csv"
    d = run_json(capsys, "design", "--out", out, "--seed", "4", "--replicates", "3")
    assert d["runs"] == 15 and out.exists()
    code, _, err = run(capsys, "design", "--out", out)
    assert code == 2 and "exists (it may hold someone's work)" in err
    assert run(capsys, "design", "--out", out, "--force")[0] == 0
    code, _, err = run(capsys, "analyze", out)
    assert code == 2 and "empty cell (not measured yet?)" in err


@pytest.mark.parametrize(("args", "message"), [
    (["plan", "--out", "x.csv", "--joint", "40,40"], "segment 1 leaves the workspace"),
    (["plan", "--out", "x.csv", "--joint", "-2,-9", "--speed", "150", "--profile", "trapezoid",
      "--accel", "4000"], "above its limit 100 mm/s"),
    (["plan", "--out", "x.csv", "--joint", "1"], "'1' is not two finite numbers"),
    (["design", "--out", "p.csv", "--x-levels", "-200,20", "--z-levels", "-30,30"],
     "below the stroke [150, 210] mm"),
    (["design", "--out", "p.csv", "--replicates", "1"], "Invalid value for '--replicates'"),
    (["simulate", "missing.csv"], "cannot read"),
])
def test_motion_errors_exit_2(capsys, tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *args)
    assert code == 2 and message in err and err.count("\n") == 1


def test_simulate_refuses_a_bad_setpoints_file(capsys, tmp_path):
    p = tmp_path / "sp.csv"
    p.write_text("t,x,z,theta1,theta2,r1,r2,E1,E2\n0,0,0,0,0,0,0,0,0\n0.001,0,0,0,0,0,0,1.5,0\n")
    code, _, err = run(capsys, "simulate", p)
    assert code == 2 and "line 3, column E1: counts must be whole numbers" in err
