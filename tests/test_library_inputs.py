"""Bad input through the library: a specific InvalidInputError naming the value, never NaN
passed through, a value silently dropped or a TypeError from deep inside (issue 13, item 10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import kinverify as kv
from kinverify.errors import DeviceFileError, InvalidInputError
from kinverify.joint_cutter import load_device, load_geometry, scalar
from kinverify.joint_cutter.velocity import joint_rates

G = kv.default_geometry()


@pytest.mark.parametrize("f", [kv.device_from_home, kv.home_from_device])
@pytest.mark.parametrize(("x", "z", "match"), [
    (math.nan, 1.0, "x must be finite"),
    ([1.0, math.inf], [0.0, 0.0], "x must be finite"),
    (1.0, [0.0, math.nan], "z must be finite"),
    (np.zeros(3), np.zeros(2), "shapes do not broadcast"),
    ("a", 1.0, "must be numeric"),
])
def test_frame_changes_refuse_nan_and_shapes(f, x, z, match):
    with pytest.raises(InvalidInputError, match=match):
        f(G, x, z)


def test_frame_changes_round_trip_and_broadcast():
    x, z = np.array([[1.0], [2.0]]), np.array([3.0, 4.0, 5.0])
    dx, dz = kv.device_from_home(G, x, z)
    assert dx.shape == dz.shape == (2, 3)
    hx, hz = kv.home_from_device(G, dx, dz)
    assert np.array_equal(hx, np.broadcast_to(x, (2, 3)))
    assert np.array_equal(hz, np.broadcast_to(z, (2, 3)))


@pytest.mark.parametrize(("kw", "match"), [
    ({"counts": (0, 0, 12345)}, r"counts must be a pair \(e1, e2\), got 3 values"),
    ({"lengths": (180.0,)}, r"lengths must be a pair \(r1, r2\), got 1 values"),
    ({"angles": 0.1}, r"angles must be a pair"),
    ({"counts": "12"}, r"counts must be a pair"),
])
def test_forward_takes_exactly_a_pair(kw, match):
    with pytest.raises(InvalidInputError, match=match):
        kv.forward(G, **kw)


@pytest.mark.parametrize("f", [scalar.centre_from_counts, scalar.counts_from_centre])
@pytest.mark.parametrize("bad", [[0.0], np.array([1.0, 2.0]), "12", None])
def test_the_single_point_path_refuses_anything_but_one_number(f, bad):
    with pytest.raises(InvalidInputError, match="must be one number"):
        f(G, bad, 0.0)


def test_the_single_point_path_agrees_with_the_batch_one():
    x, z = scalar.centre_from_counts(G, 8620.0, 5413.0)
    post = kv.forward(G, counts=(8620.0, 5413.0))
    assert (x, z) == pytest.approx((float(post.cx), float(post.cz)), abs=1e-12)


@pytest.mark.parametrize("bad", [-1, 0.5, math.nan, "10", True])
def test_max_condition_is_a_condition_number(bad):
    with pytest.raises(InvalidInputError, match="max_condition must be a number >= 1"):
        joint_rates(G, 0.1, 0.2, 1.0, 0.0, max_condition=bad)


# ------------------------------------------------------------------ the joint cutter's guard
# Every public function of kinverify.joint_cutter takes coordinates as real numbers only: a
# numeric text, a bool, a masked array (its mask would be dropped), an array of objects, None
# or a mapping is refused by name, as the seam refuses it (issue 22, item 20).
from kinverify.joint_cutter import frames, kinematics, velocity, workspace  # noqa: E402
from kinverify.joint_cutter.drive import SERVO_KEYS, ServoParameters  # noqa: E402

T1, T2 = kinematics.angles_from_lengths(G, G.r1_home, G.R)
NOT_NUMBERS = {
    "numeric text": ("12.5", "the text '12.5'"),
    "numeric texts": (["8620", "5413"], "an array of texts"),
    "bytes": (b"1", "the text b'1'"),
    "bool": (True, "True"),
    "bools": (np.array([True, False]), "an array of bools"),
    "masked": (np.ma.masked_array([1.0, 2.0], mask=[True, False]), "a masked array"),
    "objects": (np.array([1.0, 2.0], dtype=object), "an array of Python objects"),
    "None": (None, "None"),
    "dict": ({"x": 1.0}, "dict {"),
    "complex": (1 + 2j, "complex (1+2j)"),
    "ragged": ([[1.0, 2.0], [3.0]], "not numbers of one shape"),
    "huge int": (10**400, "beyond the range of a float"),
}
# (function of one coordinate, the argument's name in the message)
COORDINATE_FUNCTIONS = {
    "lengths_from_counts": (lambda a: kinematics.lengths_from_counts(G, a, 0.0), "e1"),
    "counts_from_lengths": (lambda a: kinematics.counts_from_lengths(G, G.r1_home, a), "r2"),
    "angles_from_lengths": (lambda a: kinematics.angles_from_lengths(G, a, G.R), "r1"),
    "lengths_from_angles": (lambda a: kinematics.lengths_from_angles(G, T1, a), "theta2"),
    "centre_from_angles": (lambda a: kinematics.centre_from_angles(G, a, T2), "theta1"),
    "edge_from_angles": (lambda a: kinematics.edge_from_angles(G, T1, a), "theta2"),
    "angles_from_centre": (lambda a: kinematics.angles_from_centre(G, a, G.R), "x"),
    "angles_from_edge": (lambda a: kinematics.angles_from_edge(G, G.L, a), "z"),
    "centre_from_counts": (lambda a: kinematics.centre_from_counts(G, a, 0.0), "e1"),
    "counts_from_centre": (lambda a: kinematics.counts_from_centre(G, G.L, a), "z"),
    "in_stroke": (lambda a: kinematics.in_stroke(G, a, G.R), "r1"),
    "forward": (lambda a: kv.forward(G, counts=(0.0, a)), "e2"),
    "forward angles": (lambda a: kv.forward(G, angles=(a, T2)), "theta1"),
    "inverse": (lambda a: kv.inverse(G, a, G.R), "x"),
    "inverse home": (lambda a: kv.inverse(G, 0.0, a, frame="home"), "z"),
    "task_jacobian": (lambda a: velocity.task_jacobian(G, a, T2), "theta1"),
    "actuator_jacobian": (lambda a: velocity.actuator_jacobian(G, T1, a), "theta2"),
    "lengths_jacobian": (lambda a: velocity.lengths_jacobian(G, a, T2), "theta1"),
    "counts_jacobian": (lambda a: velocity.counts_jacobian(G, a, T2), "theta1"),
    "singularity": (lambda a: velocity.singularity(G, T1, a), "theta2"),
    "joint_rates": (lambda a: velocity.joint_rates(G, T1, T2, a, 0.0), "vx"),
    "actuator_rates": (lambda a: velocity.actuator_rates(G, T1, T2, 0.0, a), "vz"),
    "joint_rates_from_actuator_rates": (
        lambda a: velocity.joint_rates_from_actuator_rates(G, T1, T2, a, 0.0), "r1dot"),
    "velocity_from_actuator_rates": (
        lambda a: velocity.velocity_from_actuator_rates(G, T1, T2, 0.0, a), "r2dot"),
    "device_from_home": (lambda a: frames.device_from_home(G, a, 0.0), "x"),
    "home_from_device": (lambda a: frames.home_from_device(G, 0.0, a), "z"),
    "Workspace.contains": (
        lambda a: workspace.workspace(G, edge_points=4, grid=2).contains(a, G.R), "x"),
    "seam forward": (lambda a: kv.JointCutter(G).forward(a), "inputs"),
    "seam inverse": (lambda a: kv.JointCutter(G).inverse(a), "points"),
    "seam actuator_rates": (lambda a: kv.JointCutter(G).actuator_rates(a), "input_rates"),
}


@pytest.mark.parametrize("bad", NOT_NUMBERS, ids=list(NOT_NUMBERS))
@pytest.mark.parametrize("function", COORDINATE_FUNCTIONS, ids=list(COORDINATE_FUNCTIONS))
def test_every_joint_cutter_function_takes_real_numbers_only(function, bad):
    f, name = COORDINATE_FUNCTIONS[function]
    value, said = NOT_NUMBERS[bad]
    if function.startswith("seam") and bad in ("dict", "None", "bool", "huge int", "bytes",
                                                "numeric text", "complex"):
        value = [value, value]    # the seam takes (..., 2): the same value in a pair
        said = {"bool": "an array of bools", "numeric text": "an array of texts",
                "bytes": "an array of bytes", "complex": "an array of complex numbers",
                "None": "an array of Python objects", "dict": "an array of Python objects",
                "huge int": "beyond the range of a float"}[bad]
    with pytest.raises(InvalidInputError, match=rf"^{name} must be numeric \(floats or "
                                                 r"integers: a number, a list or a numpy "
                                                 rf"array of them\), got .*{_re(said)}") as e:
        f(value)
    assert e.value.name == name


def _re(text: str) -> str:
    import re

    return re.escape(text)


@pytest.mark.parametrize("value", [np.float32(8620.0), np.int64(8620), 8620, [8620.0],
                                   np.arange(3.0) + 8620, (8620.0,)])
def test_numbers_of_any_real_type_and_shape_are_taken(value):
    x, z = kinematics.centre_from_counts(G, value, 5413.0)
    want = kinematics.centre_from_counts(G, 8620.0 + np.asarray(value, float) - 8620.0, 5413.0)
    assert np.array_equal(x, want[0]) and np.array_equal(z, want[1])


@pytest.mark.parametrize("g", [None, {}, {"R": 150.0}, "default", 5, kv.JointCutter(G)])
@pytest.mark.parametrize("call", [
    lambda g: kv.forward(g, counts=(0.0, 0.0)),
    lambda g: kv.inverse(g, G.L, G.R),
    lambda g: kinematics.centre_from_counts(g, 0.0, 0.0),
    lambda g: kinematics.lengths_from_counts(g, 0.0, 0.0),
    lambda g: kinematics.angles_from_centre(g, G.L, G.R),
    lambda g: kinematics.in_stroke(g, G.r1_home, G.R),
    lambda g: scalar.centre_from_counts(g, 0.0, 0.0),
    lambda g: scalar.counts_from_centre(g, G.L, G.R),
    lambda g: velocity.task_jacobian(g, T1, T2),
    lambda g: velocity.singularity(g, T1, T2),
    lambda g: velocity.joint_rates(g, T1, T2, 1.0, 0.0),
    lambda g: workspace.workspace(g),
    lambda g: frames.device_from_home(g, 0.0, 0.0),
    lambda g: kv.JointCutter(g),
], ids=["forward", "inverse", "centre_from_counts", "lengths_from_counts", "angles_from_centre",
        "in_stroke", "scalar.centre_from_counts", "scalar.counts_from_centre", "task_jacobian",
        "singularity", "joint_rates", "workspace", "device_from_home", "JointCutter"])
def test_a_geometry_that_is_not_one_is_named(call, g):
    with pytest.raises(InvalidInputError, match=r"must be a DeviceGeometry \(kinverify\."
                                                r"default_geometry\(\), load_geometry") as e:
        call(g)
    assert e.value.name == "g"
    if isinstance(g, kv.JointCutter):
        assert "give its .geometry" in str(e.value)


@pytest.mark.parametrize("bad", [True, np.True_, "12", None, [1.0, 2.0], np.array(1.0),
                                 np.ma.masked_array(8620.0), 1 + 0j, 10**400])
@pytest.mark.parametrize("f", [scalar.centre_from_counts, scalar.counts_from_centre])
def test_the_single_point_path_refuses_bools_and_masks_too(f, bad):
    with pytest.raises(InvalidInputError, match=r"must be one number|beyond the range"):
        f(G, 8620.0, bad)


@pytest.mark.parametrize("value", [np.float64(8620.0), np.float32(8620.0), 8620,
                                   np.int64(8620)])
def test_the_single_point_path_takes_every_real_number_type(value):
    want = scalar.centre_from_counts(G, 8620.0, 5413.0)
    got = scalar.centre_from_counts(G, value, 5413.0)
    assert got == want and all(type(c) is float for c in got)


# ------------------------------------------------------------------ condition numbers
def test_the_condition_number_is_the_singular_values_ratio():
    # diag(3, 1) rotated: singular values 3 and 1, whatever the rotation
    c, s = np.cos(0.3), np.sin(0.3)
    rot = np.array([[c, -s], [s, c]])
    j = rot @ np.diag([3.0, 1.0]) @ rot.T
    assert velocity.condition_number(j) == pytest.approx(3.0, rel=1e-12)
    batch = np.stack([j, np.eye(2), 2.0 * np.eye(2)])
    assert velocity.condition_number(batch) == pytest.approx([3.0, 1.0, 1.0], rel=1e-12)


@pytest.mark.parametrize("j", [np.zeros((2, 2)), np.array([[1.0, 2.0], [2.0, 4.0]]),
                               np.array([[0.0, 0.0], [0.0, 5.0]])])
def test_a_singular_jacobian_has_an_infinite_condition_number(j):
    # the all-zero matrix too: singular, as numpy.linalg.cond says
    assert velocity.condition_number(j) == np.inf
    assert np.linalg.cond(j) > 1e15


@pytest.mark.parametrize(("j", "match"), [
    (np.full((2, 2), np.nan), "j must be finite"),
    (np.array([[[1.0, 0.0], [0.0, 1.0]], [[np.inf, 0.0], [0.0, 1.0]]]),
     r"j must be finite \(element \(1,\)\)"),
    (np.eye(3), r"shape \(\.\.\., 2, 2\), got shape \(3, 3\)"),
    (np.ones(2), r"got shape \(2,\)"),
    (np.ones((2, 2, 3)), r"got shape \(2, 2, 3\)"),
    (1.0, r"got shape \(\)"),
    ("[[1, 0], [0, 1]]", "must be numeric"),
    (np.ma.masked_array(np.eye(2)), "a masked array"),
    (np.eye(2, dtype=bool), "an array of bools"),
    (None, "got None"),
])
def test_a_condition_number_of_what_is_not_a_jacobian_is_refused(j, match):
    with pytest.raises(InvalidInputError, match=match) as e:
        velocity.condition_number(j)
    assert e.value.name == "j"


@pytest.mark.parametrize("bad", [math.nan, math.inf, "0.1", True, None])
def test_singularity_refuses_angles_that_are_not_finite_numbers(bad):
    with pytest.raises(InvalidInputError, match="theta1 must be"):
        velocity.singularity(G, bad, T2)


def test_a_max_condition_of_any_real_type_is_taken():
    w = velocity.joint_rates(G, T1, T2, 1.0, 0.0, max_condition=np.int64(10**6))
    assert w == velocity.joint_rates(G, T1, T2, 1.0, 0.0, max_condition=1e6)


# ------------------------------------------------------------------ workspace, polygons
@pytest.mark.parametrize(("kw", "match"), [
    ({"edge_points": 0}, "edge_points must be a whole number from 1 to 1,000,000, got 0"),
    ({"edge_points": -5}, "edge_points must be a whole number from 1 to 1,000,000, got -5"),
    ({"edge_points": 2.5}, "edge_points must be a whole number .* got 2.5"),
    ({"edge_points": True}, "edge_points must be a whole number .* got True"),
    ({"edge_points": 10**7}, "edge_points must be a whole number .* got 10000000"),
    ({"grid": 81.0}, "grid must be a whole number from 2 to 1,000, got 81.0"),
    ({"grid": 1}, "grid must be a whole number from 2 to 1,000, got 1"),
    ({"grid": "9"}, "grid must be a whole number .* got '9'"),
    ({"grid": None}, "grid must be a whole number .* got None"),
    ({"stroke": ((150.0, 200.0),)}, r"stroke must be \(\(r1_min, r1_max\), \(r2_min, "
                                    r"r2_max\)\) in mm, shape \(2, 2\), got shape \(1, 2\)"),
    ({"stroke": "150,200"}, "stroke must be numeric"),
    ({"stroke": ((200.0, 160.0), (140.0, 160.0))}, "stroke of r1 must be two finite lengths, "
                                                   "the first below the second"),
    ({"stroke": ((160.0, 200.0), (140.0, math.nan))}, "stroke of r2 must be two finite"),
    ({"stroke": ((100.0, 200.0), (140.0, 160.0))}, r"stroke of r1 \[100, 200\] mm must lie "
                                                   r"inside the actuator's stroke \[150, 210\]"),
])
def test_the_workspace_refuses_sample_counts_and_boxes_it_cannot_use(kw, match):
    with pytest.raises(InvalidInputError, match=match):
        workspace.workspace(G, **kw)


def test_the_workspace_takes_numpy_integers_and_a_box_inside_the_strokes():
    ws = workspace.workspace(G, edge_points=np.int64(20), grid=np.int32(3),
                             stroke=((160.0, 200.0), (130.0, 170.0)))
    assert ws.boundary.shape == (80, 2) and ws.condition.shape == (3, 3)
    # the box's corners are on the boundary: the first sample is (r1, r2) = (160, 130)
    x, z = kinematics.centre_from_angles(G, *kinematics.angles_from_lengths(G, 160.0, 130.0))
    assert ws.boundary[0] == pytest.approx([x, z], abs=1e-9)


@pytest.mark.parametrize(("polygon", "match"), [
    (np.ones(4), r"polygon must be N >= 3 vertices \(x, z\), shape \(N, 2\), got shape \(4,\)"),
    (np.ones((2, 2)), r"got shape \(2, 2\)"),
    (np.ones((4, 3)), r"got shape \(4, 3\)"),
    ([[0.0, 0.0], [1.0, 0.0], [math.nan, 1.0]], r"polygon must be finite, vertex 2"),
    ("square", "polygon must be numeric"),
    (None, "polygon must be numeric"),
])
def test_polygon_area_refuses_what_is_not_a_polygon(polygon, match):
    with pytest.raises(InvalidInputError, match=match):
        workspace.polygon_area(polygon)


def test_polygon_area_of_a_known_polygon():
    # a 3 x 2 rectangle, from a list, either orientation
    rect = [[0.0, 0.0], [3.0, 0.0], [3.0, 2.0], [0.0, 2.0]]
    assert workspace.polygon_area(rect) == 6.0 == workspace.polygon_area(rect[::-1])


# ------------------------------------------------------------------ geometry, servo
@pytest.mark.parametrize(("changes", "match"), [
    ({"Radius": 150.0}, r"unknown field 'Radius' of DeviceGeometry \(fields: R, L, L2"),
    ({"R": "150"}, r"R = '150': must be a number \(a float or an integer\)"),
    ({"R": None}, "R = None: must be a number"),
    ({"kappa1": True}, "kappa1 = True: must be a number"),
    ({"L": 10**400}, "L = .*: is beyond the range of a float"),
    ({"home_frame": "12"}, r"home_frame = '12': must be two numbers \(x, z\) in mm"),
    ({"home_frame": (1.0, True)}, "home_frame = .*: must be two numbers"),
    ({"home_frame": (1.0,)}, "home_frame = .*: must be two numbers"),
    ({"name": 5}, "name = 5: must be a text"),
])
def test_geometry_replace_names_what_it_refuses(changes, match):
    with pytest.raises(InvalidInputError, match=match):
        G.replace(**changes)


def test_geometry_takes_numpy_numbers_as_floats():
    g = G.replace(R=np.float32(150.0), L=np.int64(225))
    assert (g.R, g.L) == (150.0, 225.0) and type(g.R) is float and type(g.L) is float
    assert G.replace(home_frame=np.array([225.0, 150.0])).home_frame == (225.0, 150.0)


SERVO = {"rate": 1000.0, "resistance": 1.0, "torque_constant": 0.05, "back_emf": 0.05,
         "inertia": 1e-5, "damping": 1e-5, "lead": 5.0, "voltage_max": 24.0, "kp": 0.01,
         "ki": 0.0, "kd": 0.0, "kff": 0.0}


@pytest.mark.parametrize(("key", "value", "match"), [
    ("rate", "1000", r"servo rate must be a number \(Hz\), got '1000'"),
    ("kp", True, r"servo kp must be a number \(V per count\), got True"),
    ("lead", None, "servo lead must be a number"),
    ("resistance", 0.0, r"servo resistance must be a finite number > 0 \(ohm\), got 0.0"),
    ("inertia", math.nan, "servo inertia must be a finite number > 0"),
    ("damping", -1.0, r"servo damping must be a finite number >= 0 \(N m s/rad\)"),
    ("ki", math.inf, "servo ki must be a finite number >= 0"),
])
def test_servo_parameters_name_what_they_refuse(key, value, match):
    assert set(SERVO) == set(SERVO_KEYS)
    with pytest.raises(InvalidInputError, match=match) as e:
        ServoParameters(**(SERVO | {key: value}))
    assert e.value.name == key


def test_servo_parameters_keep_their_values_as_floats():
    s = ServoParameters(**(SERVO | {"rate": np.int64(500), "kp": 1}))
    assert s.rate == 500.0 and type(s.rate) is float and s.kp == 1.0


# ------------------------------------------------------------------ device files by path
@pytest.mark.parametrize(("path", "match"), [
    (5, "a file's path is a text or a pathlib.Path, not int 5"),
    (b"dev.toml", "a file's path is a text or a pathlib.Path, not bytes b'dev.toml'"),
    ({"R": 150.0}, "a file's path is a text or a pathlib.Path, not dict"),
    ("", "an empty path names no file"),
    ("/dev/zero", "not a regular file: it is a character device"),
])
@pytest.mark.parametrize("load", [load_device, load_geometry, kv.load_mechanism],
                         ids=["load_device", "load_geometry", "load_mechanism"])
def test_a_device_file_path_that_is_not_one_is_named(load, path, match):
    with pytest.raises(DeviceFileError, match=match):
        load(path)


@pytest.mark.parametrize("mech", [
    kv.JointCutter(G), kv.FiveBar(a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150))],
    ids=["joint_cutter", "five_bar"])
@pytest.mark.parametrize("bad", ["5", True, None, [1.0]])
def test_the_seams_margin_is_one_number(mech, bad):
    points = mech.forward(mech.home_inputs)[0]
    with pytest.raises(InvalidInputError, match=r"margin must be one number \(") as e:
        mech.admissible(points, bad)
    assert e.value.name == "margin"
    assert mech.admissible(points, 0) == mech.admissible(points, np.float32(0.0))
