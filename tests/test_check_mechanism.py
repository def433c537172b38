"""kinverify.testing.check_mechanism: the built-in mechanisms pass every check of the contract
(one test per check and configuration), a mechanism that is not planar passes them too, and
every check is proven able to fail: for each, a deliberately broken mechanism that it catches,
naming the check, the posture and the numbers."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import unittest

import numpy as np
import pytest

import kinverify as kv
from conftest import GEOMETRY
from kinverify.errors import InvalidInputError
from kinverify.mechanism import (
    Coordinate,
    Parameter,
    ParameterSet,
    as_inputs,
    check_broadcast,
    resolve_parameters,
    seam_description,
)
from kinverify.testing import (
    CHECK_NAMES,
    CheckSkipped,
    MechanismContractError,
    check_mechanism,
    mechanism_checks,
    posture_box,
    sample_postures,
)

STROKES = ((0.0, math.pi), (0.0, math.pi))


def five_bar(cls: type[kv.FiveBar] = kv.FiveBar, **kw) -> kv.FiveBar:
    """The five-bar of tests/test_five_bar.py (``default``), of class ``cls``."""
    return cls(a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150), **kw)


MECHANISMS = {
    "joint cutter (the default device)": lambda: kv.load_mechanism(None),
    "joint cutter, encoder offsets and unequal kappas": lambda: kv.JointCutter(
        GEOMETRY.replace(e1_offset=120.0, e2_offset=-75.0, kappa2=0.002)),
    "five-bar": five_bar,
    "five-bar, working mode -1": lambda: five_bar(working_mode=-1),
    "five-bar, strokes": lambda: five_bar(stroke=STROKES, frames={"home": (50.0, 200.0)}),
    "five-bar, strokes, working mode -1": lambda: five_bar(working_mode=-1, stroke=STROKES),
    "five-bar, asymmetric, other leg modes, offsets, resolution": lambda: kv.FiveBar(
        a1=(-10, 5), a2=(110, -3), proximal=(130, 115), distal=(160, 145), working_mode=-1,
        leg_modes=(-1, 1), offsets=(0.1, -0.05), resolution=1e-4),
}
_BUILT: dict[str, object] = {}


def built(name: str):
    """Each configuration built once (the five-bar caches its reference posture)."""
    if name not in _BUILT:
        _BUILT[name] = MECHANISMS[name]()
    return _BUILT[name]


@pytest.mark.parametrize("check", CHECK_NAMES)
@pytest.mark.parametrize("name", list(MECHANISMS))
def test_the_built_in_mechanisms_pass_every_check(name, check):
    dict(mechanism_checks(built(name)))[check]()


def test_check_mechanism_runs_them_all_and_says_what_passed():
    outcome = check_mechanism(built("joint cutter (the default device)"))
    assert list(outcome) == list(CHECK_NAMES)
    assert set(outcome.values()) == {"passed"}


# ------------------------------------------------------------------ a mechanism in space
@dataclasses.dataclass(frozen=True)
class PanTilt:
    """A point ``length`` mm from a pivot at ``origin``, aimed by a pan and a tilt angle: a
    mechanism whose point moves in space, written against the protocol alone (no inverse, no
    with_parameters, no device-file format)."""

    origin: tuple[float, float, float] = (10.0, -5.0, 20.0)
    length: float = 100.0

    kind = "pan_tilt"
    kind_label = "pan-tilt pointer"
    name = "a pointer"
    inputs = (Coordinate("pan", "rad"), Coordinate("tilt", "rad"))
    outputs = (Coordinate("x", "mm"), Coordinate("y", "mm"), Coordinate("z", "mm"))

    @property
    def parameters(self) -> ParameterSet:
        ox, oy, oz = self.origin
        return ParameterSet((Parameter("ox", "mm", ox), Parameter("oy", "mm", oy),
                             Parameter("oz", "mm", oz), Parameter("length", "mm", self.length)))

    @property
    def input_bounds(self) -> np.ndarray:
        return np.array([[-3.0, 3.0], [-1.2, 1.2]])

    def _posture(self, q, params):
        qa = as_inputs(q, 2, ("pan", "tilt"))
        v = resolve_parameters(self.parameters, params)
        if params is not None:
            check_broadcast(v, qa)
        b = self.input_bounds
        ok = ((qa >= b[:, 0]) & (qa <= b[:, 1])).all(axis=-1)
        with np.errstate(invalid="ignore"):
            cp, sp = np.cos(qa[..., 0]), np.sin(qa[..., 0])
            ct, st = np.cos(qa[..., 1]), np.sin(qa[..., 1])
        gone = np.where(ok, 0.0, np.nan)
        return [a + gone for a in (cp, sp, ct, st)], v, ok

    def forward(self, q, params=None):
        (cp, sp, ct, st), v, ok = self._posture(q, params)
        direction = np.stack([ct * cp, ct * sp, st], axis=-1)
        points = v[..., :3] + v[..., 3:4] * direction
        return points, np.broadcast_to(ok, points.shape[:-1]).copy()

    def jacobian_inputs(self, q, params=None):
        (cp, sp, ct, st), v, _ = self._posture(q, params)
        length = v[..., 3, None]
        pan = np.stack([-ct * sp, ct * cp, 0.0 * st], axis=-1) * length
        tilt = np.stack([-st * cp, -st * sp, ct], axis=-1) * length
        return np.stack([pan, tilt], axis=-1)

    def jacobian_params(self, q, params=None):
        (cp, sp, ct, st), v, _ = self._posture(q, params)
        direction = np.stack([ct * cp, ct * sp, st], axis=-1)
        lead = np.broadcast_shapes(direction.shape[:-1], v.shape[:-1])
        eye = np.eye(3) + 0.0 * direction[..., None]          # NaN where invalid
        return np.concatenate([np.broadcast_to(eye, (*lead, 3, 3)),
                               np.broadcast_to(direction[..., None], (*lead, 3, 1))], axis=-1)

    def describe(self):
        return seam_description(self)


def test_a_mechanism_in_space_written_against_the_protocol_passes():
    outcome = check_mechanism(PanTilt())
    assert {k for k, v in outcome.items() if v == "passed"} == set(CHECK_NAMES) - {
        "inverse_round_trip", "with_parameters", "device_file_round_trip"}
    assert outcome["inverse_round_trip"] == "skipped: the pan-tilt pointer 'a pointer' gives no " \
                                            "inverse"
    assert outcome["with_parameters"].startswith("skipped: ") and "no with_parameters" in \
        outcome["with_parameters"]
    assert outcome["device_file_round_trip"].startswith(
        "skipped: the kind 'pan_tilt' has no device-file writer")


def test_a_check_that_does_not_apply_is_a_unittest_skip():
    checks = dict(mechanism_checks(PanTilt()))
    with pytest.raises(CheckSkipped) as info:
        checks["inverse_round_trip"]()
    assert isinstance(info.value, unittest.SkipTest)   # pytest reports it as skipped


# ------------------------------------------------------------------ each check can fail
class BoundsUpsideDown(kv.FiveBar):
    @property
    def input_bounds(self):
        return np.array([[1.0, 0.0], [0.0, 1.0]])


class NoKindLabel(PanTilt):
    kind_label = ""


class DescribeWithoutKindLabel(kv.FiveBar):
    def describe(self):
        d = super().describe()
        del d["kind_label"]
        return d


class DescribeWithAnArray(kv.FiveBar):
    def describe(self):
        return super().describe() | {"grid": np.zeros(2)}


class ShapeOfOne(kv.FiveBar):
    """A single posture gives a batch of one."""

    def forward(self, q, params=None):
        p, ok = super().forward(q, params)
        return (np.atleast_2d(p), np.atleast_1d(ok)) if np.ndim(q) == 1 else (p, ok)


class WrongInputColumn(kv.JointCutter):
    def jacobian_inputs(self, q, params=None):
        j = super().jacobian_inputs(q, params)
        j[..., 1] *= 1.001
        return j


class WrongParameterColumn(kv.FiveBar):
    def jacobian_params(self, q, params=None):
        j = super().jacobian_params(q, params)
        j[..., 1, 6] *= -1.0      # d(y)/d(l21) of the wrong sign
        return j


class NominalJacobian(kv.JointCutter):
    """jacobian_params ignores ``params``: right at the nominal values only."""

    def jacobian_params(self, q, params=None):
        return super().jacobian_params(q)


class NominalInverse(kv.JointCutter):
    def inverse(self, points, params=None):
        return super().inverse(points)


class FirstVectorOnly(kv.FiveBar):
    """A batch of parameter vectors is answered with its first vector."""

    def forward(self, q, params=None):
        if params is not None and not isinstance(params, ParameterSet) and np.ndim(params) > 1:
            params = np.asarray(params).reshape(-1, len(self.parameters))[0]
        return super().forward(q, params)


class LaxBroadcast(kv.FiveBar):
    """Parameter vectors that do not broadcast are quietly dropped."""

    def forward(self, q, params=None):
        try:
            return super().forward(q, params)
        except InvalidInputError:
            return super().forward(q)


class RaisesOnNaN(kv.JointCutter):
    def forward(self, q, params=None):
        if not np.isfinite(np.asarray(q, dtype=float)).all():
            raise InvalidInputError("inputs must be finite", name="inputs")
        return super().forward(q, params)


class WarnsOnInfinity(kv.FiveBar):
    def forward(self, q, params=None):
        qa = np.asarray(q, dtype=float)
        qa = qa + (qa - qa)       # inf - inf: "invalid value encountered in subtract"
        return super().forward(qa, params)


class FiniteJacobianWhereInvalid(kv.FiveBar):
    def jacobian_inputs(self, q, params=None):
        return np.nan_to_num(super().jacobian_inputs(q, params))


class BoundsNarrowerThanItsMask(kv.FiveBar):
    """Declares strokes 0.1 rad narrower than those its forward enforces."""

    @property
    def input_bounds(self):
        return np.array(self.stroke) + np.array([0.1, -0.1])


class Unpicklable(kv.FiveBar):
    def __init__(self, **kw):
        super().__init__(**kw)
        self.on_change = lambda: None


class MutablePointer(PanTilt):
    """A subclass of a frozen dataclass that is not one itself: only the fields stay frozen."""


class LeakyBounds(kv.FiveBar):
    """Hands out the array it keeps (inside a tuple, where the freeze does not reach)."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self._box = (np.array(self.stroke, dtype=float),)

    @property
    def input_bounds(self):
        return self._box[0]


