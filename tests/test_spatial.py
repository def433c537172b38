"""The seam generalised: a mechanism whose point moves in space, written against the protocol
alone (the plug-in tests/plugins/kinverify_spatial), through design, calibration, GUM, Monte
Carlo and the report, with and without an analytic inverse; from the library and, installed
beside kinverify, from the command line."""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest

import kinverify as kv
from calsim import campaign
from conftest import PLUGINS
from kinverify.calibration.design import candidate_postures
from kinverify.campaign.design import design_campaign
from kinverify.errors import InvalidInputError, UnreachableError
from kinverify.mechanism import (
    DESCRIBE_KEYS,
    Coordinate,
    MechanismBase,
    as_mechanism,
    has_inverse,
    numeric_inverse,
)
from kinverify.testing import CHECK_NAMES, mechanism_checks
from kinverify.uncertainty import position_budget
from kinverify.uncertainty.gum import coverage_chi2, gum
from kinverify.uncertainty.montecarlo import monte_carlo

sys.path.insert(0, str(PLUGINS / "kinverify_spatial"))   # the plug-in's module, as a library
from kinverify_spatial import NAMES, BlindGantry, SpatialGantry

TRUE = np.array([1.0005, 0.9997, 1.0002, 0.3, -0.2, 0.1, 4e-4, -3e-4, 2e-4])


@pytest.fixture(params=[SpatialGantry, BlindGantry], ids=["analytic", "numeric"])
def gantry(request):
    return request.param()


