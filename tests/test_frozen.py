"""Mechanisms are immutable values: once built, every assignment or deletion of an attribute is
refused with FrozenMechanismError (a stale cache would otherwise make ``forward`` disagree with
the device file written from the same object), their arrays and mappings cannot be written
through, and ``with_parameters`` (and the joint cutter's ``replace``) return new mechanisms,
leaving the original as it was. Copies and pickles are as frozen as the original and compute
the same."""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest

import kinverify as kv
from kinverify.device_file import device_file_text
from kinverify.errors import FrozenMechanismError, KinverifyError


def _joint_cutter() -> kv.JointCutter:
    jc = kv.load_mechanism(None)          # the default device: servo, limits, shared servo keys
    assert isinstance(jc, kv.JointCutter) and jc.servo_shared is not None
    return jc


def _five_bar() -> kv.FiveBar:
    fb = kv.FiveBar(a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150),
                    stroke=((0.0, math.pi), (0.0, math.pi)), resolution=1e-4,
                    frames={"home": (50.0, 200.0)})
    fb.home_inputs  # noqa: B018  (caches the reference posture: an array held by the object)
    return fb


MECHANISMS = {"joint cutter": _joint_cutter, "five-bar": _five_bar}
Q = {"joint cutter": np.array([[0.0, 0.0], [1500.0, -800.0]]),
     "five-bar": np.radians([[90.0, 90.0], [120.0, 60.0]])}


@pytest.fixture(params=sorted(MECHANISMS))
def case(request):
    return request.param, MECHANISMS[request.param]()


def _state(mech, q):
    """What a user sees of a mechanism: its forward model and the device file written from it."""
    points, valid = mech.forward(q)
    return points.tolist(), valid.tolist(), device_file_text(mech)


def _refused(mech, name: str, action) -> FrozenMechanismError:
    with pytest.raises(FrozenMechanismError) as info:
        action()
    e = info.value
    assert isinstance(e, AttributeError) and isinstance(e, KinverifyError)
    assert e.mechanism == type(mech).__name__ and e.attribute == name
    assert str(e).startswith(f"{type(mech).__name__} is immutable: {name} cannot be ")
    return e


def test_every_attribute_assignment_and_deletion_refused(case):
    kind, mech = case
    before = _state(mech, Q[kind])
    names = [*vars(mech), "parameters", "frames", "name", "kind", "home_inputs", "brand_new"]
    assert "_frozen" in names and "_parameters" in names and "source" in names
    for name in names:
        old = getattr(mech, name, None)
        e = _refused(mech, name, lambda name=name, old=old: setattr(mech, name, old))
        assert "assigned" in str(e) and "with_parameters" in str(e)
        e = _refused(mech, name, lambda name=name: delattr(mech, name))
        assert "deleted" in str(e)
    assert _state(mech, Q[kind]) == before     # nothing changed by the refused attempts


def test_the_message_names_the_parameters_to_change():
    fb = _five_bar()
    e = _refused(fb, "a1", lambda: setattr(fb, "a1", (5.0, 5.0)))
    assert str(e) == ("FiveBar is immutable: a1 cannot be assigned; use mech.with_parameters("
                      "mech.parameters.with_values(a1x=..., a1y=...)) for a new mechanism")
    # ... and the way it names does what the assignment meant to do
    moved = fb.with_parameters(fb.parameters.with_values(a1x=5.0, a1y=5.0))
    assert moved.a1 == (5.0, 5.0) and fb.a1 == (0.0, 0.0)
    assert "\na1 = [5.0, 5.0]\n" in device_file_text(moved)
    assert "\na1 = [0.0, 0.0]\n" in device_file_text(fb)
    jc = _joint_cutter()
    e = _refused(jc, "source", lambda: setattr(jc, "source", "x.toml"))
    assert "replace" in str(e)


def test_no_attribute_is_a_writable_container(case):
    _, mech = case
    for name, value in vars(mech).items():
        assert not isinstance(value, dict | list | set | bytearray), name
        if isinstance(value, np.ndarray):
            assert not value.flags.writeable, name


