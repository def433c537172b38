"""The checks of the kinematics: the protocol's attributes, ``describe``, shapes, both
Jacobians against central differences, the inverse's round trips, batches of parameter
vectors and the masking of invalid postures."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..mechanism import DESCRIBE_KEYS, Coordinate, Mechanism, ParameterSet
from ..mechanism import has_inverse as _has_inverse
from ._base import (
    EPS,
    STEP,
    BreachError,
    CheckSkipped,
    Context,
    Mask,
    at,
    call,
    expect_close,
    pair,
    text,
)
from .postures import posture_box

Array = NDArray[np.float64]


def check_protocol_attributes(ctx: Context) -> None:
    m = ctx.mech
    members = ("kind", "kind_label", "name", "parameters", "inputs", "outputs",
               "input_bounds", "forward", "jacobian_params", "jacobian_inputs", "describe")
    missing = [k for k in members if not hasattr(m, k)]
    if missing or not isinstance(m, Mechanism):
        raise BreachError(f"not a Mechanism: it lacks {', '.join(missing) or 'a member'}")
    for key in ("kind", "kind_label", "name"):
        if not isinstance(getattr(m, key), str) or not getattr(m, key):
            raise BreachError(f"{key} must be a non-empty text, got {getattr(m, key)!r}")
    if not (m.kind[0].isalpha() and m.kind.replace("_", "").isalnum()):
        raise BreachError(f"kind must be a word of letters, digits and '_' (a device file's "
                          f"[mechanism] kind), got {m.kind!r}")
    if not isinstance(m.parameters, ParameterSet):
        raise BreachError(f"parameters must be a ParameterSet, got {type(m.parameters).__name__}")
    v = m.parameters.to_vector()
    if v.shape != (len(m.parameters),) or not np.isfinite(v).all():
        raise BreachError(f"parameters.to_vector() must be {len(m.parameters)} finite values, got "
                          f"{v!r}")
    for key in ("inputs", "outputs"):
        coordinates = getattr(m, key)
        if not (isinstance(coordinates, tuple) and coordinates
                and all(isinstance(c, Coordinate) for c in coordinates)):
            raise BreachError(f"{key} must be a non-empty tuple of Coordinate, got {coordinates!r}")
        names = [c.name for c in coordinates]
        if len(set(names)) != len(names):
            raise BreachError(f"{key} must have distinct names, got {names}")
    bounds = np.asarray(m.input_bounds, dtype=np.float64)
    if bounds.shape != (len(m.inputs), 2):
        raise BreachError(f"input_bounds must have shape ({len(m.inputs)}, 2), got {bounds.shape}")
    if np.isnan(bounds).any() or not (bounds[:, 0] <= bounds[:, 1]).all():
        raise BreachError(f"input_bounds must be (lower, upper) with lower <= upper, no NaN, got "
                          f"{bounds.tolist()}")


def check_describe(ctx: Context) -> None:
    m = ctx.mech
    d = call(ctx, "describe")
    if not isinstance(d, dict):
        raise BreachError(f"describe() must return a dict, got {type(d).__name__}")
    missing = [k for k in DESCRIBE_KEYS if k not in d]
    if missing:
        raise BreachError(f"describe() lacks the keys {', '.join(missing)} (every mechanism gives "
                          f"{', '.join(DESCRIBE_KEYS)}: see seam_description)")
    for key, value in d.items():
        try:
            json.dumps(value, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise BreachError(f"describe()[{key!r}] is not JSON ({e}): {value!r}") from None
    for key in ("kind", "kind_label", "name"):
        if d[key] != getattr(m, key):
            raise BreachError(f"describe()[{key!r}] = {d[key]!r} differs from mech.{key} = "
                              f"{getattr(m, key)!r}")
    for key in ("inputs", "outputs"):
        names = [e.get("name") if isinstance(e, dict) else e for e in d[key]]
        if names != [c.name for c in getattr(m, key)]:
            raise BreachError(f"describe()[{key!r}] names {names}, mech.{key} "
                              f"{[c.name for c in getattr(m, key)]}")
    if list(d["parameters"]) != list(m.parameters.names):
        raise BreachError(f"describe()['parameters'] names {list(d['parameters'])}, the parameters "
                          f"are {list(m.parameters.names)}")
    d.clear()
    if call(ctx, "describe") == {}:
        raise BreachError("describe() hands out its own state: clearing the result emptied "
                          "the next")


def check_shapes(ctx: Context) -> None:
    m, q = ctx.mech, ctx.q[:6]
    n_in, n_out, n_p = len(m.inputs), len(m.outputs), len(m.parameters)
    methods = [("forward", (n_out,)), ("jacobian_inputs", (n_out, n_in)),
               ("jacobian_params", (n_out, n_p))]
    for method, tail in methods:
        whole = np.empty(0)
        for batch in ((6,), (), (2, 3)):
            qq = q[0] if batch == () else q.reshape(*batch, n_in)
            if method == "forward":
                out, ok = pair(ctx, method, qq, where=f" at {at(m, qq)}")
                if ok.shape != batch:
                    raise BreachError(f"forward's valid has shape {ok.shape} for inputs of shape "
                                      f"{qq.shape}, expected {batch}")
            else:
                out = np.asarray(call(ctx, method, qq))
            if out.shape != (*batch, *tail):
                raise BreachError(f"{method} of inputs {qq.shape} has shape {out.shape}, expected "
                                  f"{(*batch, *tail)}")
            if batch == (6,):
                whole = out
            elif batch == (2, 3):
                expect_close(ctx, out.reshape(whole.shape), whole,
                             f"{method} of a (2, 3, {n_in}) batch against the (6, {n_in}) one")
        single = np.stack([np.asarray(call(ctx, method, row))
                           if method != "forward" else pair(ctx, method, row)[0] for row in q])
        expect_close(ctx, single, whole, f"{method} one posture at a time against the batch",
                     q)
    listed = pair(ctx, "forward", q[0].tolist())[0]
    expect_close(ctx, listed, pair(ctx, "forward", q[0])[0], "forward of a list")
    if _has_inverse(m):
        points, _ = pair(ctx, "forward", q)
        whole = pair(ctx, "inverse", points)[0]
        for batch in ((), (6,), (2, 3)):
            pp = points[0] if batch == () else points.reshape(*batch, n_out)
            back, ok = pair(ctx, "inverse", pp)
            if back.shape != (*batch, n_in) or ok.shape != batch:
                raise BreachError(f"inverse of points {pp.shape} gave {back.shape} and valid "
                                  f"{ok.shape}, expected {(*batch, n_in)} and {batch}")
        single = np.stack([pair(ctx, "inverse", row)[0] for row in points])
        expect_close(ctx, single, whole, "inverse one point at a time against the batch", q)


def _difference_check(ctx: Context, what: str, names: Sequence[str],
                      f: Callable[[int, Array], tuple[Array, Mask]], h: Array,
                      analytic: Array, q: Array, where: str) -> None:
    """Each column k of ``analytic`` (n, n_out, K) against central differences of ``f(k,
    step)`` (points, valid) with steps h (n, K): within jacobian_rtol of the column's largest
    magnitude plus the rounding floor 100 eps F / h (F: the largest |output|) plus the
    truncation estimate |D(h) - D(2h)|. A posture whose steps leave the valid set is skipped;
    the worst disagreement (relative to its tolerance) is the one reported."""
    m = ctx.mech
    outputs = [c.name for c in m.outputs]
    if analytic.shape != (len(q), len(outputs), len(names)):
        raise BreachError(f"{what} of inputs {q.shape} has shape {analytic.shape}, expected "
                          f"{(len(q), len(outputs), len(names))}")
    base, _ = pair(ctx, "forward", q)
    scale = max(float(np.abs(base).max()), np.finfo(np.float64).tiny)
    checked = np.zeros(len(q), dtype=bool)
    worst: tuple[float, str, Array | None] = (1.0, "", None)
    for k, name in enumerate(names):
        hk = h[:, k]
        (p1, o1), (m1, o2) = f(k, hk), f(k, -hk)
        (p2, o3), (m2, o4) = f(k, 2 * hk), f(k, -2 * hk)
        ok = o1 & o2 & o3 & o4
        checked |= ok
        with np.errstate(all="ignore"):
            d1 = (p1 - m1) / (2 * hk[:, None])
            d2 = (p2 - m2) / (4 * hk[:, None])
            col = analytic[..., k]
            column_scale = float(np.abs(d1[ok]).max()) if ok.any() else 0.0
            tol = (ctx.jacobian_rtol * column_scale + 100 * EPS * scale / hk[:, None]
                   + np.abs(d1 - d2))
            ratio = np.where(ok[:, None], np.abs(col - d1) / tol, 0.0)
            ratio = np.where(ok[:, None] & np.isnan(ratio), np.inf, ratio)
        i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if ratio[i, j] > worst[0]:
            worst = (float(ratio[i, j]), f"d({outputs[j]})/d({name}){where} at {at(m, q[i])}: "
                     f"analytic {col[i, j]:.10g}, central difference {d1[i, j]:.10g} (step "
                     f"{hk[i]:.3g}); they differ by {abs(col[i, j] - d1[i, j]):.3g}, tolerance "
                     f"{tol[i, j]:.3g}", q[i])
    if worst[1]:
        raise BreachError(worst[1], worst[2])
    if not checked.any():
        raise BreachError(f"{what}: no posture of {len(q)} keeps its steps valid")


def _jacobian_cases(ctx: Context) -> list[tuple[Any, Array, str]]:
    """The parameter vectors a Jacobian is checked at (nominal, moved) and their postures."""
    _, ok = pair(ctx, "forward", ctx.q, ctx.moved())
    return [(None, ctx.q, ""), (ctx.moved(), ctx.q[ok], " with moved parameters")]


def check_jacobian_inputs(ctx: Context) -> None:
    m = ctx.mech
    box = posture_box(m)
    typical = np.maximum((box[:, 1] - box[:, 0]) / 2, np.finfo(np.float64).tiny)
    for params, q, where in _jacobian_cases(ctx):
        h = STEP * np.maximum(np.abs(q), typical)
        analytic = np.asarray(call(ctx, "jacobian_inputs", q, params))

        def f(k: int, step: Array, q: Array = q, params: Any = params) -> tuple[Array, Mask]:
            moved = q.copy()
            moved[:, k] += step
            return pair(ctx, "forward", moved, params)

        _difference_check(ctx, "jacobian_inputs", [c.name for c in m.inputs], f, h,
                          analytic, q, where)


def check_jacobian_params(ctx: Context) -> None:
    m = ctx.mech
    for params, q, where in _jacobian_cases(ctx):
        v = m.parameters.to_vector() if params is None else params
        h = np.broadcast_to(STEP * np.where(v != 0, np.abs(v), 1.0), (len(q), len(v)))
        analytic = np.asarray(call(ctx, "jacobian_params", q, params))

        def f(k: int, step: Array, q: Array = q, v: Array = v) -> tuple[Array, Mask]:
            vv = np.array(v, dtype=np.float64)   # one vector: no batch of parameters needed
            vv[k] += float(step[0])
            return pair(ctx, "forward", q, vv)

        _difference_check(ctx, "jacobian_params", m.parameters.names, f, h, analytic, q, where)


def check_inverse_round_trip(ctx: Context) -> None:
    m = ctx.mech
    if not _has_inverse(m):
        raise CheckSkipped(f"the {m.kind_label} {m.name!r} gives no inverse")
    bounds = np.asarray(m.input_bounds, dtype=np.float64)
    angle = np.array([c.unit == "rad" for c in m.inputs])
    for params, q, where in _jacobian_cases(ctx):
        p, _ = pair(ctx, "forward", q, params)
        back, ok = pair(ctx, "inverse", p, params)
        if not ok.all():
            i = int(np.argmin(ok))
            raise BreachError(f"inverse{where} of the point {text(p[i])} placed by {at(m, q[i])} "
                              "is not valid", q[i])
        slack = ctx.atol + ctx.rtol * np.abs(np.where(np.isfinite(bounds), bounds, 0.0))
        outside = (back < bounds[:, 0] - slack[:, 0]) | (back > bounds[:, 1] + slack[:, 1])
        if outside.any():
            i = int(np.argwhere(outside)[0][0])
            raise BreachError(f"inverse{where} gives {at(m, back[i])}, outside input_bounds "
                              f"{bounds.tolist()}", q[i])
        again, ok2 = pair(ctx, "forward", back, params)
        if not ok2.all():
            i = int(np.argmin(ok2))
            raise BreachError(f"forward{where} of the inverse's {at(m, back[i])} is not valid",
                              q[i])
        expect_close(ctx, again, p, f"forward(inverse(p)){where}", q)
        diff = back - q
        diff = np.where(angle, np.angle(np.exp(1j * diff)), diff)  # an angle: modulo 2 pi
        jac = np.asarray(call(ctx, "jacobian_inputs", q, params))
        amplified = np.abs(np.linalg.pinv(jac)) @ (ctx.atol + ctx.rtol * np.abs(p))[..., None]
        tol = ctx.atol + ctx.rtol * np.abs(q) + amplified[..., 0]
        bad = ~(np.abs(diff) <= tol)
        if bad.any():
            i, k = (int(v) for v in np.argwhere(bad)[0])
            raise BreachError(f"inverse(forward(q)){where} at {at(m, q[i])} gives "
                              f"{m.inputs[k].name} = {back[i, k]:.12g}, off by "
                              f"{abs(diff[i, k]):.3g} (tolerance {tol[i, k]:.3g}"
                              f"{', modulo 2 pi' if angle[k] else ''})", q[i])


def check_parameter_broadcasting(ctx: Context) -> None:
    m = ctx.mech
    q, n_p = ctx.q[:5], len(m.parameters)
    nominal = pair(ctx, "forward", q)[0]
    for how, params in (("the ParameterSet", m.parameters),
                        ("the nominal vector", m.parameters.to_vector())):
        expect_close(ctx, pair(ctx, "forward", q, params)[0], nominal,
                     f"forward with {how} against params=None", q)
    per, stacked = ctx.moved((5,)), ctx.moved((3, 1))
    cases = [(f"params ({5}, {n_p}) with inputs (5, n_in)", q, per,
              lambda i: (q[i], per[i]), (5,)),
             (f"params ({5}, {n_p}) with inputs (n_in,)", q[0], per,
              lambda i: (q[0], per[i]), (5,)),
             (f"params (3, 1, {n_p}) with inputs (5, n_in)", q, stacked,
              lambda i: (q[i % 5], stacked[i // 5, 0]), (3, 5))]
    for what, qq, params, single, shape in cases:
        out, ok = pair(ctx, "forward", qq, params, where=f" ({what})")
        if out.shape != (*shape, len(m.outputs)) or ok.shape != shape:
            raise BreachError(f"forward with {what} gave {out.shape} and valid {ok.shape}, "
                              f"expected {(*shape, len(m.outputs))} and {shape}")
        loop = [pair(ctx, "forward", *single(i)) for i in range(math.prod(shape))]
        expect_close(ctx, out.reshape(-1, out.shape[-1]), np.stack([p for p, _ in loop]),
                     f"forward with {what} against one call per vector")
        if not np.array_equal(ok.ravel(), [bool(v) for _, v in loop]):
            raise BreachError(f"forward's valid with {what} differs from one call per vector")
        for method, columns in (("jacobian_inputs", len(m.inputs)), ("jacobian_params", n_p)):
            jac = np.asarray(call(ctx, method, qq, params, where=f" ({what})"))
            if jac.shape != (*shape, len(m.outputs), columns):
                raise BreachError(f"{method} with {what} has shape {jac.shape}, expected "
                                  f"{(*shape, len(m.outputs), columns)}")
            loops = np.stack([np.asarray(call(ctx, method, *single(i)))
                              for i in range(math.prod(shape))])
            expect_close(ctx, jac.reshape(loops.shape), loops,
                         f"{method} with {what} against one call per vector")
    if _has_inverse(m):
        back, _ = pair(ctx, "inverse", nominal, per)
        loop_back = np.stack([pair(ctx, "inverse", nominal[i], per[i])[0] for i in range(5)])
        expect_close(ctx, back, loop_back, "inverse with params (5, n) against one call each")
    try:
        m.forward(ctx.q[:4], ctx.moved((5,)))
    except ValueError:
        return
    except Exception as e:
        raise BreachError(f"forward with params (5, n) against inputs (4, n_in) raised "
                          f"{type(e).__name__}: {e}; a batch that does not broadcast must raise a "
                          "ValueError (InvalidInputError)") from e
    raise BreachError("forward accepted params (5, n) against inputs (4, n_in): a batch that does "
                      "not broadcast must raise a ValueError (InvalidInputError)")


def bad_postures(ctx: Context) -> Array:
    """Rows of inputs a mechanism must mask: NaN and +/-inf in each input, and each finite
    bound overstepped by a millionth of the box's width (or of the bound), by 1e12 times it
    and to +/-1e300."""
    m, q0 = ctx.mech, ctx.q[0]
    bounds = np.asarray(m.input_bounds, dtype=np.float64)
    rows = [np.full_like(q0, np.nan), np.full_like(q0, np.inf)]
    for k, (lo, hi) in enumerate(bounds):
        values = [np.nan, np.inf, -np.inf]
        width = hi - lo if np.isfinite(hi - lo) and hi > lo else 0.0
        for bound, side in ((lo, -1.0), (hi, 1.0)):
            if np.isfinite(bound):
                step = max(width, abs(bound), 1e-300) * 1e-6
                values += [bound + side * step, bound + side * 1e12 * step, side * 1e300]
        for v in values:
            row = q0.copy()
            row[k] = v
            rows.append(row)
    return np.array(rows)


def check_masking(ctx: Context) -> None:
    m, q0 = ctx.mech, ctx.q[0]
    drawn = np.vstack([ctx.q, ctx.rejected])
    points, ok = pair(ctx, "forward", drawn)
    jacobians = [np.asarray(call(ctx, j, drawn)) for j in ("jacobian_inputs",
                                                           "jacobian_params")]
    for i in range(len(drawn)):
        nan = [np.isnan(a[i]).all() for a in (points, *jacobians)]
        finite = [np.isfinite(a[i]).all() for a in (points, *jacobians)]
        if (ok[i] and not all(finite)) or (not ok[i] and not all(nan)):
            raise BreachError(f"forward at {at(m, drawn[i])} says valid {bool(ok[i])}, but the "
                              f"points {text(points[i])} or a Jacobian are "
                              f"{'not finite' if ok[i] else 'not NaN'} (a valid posture's values "
                              "are finite, an invalid one's NaN)", drawn[i])
    bad = bad_postures(ctx)
    batch = np.vstack([q0, bad, q0])
    good, _ = pair(ctx, "forward", q0)
    out, ok = pair(ctx, "forward", batch, where=" at invalid postures")
    jacobians = [np.asarray(call(ctx, j, batch, where=" at invalid postures"))
                 for j in ("jacobian_inputs", "jacobian_params")]
    for i, row in enumerate(bad, start=1):
        one, ok1 = pair(ctx, "forward", row, where=f" at {at(m, row)}")
        for what, valid, points in (("in a batch", ok[i], out[i]), ("alone", ok1, one)):
            if bool(valid) or not np.isnan(points).all():
                raise BreachError(f"forward {what} at {at(m, row)} gives {text(points)} and valid "
                                  f"{bool(valid)}: an invalid posture must give NaN and False", row)
        for name, jac in zip(("jacobian_inputs", "jacobian_params"), jacobians, strict=True):
            if not np.isnan(jac[i]).all():
                raise BreachError(f"{name} at the invalid {at(m, row)} is not NaN", row)
    for i in (0, -1):
        if not ok[i]:
            raise BreachError(f"forward of a valid posture beside invalid ones is not valid at "
                              f"{at(m, q0)}", q0)
        expect_close(ctx, out[i], good, "forward of a valid posture beside invalid ones", None)
    if _has_inverse(m):
        n_out = len(m.outputs)
        points = np.array([np.full(n_out, np.nan), np.full(n_out, np.inf),
                           np.full(n_out, -np.inf)])
        back, ok2 = pair(ctx, "inverse", points, where=" of non-finite points")
        if ok2.any() or not np.isnan(back).all():
            raise BreachError(f"inverse of non-finite points gives {back.tolist()} and valid "
                              f"{ok2.tolist()}: NaN and False expected")