class MutatingWithParameters(kv.FiveBar):
    def with_parameters(self, params):
        twin = super().with_parameters(params)
        object.__setattr__(self, "_parameters", twin.parameters)
        return twin


class IgnoringWithParameters(kv.FiveBar):
    def with_parameters(self, params):
        import copy

        return copy.copy(self)


class ShiftedFiveBar(kv.FiveBar):
    """Its point is shifted by something its device file does not write."""

    def forward(self, q, params=None):
        p, ok = super().forward(q, params)
        return p + np.array([0.01, 0.0]), ok


#: (check, a mechanism it must catch, what its message says)
BROKEN = [
    ("protocol_attributes", lambda: five_bar(BoundsUpsideDown),
     r"input_bounds must be \(lower, upper\) with lower <= upper"),
    ("protocol_attributes", NoKindLabel, "kind_label must be a non-empty text, got ''"),
    ("describe", lambda: five_bar(DescribeWithoutKindLabel),
     r"describe\(\) lacks the keys kind_label"),
    ("describe", lambda: five_bar(DescribeWithAnArray),
     r"describe\(\)\['grid'\] is not JSON"),
    ("shapes", lambda: five_bar(ShapeOfOne),
     r"forward's valid has shape \(1,\) for inputs of shape \(2,\), expected \(\)"),
    ("jacobian_inputs", lambda: WrongInputColumn(GEOMETRY),
     r"jacobian_inputs: d\(.\)/d\(e2\) at inputs \(e1, e2\) = \(.*\): analytic .*, central "
     r"difference .* \(step .*\); they differ by .*, tolerance"),
    ("jacobian_params", lambda: five_bar(WrongParameterColumn), r"d\(y\)/d\(l21\) at inputs"),
    ("jacobian_params", lambda: NominalJacobian(GEOMETRY),
     r"d\(.\)/d\(.*\) with moved parameters at inputs"),
    ("inverse_round_trip", lambda: NominalInverse(GEOMETRY),
     r"with moved parameters"),
    ("parameter_broadcasting", lambda: five_bar(FirstVectorOnly),
     r"forward with params \(5, 10\) with inputs \(5, n_in\) against one call per vector"),
    ("parameter_broadcasting", lambda: five_bar(LaxBroadcast),
     r"forward accepted params \(5, n\) against inputs \(4, n_in\)"),
    ("masking", lambda: RaisesOnNaN(GEOMETRY),
     "forward raised InvalidInputError: inputs must be finite at invalid postures"),
    ("masking", lambda: five_bar(WarnsOnInfinity),
     r"forward warned \(RuntimeWarning: invalid value encountered in subtract\)"),
    ("masking", lambda: five_bar(FiniteJacobianWhereInvalid),
     r"says valid False, but the points \(nan, nan\) or a Jacobian are not NaN"),
    ("masking", lambda: five_bar(BoundsNarrowerThanItsMask, stroke=STROKES),
     r"forward in a batch at inputs \(q1, q2\) = \(.*\) gives \(.*\) and valid True: an "
     "invalid posture must give NaN and False"),
    ("copies", lambda: five_bar(Unpicklable), "pickle cannot take the mechanism"),
    ("immutability", MutablePointer,
     r"assigning \w+ of the mechanism was accepted: a mechanism is an immutable value"),
    ("immutability", lambda: five_bar(LeakyBounds, stroke=STROKES),
     "writing into the array input_bounds returned changed the mechanism"),
    ("with_parameters", lambda: five_bar(MutatingWithParameters),
     "with_parameters changed the original mechanism"),
    ("with_parameters", lambda: five_bar(IgnoringWithParameters),
     r"the parameters of with_parameters\(a vector\): "),
    ("device_file_round_trip", lambda: five_bar(ShiftedFiveBar),
     "forward of the mechanism read back at inputs"),
]


