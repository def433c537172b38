"""Forward and inverse kinematics: conventions, the spec's worked example, round trips over
the whole workspace, an independent loop-closure solution, and every refusal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from scipy.optimize import least_squares

import kinverify as kv
from conftest import GEOMETRY, counts_in_stroke, lengths_in_stroke, random_lengths
from kinverify.joint_cutter import scalar

G = GEOMETRY
POINT6_HOME = (24.987, 25.354)  # the paper's point 6, home frame (Table 3)


# ------------------------------------------------------------------ conventions, pinned by hand
def test_home_posture(g):
    p = kv.forward(g, counts=(0, 0))
    assert (p.theta1, p.theta2) == pytest.approx((0.0, 0.0), abs=1e-15)
    assert p.c_device.tolist() == pytest.approx([g.L, g.R], abs=1e-12)  # C = (L, R)
    assert p.c_home.tolist() == pytest.approx([0.0, 0.0], abs=1e-12)
    assert p.e_device.tolist() == pytest.approx([g.L, g.R + g.Rc], abs=1e-12)  # E above C
    assert (p.r1, p.r2) == pytest.approx((g.r1_home, g.R), abs=1e-12)


def test_angle_directions(g):
    # +theta2 turns the handle from +X towards -Z: C moves down
    x, z = kv.centre_from_angles(g, 0.0, math.radians(1.0))
    assert z < g.R and x < g.L
    # +theta1 turns the yoke from +Z towards +X: P, hence C, moves towards +X
    x, z = kv.centre_from_angles(g, math.radians(1.0), 0.0)
    assert x > g.L
    assert x == pytest.approx(g.R * math.sin(math.radians(1)) + g.L, rel=1e-15)


def test_spec_worked_example_point_6(g):
    p = kv.inverse(g, *POINT6_HOME, frame="home")
    assert round(float(p.theta1_deg), 3) == 10.341
    assert round(float(p.theta2_deg), 3) == -7.987
    assert round(float(p.r1), 3) == 201.551
    assert round(float(p.r2), 3) == 163.532
    assert round(float(p.e1), 2) == 8620.48
    assert round(float(p.e2), 2) == 5412.74
    assert (int(p.e1_whole), int(p.e2_whole)) == (8620, 5413)
    assert p.c_device.tolist() == pytest.approx([224.987, 175.354], abs=1e-12)


def _paper_eq4_as_printed(g, xe, ze, c2):
    rho = math.hypot(xe, ze)
    return (math.asin((rho**2 + g.Lc**2 - g.R**2) / (2 * g.Lc**2 * rho))
            - math.asin(xe / rho) + math.atan(g.R * c2 / g.L))


def _paper_eq3(g, xe, ze):
    rho = math.hypot(xe, ze)
    return math.asin((rho**2 + g.R**2 - g.Lc**2) / (2 * g.R * rho)) - math.asin(ze / rho)


def test_paper_eq4_as_printed_gives_the_wrong_angle(g):
    """The correction to eq. 4 stays documented: as printed it misses point 6 by 3 degrees."""
    p = kv.inverse(g, *POINT6_HOME, frame="home")
    xe, ze = p.e_device
    printed = math.degrees(_paper_eq4_as_printed(g, xe, ze, math.cos(p.theta2)))
    assert round(printed, 2) == -11.05  # the spec's figure
    assert abs(printed - float(p.theta2_deg)) > 3.0
    # our IK from E gives back the right angle, and eq. 3 (x_e >= 0 here) agrees for theta1
    t1, t2 = kv.angles_from_edge(g, xe, ze)
    assert math.degrees(t2) == pytest.approx(float(p.theta2_deg), abs=1e-9)
    assert _paper_eq3(g, xe, ze) == pytest.approx(float(t1), abs=1e-12)


@given(lengths_in_stroke())
def test_angles_match_paper_eq12_and_eq16_literally(r):
    """An independent re-derivation: the paper's eq. 12, theta4 and eq. 16 with asin/atan."""
    r1, r2 = r
    g = G
    t1 = math.asin((r1**2 - g.L1**2 - g.R1**2) / (2 * g.L1 * g.R1)) + g.theta0
    s1, c1 = math.sin(t1), math.cos(t1)
    n = math.sqrt((g.L2 - g.R * s1) ** 2 + (g.R * c1) ** 2)
    t4 = math.atan((g.L2 - g.R * s1) / (g.R * c1))
    t2 = math.asin((g.R**2 + 2 * g.L2**2 - r2**2 - 2 * g.R * g.L2 * s1) / (2 * g.L2 * n)) - t4
    a1, a2 = kv.angles_from_lengths(g, r1, r2)
    assert float(a1) == pytest.approx(t1, abs=1e-12)
    assert float(a2) == pytest.approx(t2, abs=1e-12)


