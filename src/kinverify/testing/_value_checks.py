"""The checks of a mechanism as a value: copies (pickle, deepcopy), immutability,
``with_parameters`` and the device-file round trip."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import FrozenMechanismError
from ..mechanism import FrozenMechanism
from ._base import BreachError, CheckSkipped, Context, call, expect_close, pair
from ._kinematic_checks import bad_postures


def _same_computation(ctx: Context, twin: Any, how: str) -> None:
    """``twin`` computes exactly as the mechanism (the same bits, NaN where it is NaN)."""
    m = ctx.mech
    q = np.vstack([ctx.q, bad_postures(ctx)[:1]])
    if type(twin) is not type(m):
        raise BreachError(f"{how} gives a {type(twin).__name__}, not a {type(m).__name__}")
    for method in ("forward", "jacobian_inputs", "jacobian_params"):
        a, b = getattr(m, method)(q), getattr(twin, method)(q)
        for x, y in zip(a if method == "forward" else (a,), b if method == "forward" else (b,),
                        strict=True):
            if not np.array_equal(x, y, equal_nan=True):
                raise BreachError(f"{method} of the {how} differs from the original's")
    if twin.parameters != m.parameters or twin.describe() != m.describe():
        raise BreachError(f"the {how} has other parameters or another describe()")


def check_copies(ctx: Context) -> None:
    m = ctx.mech
    try:
        pickled = pickle.loads(pickle.dumps(m))
    except Exception as e:
        raise BreachError(f"pickle cannot take the mechanism: {type(e).__name__}: {e}") from e
    _same_computation(ctx, pickled, "pickle round trip")
    try:
        deep = copy.deepcopy(m)
    except Exception as e:
        raise BreachError(f"copy.deepcopy cannot take the mechanism: {type(e).__name__}: "
                          f"{e}") from e
    _same_computation(ctx, deep, "deepcopy")
    for twin, how in ((pickled, "pickle round trip"), (deep, "deepcopy")):
        _refuse_assignments(twin, _probe_names(twin), how)


def _probe_names(m: Any) -> list[str]:
    """The attributes the immutability probes assign: every public one, a new one, and for a
    FrozenMechanism its private ones too."""
    names = [n for n in dir(m) if not n.startswith("_")] + ["check_mechanism_new_attribute"]
    if isinstance(m, FrozenMechanism):
        names += [n for n in vars(m) if n.startswith("_")]
    return names


def _refuse_assignments(m: Any, names: Sequence[str], what: str = "mechanism") -> None:
    """Every ``setattr(m, name, its value)`` raises AttributeError (FrozenMechanismError for a
    FrozenMechanism)."""
    expected = FrozenMechanismError if isinstance(m, FrozenMechanism) else AttributeError
    for name in names:
        try:
            value = getattr(m, name)
        except Exception:
            value = None
        try:
            setattr(m, name, value)
        except expected:
            continue
        except Exception as e:
            raise BreachError(f"assigning {name} of the {what} raised {type(e).__name__}: {e}, not "
                              f"{expected.__name__}") from e
        raise BreachError(f"assigning {name} of the {what} was accepted: a mechanism is an "
                          f"immutable value (a changed one is a new one); it must raise "
                          f"{expected.__name__}")


def check_immutability(ctx: Context) -> None:
    m = ctx.mech
    before = (pair(ctx, "forward", ctx.q), m.describe())
    _refuse_assignments(m, _probe_names(m))
    if isinstance(m, FrozenMechanism):
        twin = copy.copy(m)
        for name in vars(m):
            try:
                delattr(twin, name)
            except FrozenMechanismError:
                continue
            raise BreachError(f"deleting {name} of the mechanism was accepted (FrozenMechanism)")
    after = (pair(ctx, "forward", ctx.q), m.describe())
    if not (np.array_equal(before[0][0], after[0][0]) and before[1] == after[1]):
        raise BreachError("the refused assignments changed the mechanism's forward or describe()")
    for name in ("input_bounds", "home_inputs"):
        if not hasattr(m, name):
            continue
        first = np.asarray(getattr(m, name))
        held = first.copy()
        if first.flags.writeable:
            first[...] = 12345.0
        if not np.array_equal(np.asarray(getattr(m, name)), held):
            raise BreachError(f"writing into the array {name} returned changed the mechanism")


def check_with_parameters(ctx: Context) -> None:
    m = ctx.mech
    if not callable(getattr(m, "with_parameters", None)):
        raise CheckSkipped(f"the {m.kind_label} {m.name!r} has no with_parameters")
    q, v, nominal = ctx.q, ctx.moved(), m.parameters.to_vector()
    before = (pair(ctx, "forward", q)[0], m.parameters, m.describe())
    for how, given in (("a vector", v), ("a ParameterSet", m.parameters.with_vector(v))):
        twin = call(ctx, "with_parameters", given)
        if twin is m or getattr(twin, "kind", None) != m.kind:
            raise BreachError(f"with_parameters({how}) must return a new mechanism of kind "
                              f"{m.kind!r}, got {twin!r}")
        if twin.parameters.names != m.parameters.names:
            raise BreachError(f"with_parameters({how}) renamed the parameters")
        expect_close(ctx, twin.parameters.to_vector(), v,
                     f"the parameters of with_parameters({how})")
        for method in ("forward", "jacobian_inputs", "jacobian_params"):
            got = getattr(twin, method)(q)
            want = call(ctx, method, q, v)
            expect_close(ctx, got[0] if method == "forward" else got,
                         want[0] if method == "forward" else want,
                         f"{method} of with_parameters({how}) against {method}(q, params)", q)
        back = twin.with_parameters(nominal)
        expect_close(ctx, back.forward(q)[0], before[0],
                     "forward after with_parameters and back to the nominal values", q)
    after = (pair(ctx, "forward", q)[0], m.parameters, m.describe())
    if not (np.array_equal(before[0], after[0]) and before[1:] == after[1:]):
        raise BreachError("with_parameters changed the original mechanism")


def check_device_file_round_trip(ctx: Context) -> None:
    from ..device_file import device_file_text, mechanism_from_text
    from ..errors import DeviceFileError

    m = ctx.mech
    try:
        text = device_file_text(m)
    except DeviceFileError as e:
        if "no device file format" in str(e):
            raise CheckSkipped(f"the kind {m.kind!r} has no device-file writer ({e})") from e
        raise BreachError(f"device_file_text raised DeviceFileError: {e}") from e
    except Exception as e:
        raise BreachError(f"device_file_text raised {type(e).__name__}: {e}") from e
    try:
        read: Any = mechanism_from_text(text, "<check>")
    except Exception as e:
        raise BreachError(f"the device file written cannot be read back ({type(e).__name__}: {e}):"
                          f"\n{text}") from e
    if read.kind != m.kind or read.parameters.names != m.parameters.names:
        raise BreachError(f"the device file read back is a {read.kind} with parameters "
                          f"{read.parameters.names}, not a {m.kind} with {m.parameters.names}")
    for p, r in zip(m.parameters, read.parameters, strict=True):
        same = (p.unit, p.tolerance_kind, p.fixed, p.tolerance is None) == (
            r.unit, r.tolerance_kind, r.fixed, r.tolerance is None)
        if not same:
            raise BreachError(f"parameter {p.name} read back as {r}, written as {p}")
    expect_close(ctx, read.parameters.to_vector(), m.parameters.to_vector(),
                 "the parameters read back")
    expect_close(ctx, np.array([np.nan if p.tolerance is None else p.tolerance
                                for p in read.parameters]),
                 np.array([np.nan if p.tolerance is None else p.tolerance
                            for p in m.parameters]), "the tolerances read back")
    expect_close(ctx, np.asarray(read.input_bounds), np.asarray(m.input_bounds),
                 "input_bounds read back")
    expect_close(ctx, read.forward(ctx.q)[0], pair(ctx, "forward", ctx.q)[0],
                 "forward of the mechanism read back", ctx.q)
    if device_file_text(read) != text:
        raise BreachError("writing the device file read back gives another text")
