"""Bad input through the library: a specific InvalidInputError naming the value, never NaN
passed through, a value silently dropped or a TypeError from deep inside (issue 13, item 10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import kinverify as kv
from kinverify.errors import InvalidInputError
from kinverify.joint_cutter import scalar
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