def test_a_protocol_object_is_seen_through_the_base(gantry):
    mech = as_mechanism(gantry)
    assert isinstance(mech, MechanismBase) and isinstance(gantry, kv.Mechanism)
    assert as_mechanism(mech) is mech
    assert mech.space_axes == (0, 1, 2)
    assert mech.inverse_method == ("analytic" if isinstance(gantry, SpatialGantry)
                                   else "numeric")
    assert set(DESCRIBE_KEYS) <= set(mech.describe())
    assert [o["name"] for o in mech.describe()["outputs"]] == ["x", "y", "z"]
    np.testing.assert_array_equal(mech.embed([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(mech.home_inputs, [250.0, 250.0, 250.0])
    with pytest.raises(InvalidInputError, match=r"lacks name, .*forward, .*describe"):
        as_mechanism(object())


def test_numeric_inverse_agrees_with_the_analytic_one():
    mech = SpatialGantry().with_parameters(TRUE)
    q = np.random.default_rng(5).uniform(10, 490, (200, 3))
    p, ok = mech.forward(q)
    assert ok.all()
    qa, oka = mech.inverse(p)
    qn, okn = numeric_inverse(mech, p)
    assert oka.all() and okn.all()
    np.testing.assert_allclose(qn, q, atol=1e-8)
    np.testing.assert_allclose(qa, q, atol=1e-9)
    # out of the input box: masked, never raised
    qn, okn = numeric_inverse(mech, [[-50.0, 0.0, 0.0], [np.nan, 1.0, 1.0]])
    assert not okn.any() and np.isnan(qn).all()


def test_without_an_inverse_the_checked_inverse_says_so():
    mech = as_mechanism(BlindGantry())
    assert not has_inverse(BlindGantry()) and has_inverse(SpatialGantry())
    with pytest.raises(UnreachableError, match="no analytic inverse"):
        mech.checked_inverse([600.0, 10.0, 10.0])
    with pytest.raises(UnreachableError, match=r"input q2 = 600 mm is outside its range "
                                               r"\[0, 500\] mm"):
        mech.checked_forward([10.0, 600.0, 10.0])
    np.testing.assert_allclose(mech.checked_inverse([10.0, 20.0, 30.0]), [10.0, 20.0, 30.0],
                               atol=1e-9)


def test_a_factorial_campaign_in_space_has_eight_corners(gantry):
    plan = design_campaign(gantry, replicates=2, center=3, rng=np.random.default_rng(1),
                           levels={"x": (100, 400), "y": (50, 450), "z": (200, 300)})
    corners = {p for p, r in zip(plan.point, plan.role, strict=True) if r == "corner"}
    assert corners == {str(k) for k in range(1, 9)}
    assert plan.point.count("9") == 3 and len(plan.point) == 8 * 2 + 3
    placed, ok = gantry.forward(plan.inputs)
    assert ok.all()
    np.testing.assert_allclose(plan.nominal, placed, atol=1e-9)   # the device frame, 3-D
    lows = {tuple(n) for n in plan.nominal}
    assert (100.0, 50.0, 200.0) in lows and (400.0, 450.0, 300.0) in lows
    auto = design_campaign(gantry, replicates=2, rng=np.random.default_rng(1), margin=5.0)
    for lo, hi in auto.levels.values():
        assert 5.0 - 1e-6 <= lo < hi <= 495.0 + 1e-6


def test_candidate_postures_grid_the_input_box(gantry):
    q, placed = candidate_postures(gantry, 1000, margin=10.0)
    assert 900 <= len(q) <= 1400
    assert q.min() >= 10.0 - 1e-9 and q.max() <= 490.0 + 1e-9
    np.testing.assert_allclose(gantry.forward(q)[0], placed, atol=1e-9)


def test_calibration_in_space_finds_the_truth_and_what_the_frame_absorbs(gantry):
    truth = gantry.with_parameters(TRUE)
    q = np.random.default_rng(2).uniform(20, 480, (40, 3))
    m = campaign(gantry, truth, q, noise=0.01, seed=3)
    cal = kv.calibrate(m, gantry)
    est = {n: cal.parameters[n].estimate for n in cal.estimated}
    se = {n: cal.parameters[n].std_error for n in cal.estimated}
    # the zero offsets are a translation of the whole point: the frame absorbs them
    assert set(cal.estimated) == {"s1", "s2", "s3", "gxy", "gxz", "gyz"}
    for name in est:
        k = NAMES.index(name)
        assert abs(est[name] - TRUE[k]) < 5 * se[name], name
    assert cal.gain


def test_gum_and_monte_carlo_agree_in_space(gantry):
    mech = as_mechanism(gantry)
    budget = position_budget(mech)
    q = np.array([100.0, 200.0, 300.0])
    g = gum(mech, budget, q)
    assert g.axes == ("x", "y", "z")
    # z = s3 (q3 - o3): u(z)^2 = (q3 u(s3))^2 + u(o3)^2, rectangular bands (t / sqrt 3)
    u_z = math.hypot(300.0 * 2e-4 / math.sqrt(3), 0.5 / math.sqrt(3))
    assert g.u[2] == pytest.approx(u_z, rel=1e-9)
    assert len(g.ellipse_axes) == 3 and math.isnan(float(g.ellipse_angle))
    assert coverage_chi2(3) == pytest.approx(7.8147, abs=1e-4)
    mc = monte_carlo(mech, budget, q, trials=20_000, seed=4)
    np.testing.assert_allclose(mc.std, g.u, rtol=0.03)


def test_the_report_of_a_spatial_mechanism(tmp_path, gantry):
    truth = gantry.with_parameters(TRUE)
    q = np.random.default_rng(2).uniform(20, 480, (6, 3))
    m = campaign(gantry, truth, q, noise=0.01, seed=3, replicates=3, rotation_deg=(0, 0, 0),
                 translation=(0, 0, 0))
    report = kv.verify(m, gantry, out=tmp_path / "rep", tolerance=1.0)
    doc = json.loads((tmp_path / "rep" / "results.json").read_text())
    assert doc["workspace"] is None
    assert [o["name"] for o in doc["device"]["outputs"]] == ["x", "y", "z"]
    figures = {p.stem for p in (tmp_path / "rep" / "figures").iterdir()}
    assert "workspace" not in figures and "uncertainty_map" not in figures
    assert "error_order" in figures
    # the truth's errors: the model's error at each commanded posture, in 3-D
    predicted = truth.forward(m.inputs)[0]
    nominal = gantry.forward(m.inputs)[0]
    expected = np.linalg.norm(predicted - nominal, axis=1)
    assert max(doc["analysis"]["error"]["max"], 0) == pytest.approx(expected.max(), abs=0.05)
    assert "not a planar mechanism" in (tmp_path / "rep" / "report.html").read_text()
    assert report.verdict is not None


class _Markers(BlindGantry):
    """The gantry carrying two markers: six outputs, A.x ... B.z."""

    @property
    def outputs(self):
        return tuple(Coordinate(f"{m}.{a}", "mm") for m in "AB" for a in "xyz")


def test_several_points_per_posture_are_refused_by_the_analyses_in_one_line():
    with pytest.raises(InvalidInputError, match="one point per posture"):
        design_campaign(_Markers(), replicates=2)


@pytest.mark.parametrize("check", CHECK_NAMES)
@pytest.mark.parametrize("make", [SpatialGantry, BlindGantry,
                                  lambda: as_mechanism(SpatialGantry()),
                                  lambda: as_mechanism(BlindGantry())],
                         ids=["analytic", "numeric", "analytic, adapted", "numeric, adapted"])
def test_the_spatial_gantry_keeps_the_contract(spatial, make, check):
    dict(mechanism_checks(make()))[check]()


def test_the_condition_number_of_a_spatial_jacobian_is_its_singular_values_ratio():
    from kinverify._linalg import condition_number

    mech = SpatialGantry().with_parameters(TRUE)
    j = mech.jacobian_inputs(np.random.default_rng(3).uniform(10, 490, (50, 3)))
    np.testing.assert_allclose(condition_number(j), np.linalg.cond(j), rtol=1e-12)
    masked = condition_number(mech.jacobian_inputs([[-1.0, 0.0, 0.0]]))
    assert np.isnan(masked).all() and condition_number(np.zeros((3, 3))) == np.inf


def test_the_input_grid_covers_the_box_shrunk_by_the_margin():
    mech = as_mechanism(SpatialGantry())
    q = mech.input_grid(1000, margin=10.0)
    assert q.shape == (10 ** 3, 3)                      # ceil(1000^(1/3)) values per input
    np.testing.assert_array_equal(q.min(axis=0), [10.0] * 3)
    np.testing.assert_array_equal(q.max(axis=0), [490.0] * 3)
    with pytest.raises(InvalidInputError, match=r"a margin of 250 .* leaves no range"):
        mech.input_grid(100, margin=250.0)
    free = kv.FiveBar(a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150))
    span = free.input_grid(4)                           # no strokes: +/-1000 rad about 0
    assert span.shape == (4, 2) and span.min() == -free.UNBOUNDED_SPAN