# ------------------------------------------------------------------ round trips, whole workspace
@given(lengths_in_stroke())
def test_fk_ik_round_trip_centre(r):
    p = kv.forward(G, lengths=r)
    q = kv.inverse(G, p.cx, p.cz)
    assert (float(q.r1), float(q.r2)) == pytest.approx(r, abs=1e-9)
    back = kv.forward(G, lengths=(q.r1, q.r2))
    assert abs(float(back.cx - p.cx)) < 1e-9 and abs(float(back.cz - p.cz)) < 1e-9


@given(lengths_in_stroke())
def test_fk_ik_round_trip_edge(r):
    p = kv.forward(G, lengths=r)
    q = kv.inverse(G, p.ex, p.ez, point="E")
    assert (float(q.theta1), float(q.theta2)) == pytest.approx((p.theta1, p.theta2), abs=1e-12)
    assert abs(float(q.ex - p.ex)) < 1e-9 and abs(float(q.ez - p.ez)) < 1e-9
    assert abs(float(q.cx - p.cx)) < 1e-9 and abs(float(q.cz - p.cz)) < 1e-9


@given(counts_in_stroke())
def test_ik_fk_round_trip_counts(e):
    x, z = kv.centre_from_counts(G, *e)
    e1, e2 = kv.counts_from_centre(G, x, z)
    # 1e-9 mm of position is 4e-7 counts at 0.0025 mm/count
    assert (float(e1), float(e2)) == pytest.approx(e, abs=1e-6)
    p = kv.inverse(G, x - G.L, z - G.R, frame="home")
    assert (float(p.e1), float(p.e2)) == pytest.approx(e, abs=1e-6)


@given(counts_in_stroke())
def test_fast_paths_agree_with_the_posture_record(e):
    p = kv.forward(G, counts=e)
    assert kv.centre_from_counts(G, *e) == pytest.approx((p.cx, p.cz), abs=1e-12)
    assert scalar.centre_from_counts(G, *e) == pytest.approx((p.cx, p.cz), abs=1e-12)
    assert scalar.counts_from_centre(G, float(p.cx), float(p.cz)) == \
        pytest.approx(kv.counts_from_centre(G, p.cx, p.cz), abs=1e-9)
    assert kv.edge_from_angles(G, p.theta1, p.theta2) == pytest.approx((p.ex, p.ez), abs=1e-12)
    assert kv.lengths_from_angles(G, p.theta1, p.theta2) == pytest.approx((p.r1, p.r2),
                                                                         abs=1e-9)
    assert kv.lengths_from_counts(G, *e) == pytest.approx((p.r1, p.r2), abs=1e-12)
    assert kv.counts_from_lengths(G, p.r1, p.r2) == pytest.approx(e, abs=1e-9)


@given(counts_in_stroke())
def test_scalar_path_gives_the_vectorized_bits(e):
    """The scalar path writes the kernels out inline: it must keep their operations exactly."""
    x, z = kv.centre_from_counts(G, *e)
    assert scalar.centre_from_counts(G, *e) == (float(x), float(z))
    assert scalar.counts_from_centre(G, float(x), float(z)) == \
        tuple(float(v) for v in kv.counts_from_centre(G, x, z))


