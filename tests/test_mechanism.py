"""The mechanism seam beyond the contract kit: the single-point path, the seam's refusals, frames
that stay put, ParameterSet, and the joint cutter's values against its direct functions and by
hand. The contract itself (both Jacobians against central differences, the inverse's round
trips, batches of parameter vectors, masking, copies, ...) is checked for every configuration
by kinverify.testing.check_mechanism in tests/test_check_mechanism.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

import kinverify as kv
from conftest import GEOMETRY
from kinverify.mechanism import AXES, resolve_parameters
from kinverify.testing import sample_postures

G_OFFSETS = GEOMETRY.replace(e1_offset=120.0, e2_offset=-75.0, kappa2=0.002)

MECHANISMS = {
    "joint cutter": lambda: kv.JointCutter(GEOMETRY),
    "joint cutter, offsets and unequal kappas": lambda: kv.JointCutter(G_OFFSETS),
    "five-bar": lambda: kv.FiveBar(a1=(0, 0), a2=(100, 0), proximal=(120, 120),
                                   distal=(150, 150)),
    "five-bar, asymmetric, other modes, offsets": lambda: kv.FiveBar(
        a1=(-10, 5), a2=(110, -3), proximal=(130, 115), distal=(160, 145), working_mode=-1,
        leg_modes=(-1, 1), offsets=(0.1, -0.05)),
    "five-bar, strokes and a home frame": lambda: kv.FiveBar(
        a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150),
        stroke=((0.0, math.pi), (0.0, math.pi)), frames={"home": (50.0, 200.0)}),
}


@pytest.fixture(params=sorted(MECHANISMS), scope="module")
def mech(request):
    return MECHANISMS[request.param]()


def valid_inputs(m, n: int, seed: int = 0) -> np.ndarray:
    """n random valid postures of a mechanism, drawn in its input box (the contract kit's)."""
    return sample_postures(m, n, rng=np.random.default_rng(seed))


# ------------------------------------------------------------------ the protocol
def test_a_planar_mechanism_places_its_point_in_two_axes_of_space(mech):
    """The rest of the contract (Jacobians, round trips, batches, masking, copies, ...) is
    checked by kinverify.testing.check_mechanism: tests/test_check_mechanism.py."""
    assert isinstance(mech, kv.Mechanism) and isinstance(mech, kv.PlanarMechanism)
    assert {o.name for o in mech.outputs} <= set(AXES) and len(mech.outputs) == 2
    assert len(mech.inputs) == 2 and all(c.unit for c in (*mech.inputs, *mech.outputs))


def test_single_point_path_matches_the_batch(mech):
    q = valid_inputs(mech, 50, seed=11)
    points, _ = mech.forward(q)
    inputs, _ = mech.inverse(points)
    for i in range(len(q)):
        one = mech.forward_one(float(q[i, 0]), float(q[i, 1]))
        assert type(one[0]) is float and one == tuple(points[i])  # the batch's bits
        assert mech.inverse_one(*one) == tuple(inputs[i])


def test_single_point_path_raises_the_batch_error(mech):
    with pytest.raises(kv.KinverifyError) as batch:
        mech.checked_inverse(np.array([1e5, 1e5]))
    with pytest.raises(type(batch.value)) as one:
        mech.inverse_one(1e5, 1e5)
    assert str(one.value) == str(batch.value)


def test_unreachable_targets_are_masked_by_the_inverse(mech):
    """Far away, and at the base pivot (inside every reach's inner circle)."""
    q, ok = mech.inverse(np.array([[1e6, 1e6], [0.0, 0.0]]))
    assert not ok.any() and np.isnan(q).all()


def test_shapes_are_checked(mech):
    with pytest.raises(kv.InvalidInputError, match=r"shape \(\.\.\., 2\)"):
        mech.forward(np.zeros(3))
    with pytest.raises(kv.InvalidInputError, match="params must have shape"):
        mech.forward(np.zeros(2), np.zeros(3))
    with pytest.raises(kv.InvalidInputError, match="params must be finite"):
        mech.forward(np.zeros(2), np.full(len(mech.parameters), np.nan))
    with pytest.raises(kv.InvalidInputError, match="not this mechanism's"):
        other = kv.ParameterSet((kv.Parameter("zz", "mm", 1.0),))
        resolve_parameters(mech.parameters, other)


def test_frames_do_not_move_with_parameters(mech):
    v = mech.parameters.to_vector()
    v = v + np.where(v != 0, 1e-2 * np.abs(v), 1e-2)
    changed = mech.with_parameters(v)
    assert changed.frames == mech.frames
    assert np.array_equal(changed.parameters.to_vector(), v)


# ------------------------------------------------------------------ ParameterSet
def test_parameter_set_by_name_and_vector():
    ps = kv.JointCutter(GEOMETRY).parameters
    assert ps.names == ("R", "L", "L2", "R1", "r1_home", "Rc", "kappa1", "kappa2", "e1_offset",
                        "e2_offset")
    assert ps["R"].nominal == 150.0 and ps["kappa1"].unit == "mm/count" and ps[0] is ps["R"]
    v = ps.to_vector()
    ps2 = ps.with_vector(v * 2)
    assert np.array_equal(ps2.to_vector(), v * 2) and ps2.names == ps.names
    assert ps.with_values(R=151.0)["R"].nominal == 151.0
    assert "R" in ps and "Q" not in ps
    with pytest.raises(kv.InvalidInputError, match=r"unknown parameter 'Q' \(known: R, L, "):
        ps.index("Q")
    with pytest.raises(kv.InvalidInputError, match="expected 10 parameter values"):
        ps.with_vector([1.0, 2.0])
    with pytest.raises(kv.InvalidInputError, match="must be a finite number"):
        ps.with_vector(np.full(10, np.nan))


def test_parameter_tolerances_fixed_and_repr():
    ps = kv.load_mechanism().parameters  # the default device file states tolerances
    assert ps["R"].tolerance == 0.1 and ps["R"].tolerance_kind == "band"
    assert ps["R"].standard_uncertainty == pytest.approx(0.1 / math.sqrt(3), rel=1e-15)
    u = kv.Parameter("L", "mm", 200.0, tolerance=0.05, tolerance_kind="standard")
    assert u.standard_uncertainty == 0.05
    assert np.isnan(kv.JointCutter(GEOMETRY).parameters.standard_uncertainties()).all()
    held = ps.fix("Rc", "kappa1")
    assert held["Rc"].fixed and not held["R"].fixed
    assert held.free.tolist() == [n not in ("Rc", "kappa1") for n in ps.names]
    assert not held.release("Rc")["Rc"].fixed
    text = repr(held)
    assert "Rc" in text and "+/- 0.1" in text and "fixed" in text and "free" in text


@pytest.mark.parametrize(("make", "message"), [
    (lambda: kv.Parameter("", "mm", 1.0), "a parameter name must be a word"),
    (lambda: kv.Parameter("R", "mm", float("inf")), "parameter R must be a finite number"),
    (lambda: kv.Parameter("R", "mm", 1.0, tolerance=-1.0), "tolerance of R must be >= 0"),
    (lambda: kv.Parameter("R", "mm", 1.0, tolerance_kind="gauss"), "must be 'band' or"),
    (lambda: kv.ParameterSet((kv.Parameter("R", "mm", 1.0), kv.Parameter("R", "mm", 2.0))),
     "parameter 'R' appears twice"),
])
def test_bad_parameters_are_refused(make, message):
    with pytest.raises(kv.InvalidInputError, match=message):
        make()


# ------------------------------------------------------------------ the joint cutter's values
def test_joint_cutter_seam_equals_the_direct_functions():
    m = kv.JointCutter(G_OFFSETS)
    q = valid_inputs(m, 5000, seed=6)
    p, _ = m.forward(q)
    x, z = kv.centre_from_counts(G_OFFSETS, q[:, 0], q[:, 1])
    assert np.array_equal(p[:, 0], x) and np.array_equal(p[:, 1], z)
    e1, e2 = kv.counts_from_centre(G_OFFSETS, x, z)
    qi, _ = m.inverse(p)
    assert np.array_equal(qi[:, 0], e1) and np.array_equal(qi[:, 1], e2)
    from kinverify.joint_cutter.velocity import counts_jacobian

    post = kv.forward(G_OFFSETS, counts=(q[:, 0], q[:, 1]))
    np.testing.assert_allclose(m.jacobian_inputs(q), counts_jacobian(G_OFFSETS, post.theta1,
                                                                     post.theta2), rtol=1e-9)


def test_encoder_offsets_shift_the_home_posture():
    g = G_OFFSETS
    m = kv.JointCutter(g)
    assert m.home_inputs.tolist() == [-120.0, 75.0]
    p, ok = m.forward(m.home_inputs)
    assert bool(ok) and p.tolist() == pytest.approx([g.L, g.R], abs=1e-12)  # C at home
    plain = kv.JointCutter(g.replace(e1_offset=0.0, e2_offset=0.0))
    q = valid_inputs(m, 50, seed=7)
    np.testing.assert_allclose(m.forward(q)[0], plain.forward(q + np.array([120.0, -75.0]))[0],
                               atol=1e-9)


def test_joint_cutter_parameter_jacobian_at_home_by_hand():
    """At home (theta = 0, E = 0): lengthening R lifts C straight up (r2 = R grows with it,
    the rectangle O O2 P2 P stays one), L pushes it along x, kappa does nothing (E = 0), Rc
    never moves C, and an encoder offset acts like its count."""
    m = kv.JointCutter(GEOMETRY)
    j = m.jacobian_params(m.home_inputs)
    col = dict(zip(m.parameters.names, j.T, strict=True))
    assert col["R"].tolist() == pytest.approx([0.0, 1.0], abs=1e-12)
    assert col["L"].tolist() == pytest.approx([1.0, 0.0], abs=1e-12)
    assert col["kappa1"].tolist() == pytest.approx([0.0, 0.0], abs=1e-12)
    assert col["Rc"].tolist() == [0.0, 0.0]
    ji = m.jacobian_inputs(m.home_inputs)
    np.testing.assert_allclose(col["e1_offset"], ji[:, 0], rtol=1e-12)
    np.testing.assert_allclose(col["e2_offset"], ji[:, 1], rtol=1e-12)


def test_a_mechanism_refuses_tolerances_of_parameters_it_lacks():
    other = kv.ParameterSet((kv.Parameter("l99", "mm", 1.0, tolerance=0.1),))
    with pytest.raises(kv.InvalidInputError, match=r"unknown parameter 'l99' of the five-bar "
                                                   r"\(known: a1x, a1y"):
        kv.FiveBar(a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150),
                   parameters=other)
    with pytest.raises(kv.InvalidInputError, match="unknown parameter 'l99' of the joint cutter"):
        kv.JointCutter(GEOMETRY, parameters=other)
    with pytest.raises(kv.InvalidInputError, match="built from one parameter vector"):
        kv.JointCutter(GEOMETRY).with_parameters(np.zeros((2, 10)))


