"""Driving the device: paths, profiles, setpoints, the servo and the measurement plan."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import kinverify as kv
from conftest import toml_of
from kinverify.campaign.design import design_campaign
from kinverify.campaign.files import load_measurements, write_plan
from kinverify.errors import (
    DeviceFileError,
    InvalidInputError,
    KinverifyError,
    LimitExceededError,
    PathFileError,
    PathOutsideWorkspaceError,
)
from kinverify.examples import JOINT_CUT_FILE, example_path
from kinverify.joint_cutter.device_file import load_device
from kinverify.joint_cutter.velocity import counts_jacobian
from kinverify.motion.paths import Arc, CuttingPath, Line, load_path
from kinverify.motion.profiles import chain, s_curve, trapezoid
from kinverify.motion.servo import plant_velocity_gain, simulate_servo
from kinverify.motion.setpoints import (
    check_path,
    plan_setpoints,
    read_setpoints,
    write_setpoints,
)
from kinverify.verification.analysis import analyze

DEVICE = load_device()
G = DEVICE.geometry


# ------------------------------------------------------------------ device file sections
def test_default_device_has_limits_and_servo():
    assert DEVICE.limits[0].speed == 100.0 and DEVICE.limits[1].acceleration == 2000.0
    s = DEVICE.servo[0]
    assert s.lead / G.kappa1 == 2000 and s.rate == 1000.0


@pytest.mark.parametrize(("extra", "message"), [
    ("[limits]\nspeed = [100.0]\nacceleration = [1.0, 1.0]\n", r"limits\.speed = \[100\.0\]"),
    ("[limits]\nspeed = [100.0, -1]\nacceleration = [1.0, 1.0]\n", r"limits\.speed = -1: must be"),
    ("[servo]\nrate = 1000\n", r"servo\.resistance: missing key"),
    ("[servo]\nbogus = 1\n", r"servo\.bogus = 1: unknown key"),
])
def test_bad_device_sections(tmp_path, extra, message):
    path = tmp_path / "d.toml"
    path.write_text(toml_of(G) + "\n" + extra)
    with pytest.raises(DeviceFileError, match=message):
        load_device(path)


def test_servo_override_and_lead_consistency(tmp_path):
    text = (example_path("default_device.toml").read_text()
            + "[servo.r2]\nkp = 0.02\n")
    path = tmp_path / "d.toml"
    path.write_text(text)
    d = load_device(path)
    assert d.servo[0].kp == 0.01 and d.servo[1].kp == 0.02
    path.write_text(text.replace("lead = 5.0", "lead = 5.0001"))
    with pytest.raises(DeviceFileError, match="counts per revolution is not a whole number"):
        load_device(path)


# ------------------------------------------------------------------ paths
def test_arc_geometry_and_directions():
    cw = Arc.through((1.0, 0.0), (0.0, -1.0), (0.0, 0.0), "cw")
    ccw = Arc.through((1.0, 0.0), (0.0, -1.0), (0.0, 0.0), "ccw")
    assert cw.sweep == pytest.approx(-math.pi / 2) and ccw.sweep == pytest.approx(1.5 * math.pi)
    x, z, tx, tz = cw.points(np.array([0.0, cw.length]))
    assert (x[0], z[0]) == pytest.approx((1, 0)) and (x[1], z[1]) == pytest.approx((0, -1))
    assert (tx[0], tz[0]) == pytest.approx((0, -1))  # clockwise from +x goes down
    with pytest.raises(InvalidInputError, match="not on one circle"):
        Arc.through((1.0, 0.0), (0.0, -2.0), (0.0, 0.0), "cw")


def test_template_adaptation_and_corners():
    tpl = load_path(example_path(JOINT_CUT_FILE))
    assert tpl.template and tpl.frame == "home"
    bird = tpl.adapted((-2.0, -9.0), 1.2)
    assert bird.start == pytest.approx((-2 + 1.2 * -25, -9 + 1.2 * 30))
    assert bird.length == pytest.approx(1.2 * tpl.length)
    assert len(bird.corners()) == 2 and bird.pieces().sum() == pytest.approx(bird.length)
    x, z, _, _ = bird.evaluate(np.linspace(0, bird.length, 500))
    assert np.hypot(x + 2, z + 9).min() == pytest.approx(1.2 * math.hypot(12, 8), rel=1e-9)


def test_path_leaving_the_workspace_names_segment_and_limit():
    path = CuttingPath((Line((0.0, 0.0), (10.0, 0.0)), Line((10.0, 0.0), (10.0, 200.0))))
    with pytest.raises(PathOutsideWorkspaceError, match="segment 2 leaves the workspace at "
                                                        r"\(10\.000, 6[0-9]\.[0-9]+\) mm") as e:
        check_path(DEVICE, path)
    assert e.value.segment == 2 and "beyond the stroke" in str(e.value)


def test_path_files(tmp_path):
    p = tmp_path / "cut.csv"
    p.write_text("type,x,z,cx,cz,direction\nstart,0,0,,,\nline,10,0,,,\narc,10,-10,10,-5,cw\n")
    path = load_path(p, frame="home")
    assert isinstance(path.segments[1], Arc) and path.length == pytest.approx(10 + 5 * math.pi)
    p.write_text("type,x,z,cx,cz,direction\nline,0,0,,,\n")
    with pytest.raises(KinverifyError, match="first row must be 'start'"):
        load_path(p)
    t = tmp_path / "cut.toml"
    t.write_text('start = [0, 0]\n[[segments]]\ntype = "spline"\nto = [1, 1]\n')
    with pytest.raises(PathFileError, match="segment 1: type must be 'line' or 'arc'"):
        load_path(t)


# ------------------------------------------------------------------ profiles
@given(st.floats(0.5, 500), st.floats(5, 200), st.floats(50, 5000), st.floats(500, 1e5),
       st.sampled_from(["trapezoid", "s-curve"]))
def test_profiles_respect_their_limits(length, v_max, a_max, j_max, kind):
    prof = trapezoid(length, v_max, a_max) if kind == "trapezoid" else \
        s_curve(length, v_max, a_max, j_max)
    t = np.linspace(0, prof.duration, 4001)
    s, v, a = prof.evaluate(t)
    assert v.max() <= v_max * (1 + 1e-9) and np.abs(a).max() <= a_max * (1 + 1e-9)
    assert s[0] == 0 and s[-1] == pytest.approx(length, rel=1e-9, abs=1e-9)
    assert np.all(np.diff(s) >= -1e-9) and v.min() >= -1e-9
    assert v[-1] == 0
    # speed and acceleration are the derivatives of s (central differences)
    dt = t[1] - t[0]
    # (a central difference errs by at most a_max dt / 2 where the acceleration jumps)
    assert np.abs(np.gradient(s, dt)[5:-5] - v[5:-5]).max() <= a_max * dt / 2 * (1 + 1e-6) + 1e-9
    if kind == "s-curve":
        jerk = np.diff(a) / dt
        assert np.abs(jerk).max() <= j_max * (1 + 1e-6)


def test_profile_durations_by_hand():
    # trapezoid: 100 mm at 50 mm/s, 500 mm/s^2: 0.1 s up, 1.9 s cruise, 0.1 s down
    assert trapezoid(100, 50, 500).duration == pytest.approx(2.1, rel=1e-12)
    # triangular: 1 mm, peak speed sqrt(L a) = 22.36 mm/s
    assert trapezoid(1, 50, 500).v_peak == pytest.approx(math.sqrt(500), rel=1e-12)
    # double S (Biagiotti-Melchiorri): Tj = a/j = 0.1, Ta = Tj + v/a = 0.2, T = L/v + Ta = 2.2
    assert s_curve(100, 50, 500, 5000).duration == pytest.approx(2.2, rel=1e-12)


# ------------------------------------------------------------------ setpoints
def test_straight_line_setpoints_lie_on_the_line_within_quantization():
    a, b = np.array([-20.0, -30.0]), np.array([15.0, 25.0])
    line = CuttingPath((Line(tuple(a), tuple(b)),), frame="home")
    sp = plan_setpoints(DEVICE, line, trapezoid(line.length, 40, 400), rate=1000)
    assert np.allclose(np.diff(sp.t), 1e-3)
    x, z = kv.centre_from_counts(G, sp.column("E1"), sp.column("E2"))
    hx, hz = kv.home_from_device(G, x, z)
    d = b - a
    off_line = np.abs(d[1] * (hx - a[0]) - d[0] * (hz - a[1])) / np.hypot(*d)
    # half a count on each encoder moves C by at most |J| (0.5, 0.5)
    j = counts_jacobian(G, sp.column("theta1"), sp.column("theta2"))
    bound = 0.5 * np.linalg.norm(np.abs(j) @ np.ones(2), axis=-1)
    assert np.all(off_line <= bound + 1e-12) and off_line.max() > 0
    assert bound.max() < 0.004  # a few micrometres


def test_setpoint_speeds_follow_the_jacobian():
    cut = load_path(example_path(JOINT_CUT_FILE)).adapted((-2.0, -9.0))
    sp = plan_setpoints(DEVICE, cut, chain(cut.pieces(), "s-curve", 40, 400, 4000))
    # the actuators' lengths, differentiated numerically, give the planned speeds
    numeric = np.gradient(np.column_stack([sp.column("r1"), sp.column("r2")]), 1e-3, axis=0)
    assert np.abs(numeric[2:-2] - sp.speed[2:-2]).max() < 0.05


def test_limits_are_checked_with_the_first_violating_sample():
    cut = load_path(example_path(JOINT_CUT_FILE)).adapted((-2.0, -9.0))
    with pytest.raises(LimitExceededError, match=r"sample \d+ \(t = .* needs actuator 1 speed "
                                                 r"1\d\d\.\d+ mm/s, above its limit 100") as e:
        plan_setpoints(DEVICE, cut, chain(cut.pieces(), "trapezoid", 150, 4000))
    assert e.value.quantity == "speed" and e.value.value > 100
    prof = chain(cut.pieces(), "trapezoid", 150, 4000)
    sp = plan_setpoints(DEVICE, cut, prof, check_limits=False)
    assert np.abs(sp.speed[:e.value.sample, 0]).max() <= 100 < abs(sp.speed[e.value.sample, 0])


def test_setpoints_csv_round_trip(tmp_path):
    cut = load_path(example_path(JOINT_CUT_FILE)).adapted((0.0, 0.0))
    sp = plan_setpoints(DEVICE, cut, chain(cut.pieces(), "s-curve", 40, 400, 4000))
    path = write_setpoints(sp, tmp_path / "sp.csv")
    back = read_setpoints(path, DEVICE)
    assert np.array_equal(back.counts, sp.counts)
    assert back.rate == pytest.approx(1000.0) and np.allclose(back.points, sp.points, atol=1e-6)
    assert path.read_text().splitlines()[0] == "t,x,z,theta1,theta2,r1,r2,E1,E2"


# ------------------------------------------------------------------ servo
def _standard_cut():
    cut = load_path(example_path(JOINT_CUT_FILE)).adapted((-2.0, -9.0))
    return plan_setpoints(DEVICE, cut, chain(cut.pieces(), "s-curve", 40, 400, 4000))


def test_servo_tracks_the_standard_cut_and_settles_to_zero():
    sp = _standard_cut()
    run = simulate_servo(DEVICE, sp.t, sp.counts, hold=0.2)
    stats = run.statistics()
    assert stats["steady_state_error_counts"] == [0, 0]
    assert stats["max_abs_error_last_tenth_of_hold"] == [0, 0]
    # the stated bound: within 20 counts (0.05 mm of actuator travel) during the cut
    assert max(stats["max_abs_error_counts"]) <= 20
    assert max(stats["saturated_share"]) < 0.01


def test_hold_from_an_offset_reaches_zero_error():
    t = np.arange(500) / 1000.0
    des = np.column_stack([np.full(500, 300), np.full(500, -200)])
    run = simulate_servo(DEVICE, t, des, hold=0.3)
    assert run.actual[0].tolist() == [300, -200]  # starts on the first setpoint
    step = np.vstack([des[:1], np.tile([[400, -100]], (499, 1))])  # a 100-count step at once
    run = simulate_servo(DEVICE, t, step, hold=0.3)
    assert run.error[-1].tolist() == [0, 0] and np.abs(run.error[-50:]).max() == 0


def _ramp(counts_per_s: float, n: int = 3000):
    t = np.arange(n) / 1000.0
    return t, np.column_stack([np.round(counts_per_s * t), np.zeros(n)]).astype(np.int64)


def test_a_detuned_servo_lags_as_theory_says():
    """P control of a type-1 plant without feed-forward lags a ramp by v / (kp Kv)."""
    p = dataclasses.replace(DEVICE.servo[0], kff=0.0, kd=0.0, kp=0.002)
    d = DEVICE.replace(servo=(p, p))
    t, des = _ramp(4000.0)
    run = simulate_servo(d, t, des, hold=0.0)
    lag = run.error[1500:2900, 0].mean()
    expected = 4000.0 / (p.kp * plant_velocity_gain(p, G.kappa1))
    assert lag == pytest.approx(expected, rel=0.02)
    tuned = simulate_servo(DEVICE, t, des, hold=0.0)
    assert np.abs(tuned.error[1500:2900, 0]).max() < 0.05 * lag


def test_a_saturating_move_falls_behind_at_the_speed_difference():
    p = dataclasses.replace(DEVICE.servo[0], voltage_max=0.3)
    d = DEVICE.replace(servo=(p, p))
    t, des = _ramp(4000.0)
    run = simulate_servo(d, t, des, hold=0.0)
    v_sat = 0.3 * plant_velocity_gain(p, G.kappa1)
    expected = (4000.0 - v_sat) * t[-1]
    assert run.error[-1, 0] == pytest.approx(expected, rel=0.01)
    assert run.saturated[0] > 0.95


def test_servo_needs_its_section_and_rate():
    d = DEVICE.replace(servo=None)
    with pytest.raises(KinverifyError, match="no \\[servo\\] section"):
        simulate_servo(d, [0.0, 0.001], [[0, 0], [1, 1]])
    with pytest.raises(KinverifyError, match="controller runs at 1000 Hz"):
        simulate_servo(DEVICE, [0.0, 0.002, 0.004], [[0, 0], [1, 1], [2, 2]])


# ------------------------------------------------------------------ the measurement plan
def test_plan_runs_are_reachable_and_reproducible():
    a = design_campaign(DEVICE, rng=np.random.default_rng(7))
    b = design_campaign(DEVICE, rng=np.random.default_rng(7))
    c = design_campaign(DEVICE, rng=np.random.default_rng(8))
    assert a.point == b.point and a.point != c.point
    assert sorted(a.point) == sorted(c.point)  # same runs, other order
    assert len(a.point) == 25 and a.point.count("5") == 5
    assert a.frame == "home" and [c.name for c in a.input_columns] == ["e1", "e2"]
    assert np.array_equal(a.inputs, np.rint(a.inputs))  # whole counts
    p = kv.forward(G, counts=(a.inputs[:, 0], a.inputs[:, 1]))  # raises if out of stroke
    assert np.allclose(p.c_home[:, 0], a.nominal[:, 0], atol=5e-5)
    margin = 5.0
    assert p.r1.min() >= G.r1_min + margin - 0.01 and p.r1.max() <= G.r1_max - margin + 0.01
    assert p.r2.min() >= G.r2_min + margin - 0.01 and p.r2.max() <= G.r2_max - margin + 0.01


def test_given_levels_and_refusals():
    plan = design_campaign(DEVICE, levels={"x": (-20, 20), "z": (-30, 30)}, replicates=3,
                           center=2)
    assert plan.levels == {"x": (-20.0, 20.0), "z": (-30.0, 30.0)} and len(plan.point) == 14
    with pytest.raises(kv.UnreachableError, match=r"\(home frame\)"):
        design_campaign(DEVICE, levels={"x": (-200, 20), "z": (-30, 30)})
    with pytest.raises(InvalidInputError, match="needs 2 to 10,000 replicates"):
        design_campaign(DEVICE, replicates=1)
    with pytest.raises(InvalidInputError, match="give the levels of both x and z"):
        design_campaign(DEVICE, levels={"x": (-20, 20), "y": (-30, 30)})


def test_a_filled_plan_goes_through_analyze_unchanged(tmp_path):
    plan = design_campaign(DEVICE, rng=np.random.default_rng(11))
    path = write_plan(plan, tmp_path / "plan.csv")
    lines = path.read_text().splitlines()
    rng = np.random.default_rng(0)
    out = []
    for line in lines:
        if line.startswith("#") or line.startswith("run_order"):
            out.append(line)
            continue
        cells = line.split(",")
        x, y, z = float(cells[4]), float(cells[5]), float(cells[6])
        bias = 1.0 - 0.01 * x - 0.005 * z  # a position-dependent error the analysis must find
        cells[9:12] = [f"{x + rng.normal(0, 0.05):.4f}", f"{y + bias:.4f}",
                       f"{z + rng.normal(0, 0.05):.4f}"]
        out.append(",".join(cells))
    path.write_text("\n".join(out) + "\n")
    m = load_measurements(path)
    assert m.run_order.tolist() == list(range(1, 26))
    a = analyze(m)
    assert a.factorial is not None and a.notes == {}
    assert a.factorial.rows["A"].p < 0.01 and a.factorial.rows["B"].p < 0.01
    assert a.regression.terms["x"].coef == pytest.approx(-0.01, abs=0.003)