@pytest.mark.parametrize(("check", "make", "message"), BROKEN,
                         ids=[f"{c}-{i}" for i, (c, _, _) in enumerate(BROKEN)])
def test_each_check_catches_a_broken_mechanism(check, make, message):
    with pytest.raises(MechanismContractError, match=message) as info:
        dict(mechanism_checks(make()))[check]()
    assert info.value.check == check and str(info.value).startswith(f"{check}: ")
    assert isinstance(info.value, AssertionError)


def test_every_check_is_proven_able_to_fail():
    assert {check for check, _, _ in BROKEN} == set(CHECK_NAMES)


def test_a_failure_names_the_posture_and_the_numbers():
    mech = WrongInputColumn(GEOMETRY)
    with pytest.raises(MechanismContractError) as info:
        check_mechanism(mech)
    e = info.value
    assert e.check == "jacobian_inputs"               # the checks before it pass
    assert e.posture is not None and len(e.posture) == 2
    assert bool(mech.forward(np.array(e.posture))[1])
    analytic, numeric = (float(v) for v in
                         str(e).split("analytic ")[1].split(" (step")[0].split(", central "
                                                                                "difference "))
    assert analytic == pytest.approx(1.001 * numeric, rel=1e-6)   # the column's 0.1 % error


def test_the_device_file_check_skips_a_kind_without_a_writer():
    with pytest.raises(CheckSkipped, match="the kind 'pan_tilt' has no device-file writer"):
        dict(mechanism_checks(PanTilt()))["device_file_round_trip"]()