def test_index_finds_a_name_or_the_parameter_itself():
    ps = kv.JointCutter(GEOMETRY).parameters
    assert ps.index("L") == ps.index(ps[1]) == 1
    with pytest.raises(kv.InvalidInputError, match="unknown parameter 'zz'"):
        ps.index(kv.Parameter("zz", "mm", 1.0))


def test_tolerances_given_with_another_nominal_value_are_refused():
    ps = kv.JointCutter(GEOMETRY).parameters.with_values(R=151.0)
    with pytest.raises(kv.InvalidInputError, match=r"parameter R = 151\.0 disagrees with the "
                                                   r"joint cutter's geometry \(150\.0\)"):
        kv.JointCutter(GEOMETRY, parameters=ps)
    jc = kv.load_mechanism()
    moved = jc.replace(geometry=GEOMETRY.replace(R=151.0))  # tolerances follow, values change
    assert moved.parameters["R"].nominal == 151.0 and moved.parameters["R"].tolerance == 0.1


@pytest.mark.parametrize("bad", ["x", [1.0], 1 + 0j, 10**400, True, None])
def test_single_point_path_refuses_what_is_not_one_number(mech, bad):
    with pytest.raises(kv.InvalidInputError):
        mech.forward_one(bad, 0.0)
    with pytest.raises(kv.InvalidInputError):
        mech.inverse_one(0.0, bad)