# ------------------------------------------------------------------ independent loop closure
def _loop_closure_centre(g, r1, r2):
    """Solve |O1P1| = r1, |O2P2| = r2 for the angles numerically, then C by eq. 1."""
    o1, o2 = np.array(g.o1), np.array(g.o2)

    def residual(t):
        p = g.R * np.array([math.sin(t[0]), math.cos(t[0])])
        p1 = g.R1 * np.array([math.sin(t[0]), math.cos(t[0])])
        p2 = p + g.L2 * np.array([math.cos(t[1]), -math.sin(t[1])])
        return [np.linalg.norm(p1 - o1) - r1, np.linalg.norm(p2 - o2) - r2]

    sol = least_squares(residual, x0=[0.0, 0.0], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    t1, t2 = sol.x
    return g.R * math.sin(t1) + g.L * math.cos(t2), g.R * math.cos(t1) - g.L * math.sin(t2)


def test_fk_agrees_with_numerical_loop_closure():
    r1, r2 = random_lengths(200, seed=7)
    x, z = kv.centre_from_counts(G, *kv.counts_from_lengths(G, r1, r2))
    for i in range(len(r1)):
        xs, zs = _loop_closure_centre(G, r1[i], r2[i])
        assert abs(x[i] - xs) < 1e-9 and abs(z[i] - zs) < 1e-9


# ------------------------------------------------------------------ arrays
def test_batches_broadcast_and_blocks_agree():
    r1, r2 = random_lengths(20_000, seed=3)  # larger than one evaluation block
    x, _ = kv.centre_from_counts(G, *kv.counts_from_lengths(G, r1, r2))
    x2 = np.array([scalar.centre_from_counts(G, *map(float, kv.counts_from_lengths(
        G, a, b)))[0] for a, b in zip(r1[:50], r2[:50], strict=True)])
    assert np.abs(x[:50] - x2).max() < 1e-12
    p = kv.forward(G, lengths=(r1.reshape(100, 200), r2.reshape(100, 200)))
    assert p.cx.shape == (100, 200) and p.c_device.shape == (100, 200, 2)
    assert np.abs(p.cx.ravel() - x).max() < 1e-12
    # broadcasting: one r1 against a row of r2
    a, b = kv.angles_from_lengths(G, 180.0, np.array([140.0, 150.0, 160.0]))
    assert a.shape == b.shape == (3,) and a[1] == pytest.approx(0.0, abs=1e-12)
    # scalars in, scalars out
    assert np.ndim(kv.centre_from_counts(G, 0, 0)[0]) == 0


def test_nan_mode_marks_exactly_the_invalid_elements(g):
    x = np.array([200.0, 600.0, 250.0, 10.0])
    z = np.array([150.0, 0.0, 210.0, 0.0])  # ok, out of reach, out of stroke, inside the hole
    p = kv.inverse(g, x, z, on_invalid="nan")
    assert p.valid.tolist() == [True, False, False, False]
    assert np.isnan(p.e1[1:]).all() and not np.isnan(p.e1[0])
    e1, _ = kv.counts_from_centre(g, x, z, on_invalid="nan")
    assert np.isnan(e1).tolist() == [False, True, True, True]


# ------------------------------------------------------------------ refusals
def test_out_of_reach_outside(g):
    with pytest.raises(kv.UnreachableError) as info:
        kv.inverse(g, 400.0, 0.0)
    e = info.value
    assert not isinstance(e, kv.StrokeLimitError) and isinstance(e, ValueError)
    assert e.point == (400.0, 0.0) and e.excess == pytest.approx(50.0)
    assert "R + L = 350.0000 mm" in str(e) and "exceeded by 50.0000 mm" in str(e)


def test_out_of_reach_inside(g):
    with pytest.raises(kv.UnreachableError, match=r"\|R - L\| = 50\.0000 mm.*by 40\.0000 mm"):
        kv.angles_from_centre(g, 10.0, 0.0)
    with pytest.raises(kv.UnreachableError, match=r"\|OE\| >= \|R - Lc\|"):
        kv.inverse(g, 0.0, 20.0, point="E")


def test_stroke_exceeded_by_target(g):
    with pytest.raises(kv.StrokeLimitError) as info:
        kv.inverse(g, 50.0, 60.0, frame="home")
    e = info.value
    assert e.actuator == 1 and e.length == pytest.approx(231.8164, abs=1e-4)
    assert e.excess == pytest.approx(e.length - g.r1_max)
    assert "(50.0000, 60.0000) mm (home frame)" in str(e)
    assert "beyond the stroke [150, 210] mm by 21.8164 mm" in str(e)


def test_stroke_exceeded_by_counts(g):
    with pytest.raises(kv.StrokeLimitError, match=r"needs r2 = 250\.0000 mm, beyond the stroke "
                                                  r"\[120, 180\] mm by 70\.0000 mm"):
        kv.forward(g, counts=(0, 40_000))
    with pytest.raises(kv.StrokeLimitError, match=r"r1 = 140\.0000 mm, below the stroke"):
        kv.lengths_from_counts(g, -16_000, 0)


def test_batch_error_names_the_first_offender_and_the_count(g):
    with pytest.raises(kv.UnreachableError, match=r"element \(1,\) \(2 of 3 invalid\)") as info:
        kv.inverse(g, [0.0, 1.0, 200.0], [0.0, 40_000.0, 1.0], frame="home")
    assert info.value.index == (1,) and info.value.count == 2


def test_lengths_that_cannot_be_assembled():
    wide = G.replace(r1_min=50.0, r1_max=400.0, r2_min=10.0, r2_max=500.0)
    with pytest.raises(kv.UnreachableError, match=r"r1 = 340\.0000 mm cannot be assembled.*"
                                                  r"L1 \+ R1\] = \[96\.3331, 336\.3331\]"):
        kv.forward(wide, lengths=(340.0, 150.0))
    with pytest.raises(kv.UnreachableError, match=r"r2 = 400\.0000 mm cannot be assembled "
                                                  r"with r1 = 180\.0000 mm"):
        kv.angles_from_lengths(wide, 180.0, 400.0)


@pytest.mark.parametrize("call", [
    lambda g: kv.inverse(g, float("nan"), 0.0),
    lambda g: kv.forward(g, counts=([0, 1], [0, float("inf")])),
    lambda g: kv.centre_from_angles(g, float("nan"), 0.0),
    lambda g: scalar.counts_from_centre(g, float("nan"), 0.0),
])
def test_nan_is_refused_by_name(g, call):
    with pytest.raises(kv.InvalidInputError, match=r"must be finite, got (nan|inf)"):
        call(g)


def test_bad_arguments(g):
    with pytest.raises(kv.InvalidInputError, match="point must be 'C'"):
        kv.inverse(g, 200, 150, point="X")  # type: ignore[arg-type]
    with pytest.raises(kv.InvalidInputError, match="frame must be 'device' or 'home'"):
        kv.inverse(g, 200, 150, frame="robot")  # type: ignore[arg-type]
    with pytest.raises(kv.InvalidInputError, match="exactly one of counts, lengths or angles"):
        kv.forward(g, counts=(0, 0), lengths=(180, 150))
    with pytest.raises(kv.InvalidInputError, match="shapes do not broadcast"):
        kv.inverse(g, [200, 201], [150, 151, 152])
    with pytest.raises(kv.InvalidInputError, match="must be numeric"):
        kv.inverse(g, "abc", 150)
    with pytest.raises(kv.InvalidInputError, match="on_invalid must be 'raise' or 'nan'"):
        kv.inverse(g, 200, 150, on_invalid="ignore")  # type: ignore[arg-type]


def test_scalar_path_raises_the_same_errors(g):
    for call in (lambda: scalar.counts_from_centre(g, 400.0, 0.0),
                 lambda: scalar.centre_from_counts(g, 0.0, 40_000.0)):
        with pytest.raises(kv.UnreachableError) as a:
            call()
        assert "exceeded by" in str(a.value) or "beyond the stroke" in str(a.value)