def test_frames_and_servo_mappings_are_read_only(case):
    _, mech = case
    with pytest.raises(TypeError):
        mech.frames["home"] = (0.0, 0.0)
    with pytest.raises(TypeError):
        mech.frames["new"] = (1.0, 1.0)
    assert mech.frames["home"] != (0.0, 0.0) and "new" not in mech.frames
    if isinstance(mech, kv.JointCutter):
        with pytest.raises(TypeError):
            mech.servo_shared["lead"] = 99.0


def test_stored_array_not_writable():
    fb = _five_bar()
    assert "_reference" in vars(fb)
    home = fb.home_inputs
    assert not home.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        home[0] = 1.0


def test_returned_containers_do_not_reach_inside(case):
    kind, mech = case
    before = _state(mech, Q[kind])
    home = mech.home_inputs.copy()
    mech.describe()["parameters"].clear()
    mech.parameters.to_vector()[0] = 99.0
    if not mech.home_inputs.flags.writeable:   # the five-bar hands out its cached array
        with pytest.raises(ValueError):
            mech.home_inputs[0] = 1.0
    else:                                      # the joint cutter a fresh one each time
        mech.home_inputs[0] = 1.0
    assert np.array_equal(mech.home_inputs, home)
    assert _state(mech, Q[kind]) == before


def test_the_mechanism_is_the_kinematics_only(case):
    """What a device file says beside the kinematics is the Device's (issue 23, item 1): no
    builder of tables is left on a mechanism, none for a subclass to remember to call."""
    _, mech = case
    for gone in ("provenance", "with_provenance", "uncertainty_table", "with_uncertainty_table",
                 "acceptance_table", "with_acceptance_table", "_keeping_tables",
                 "calibrated_frame"):
        assert not hasattr(mech, gone), gone


def test_builders_return_new_values_and_leave_the_original(case):
    kind, mech = case
    q = Q[kind]
    before = _state(mech, q)
    values = mech.parameters.to_vector()
    values[1] += 0.5                                 # L of the joint cutter, a1y of the five-bar
    built = {"with_parameters": mech.with_parameters(values)}
    if isinstance(mech, kv.JointCutter):
        built["replace"] = mech.replace(description="another one")
    for how, twin in built.items():
        assert twin is not mech and type(twin) is type(mech), how
        _refused(twin, "source", lambda twin=twin: setattr(twin, "source", "x"))
        assert _state(twin, q) != before, how     # each one changed something
    assert _state(mech, q) == before               # ... and the original none of it
    assert not np.allclose(built["with_parameters"].forward(q)[0], mech.forward(q)[0])


@pytest.mark.parametrize("how", ["copy", "deepcopy", "pickle"])
def test_copies_compute_the_same_and_stay_frozen(case, how):
    kind, mech = case
    twin = {"copy": copy.copy, "deepcopy": copy.deepcopy,
            "pickle": lambda m: pickle.loads(pickle.dumps(m))}[how](mech)
    assert twin is not mech and type(twin) is type(mech)
    assert _state(twin, Q[kind]) == _state(mech, Q[kind])
    assert twin.parameters == mech.parameters and twin.frames == mech.frames
    _refused(twin, "description", lambda: setattr(twin, "description", "changed"))
    _refused(twin, "_parameters", lambda: delattr(twin, "_parameters"))
    test_no_attribute_is_a_writable_container((kind, twin))
    with pytest.raises(TypeError):
        twin.frames["home"] = (0.0, 0.0)
    if kind == "five-bar":
        assert not twin.home_inputs.flags.writeable
        assert np.array_equal(twin.home_inputs, mech.home_inputs)


def test_a_subclass_is_frozen_after_its_whole_construction():
    """A subclass's own __init__ may set attributes after super().__init__ returns: the
    mechanism is frozen once the outermost constructor is done, not inside it."""

    class Labelled(kv.FiveBar):
        def __init__(self, label: str, **kwargs) -> None:
            super().__init__(**kwargs)
            self.label = label

    m = Labelled("bench", a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150))
    assert m.label == "bench"
    _refused(m, "label", lambda: setattr(m, "label", "other"))