# ------------------------------------------------------------------ postures
def test_postures_are_drawn_in_the_box_and_valid_and_reproducible():
    fb = built("five-bar, strokes")
    q = sample_postures(fb, 50)
    assert q.shape == (50, 2) and fb.forward(q)[1].all()
    box = posture_box(fb)
    assert np.array_equal(box, np.array(STROKES))     # a bounded input: its whole stroke
    assert ((q >= box[:, 0]) & (q <= box[:, 1])).all()
    assert np.array_equal(q, sample_postures(fb, 50))   # the default generator is seeded
    other = sample_postures(fb, 50, rng=np.random.default_rng(1))
    assert not np.array_equal(q, other) and fb.forward(other)[1].all()


def test_an_unbounded_angle_is_drawn_a_half_turn_around_the_home_posture():
    fb = built("five-bar")
    assert np.isinf(fb.input_bounds).all()
    np.testing.assert_array_equal(posture_box(fb), fb.home_inputs[:, None]
                                  + np.array([-math.pi, math.pi]))
    jc = built("joint cutter (the default device)")
    np.testing.assert_array_equal(posture_box(jc), jc.input_bounds)


def test_a_mechanism_with_too_few_valid_postures_is_named():
    class Nowhere(PanTilt):
        def forward(self, q, params=None):
            p, ok = super().forward(q, params)
            return p * np.nan, ok & False

    with pytest.raises(MechanismContractError, match=r"shapes: drawing postures: only 0 of "
                                                     r"\d+ postures drawn in the box"):
        dict(mechanism_checks(Nowhere()))["shapes"]()


@pytest.mark.parametrize(("kw", "message"), [
    ({"n_postures": 5}, "n_postures must be a whole number >= 6, got 5"),
    ({"n_postures": 10.0}, "n_postures must be a whole number"),
    ({"rtol": -1.0}, "rtol must be a finite number >= 0, got -1.0"),
    ({"jacobian_rtol": math.nan}, "jacobian_rtol must be a finite number >= 0"),
    ({"rng": 7}, "rng must be a numpy.random.Generator"),
])
def test_bad_settings_are_refused(kw, message):
    with pytest.raises(InvalidInputError, match=message):
        check_mechanism(PanTilt(), **kw)
    with pytest.raises(InvalidInputError, match=message):
        mechanism_checks(PanTilt(), **kw)     # at once, before any check runs


def test_the_kit_loads_neither_pytest_nor_hypothesis():
    code = ("import sys, kinverify.testing\n"
            "print(sorted(m for m in ('pytest', 'hypothesis') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
