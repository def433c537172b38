"""The measurand of a budget and its sensitivities: a mechanism's point, as an instrument sees it.

    y = (1 + s) (P(R(r) E (forward(q + dq, theta(dT)) - o) + t) - d) + d + e

with ``forward`` the mechanism's point (device frame) at the commanded inputs q shifted by
their quantisation dq, its parameters theta (each length and lead stretched by 1 + alpha dT),
o the origin of the frame the point is given in (``device`` or ``home``), E the embedding of the
mechanism's plane in 3-D, (R(r), t) a perturbation of the measuring frame (fixed-axis x-y-z
angles, rad; mm), P the projection back onto the plane, s the instrument's relative scale
error about the origin of the frame it measures in (d, that origin, in the frame of y: the
pivot does not change with the frame the results are given in) and e the instrument's
repeatability on each coordinate. With every deviation zero, y is
the nominal point in the frame. The GUM propagates the first derivatives
(:func:`sensitivities`, analytic through the seam's Jacobians); the Monte Carlo evaluates the
model itself (:func:`evaluate`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from ..errors import InvalidInputError
from ..mechanism import Mechanism, MechanismBase, as_inputs, as_mechanism
from .budget import Budget

__all__ = ["Plan", "evaluate", "sensitivities"]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]
Target = int | list[int] | str  # what an input moves: an index, indices, or a frame
_AXES = ("x", "y", "z")
_GENERATORS = (np.array([[0, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float),   # d R / d rx at 0
               np.array([[0, 0, 1], [0, 0, 0], [-1, 0, 0]], dtype=float),   # d R / d ry
               np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0]], dtype=float))   # d R / d rz


def _targets(mech: MechanismBase, budget: Budget
             ) -> list[tuple[str, Target]]:
    """Per input, what it moves: (kind, index) with the index into the parameters, the
    inputs, the output coordinates or the frame's DOFs (temperature: the stretched
    parameters)."""
    params = mech.parameters
    out: list[tuple[str, Target]] = []
    for item in budget.inputs:
        if item.kind == "parameter":
            if item.target not in params.names:
                raise InvalidInputError(f"{item.name}: no parameter {item.target!r} in this "
                                        f"{mech.kind_label} (parameters: "
                                        f"{', '.join(params.names)})", name=item.name)
            out.append(("parameter", params.names.index(item.target)))
        elif item.kind == "input":
            if item.target not in mech.input_names:
                raise InvalidInputError(f"{item.name}: no input {item.target!r} (inputs: "
                                        f"{', '.join(mech.input_names)})", name=item.name)
            out.append(("input", mech.input_names.index(item.target)))
        elif item.kind == "temperature":
            names = [n for n in item.target.split(",") if n]
            out.append(("temperature", [params.names.index(n) for n in names]))
        elif item.kind == "instrument":
            if item.target not in mech.output_names:
                raise InvalidInputError(f"{item.name}: no coordinate {item.target!r} (the "
                                        f"plane's: {', '.join(mech.output_names)})",
                                        name=item.name)
            out.append(("instrument", mech.output_names.index(item.target)))
        elif item.kind == "scale":
            pivot = item.target or "device"
            if pivot not in mech.frames:
                raise InvalidInputError(f"{item.name}: no frame {pivot!r} (frames: "
                                        f"{', '.join(mech.frames)})", name=item.name)
            out.append(("scale", pivot))
        else:
            out.append(("frame", ("rx", "ry", "rz", "tx", "ty", "tz").index(item.target)))
    return out


def _values(budget: Budget) -> Array:
    return np.array([i.value for i in budget.inputs], dtype=np.float64)


def sensitivities(mech: Mechanism, budget: Budget, q: ArrayLike, frame: str = "device"
                  ) -> tuple[Array, Array, Mask]:
    """The point and its sensitivity to every input, at postures q.

    Parameters
    ----------
    mech : Mechanism
    budget : Budget
    q : array_like, shape (..., 2)
        Commanded inputs (counts, rad).
    frame : str
        The frame the point is given in.

    Returns
    -------
    point : ndarray, shape (..., 2)
        y at the inputs' values, mm, in ``frame`` (NaN where a posture is invalid).
    sensitivity : ndarray, shape (..., 2, N)
        dy/dx_i, mm per the input's unit (NaN where invalid).
    valid : ndarray of bool, shape (...)
    """
    mech = as_mechanism(mech)
    qa = as_inputs(q, len(mech.inputs), mech.input_names)
    targets = _targets(mech, budget)
    theta = _theta(mech, budget, targets)
    point, valid = mech.forward(qa, theta)
    origin = mech.frame_origin(frame)
    y = point - origin
    jp = mech.jacobian_params(qa, theta)                           # (..., 2, n_params)
    ji = mech.jacobian_inputs(qa, theta)                           # (..., 2, 2)
    axes = list(mech.space_axes)
    y3 = mech.embed(y)                                             # (..., 3)
    stretch = np.ones(len(theta))  # a parameter's input is stretched by the temperature too
    for item, (kind, idx) in zip(budget.inputs, targets, strict=True):
        if kind == "temperature" and item.value != 0.0:
            assert isinstance(idx, list) and item.alpha is not None
            stretch[idx] *= 1.0 + item.alpha * item.value
    columns = []
    for item, (kind, idx) in zip(budget.inputs, targets, strict=True):
        if kind == "parameter":
            assert isinstance(idx, int)
            col = jp[..., :, idx] * stretch[idx]
        elif kind == "input":
            assert isinstance(idx, int)
            col = ji[..., :, idx]
        elif kind == "temperature":
            assert isinstance(idx, list) and item.alpha is not None
            # theta = theta_0 (1 + alpha dT): d theta / d dT = theta_0 alpha
            col = (jp[..., :, idx] * (theta[idx] / (1.0 + item.alpha * item.value))).sum(
                axis=-1) * item.alpha
        elif kind == "instrument":
            assert isinstance(idx, int)
            col = np.zeros_like(y)
            col[..., idx] = 1.0
        elif kind == "scale":
            assert isinstance(idx, str)
            col = point - mech.frame_origin(idx)   # about the measuring frame's origin
        else:
            assert isinstance(idx, int)
            if idx < 3:
                col = (y3 @ _GENERATORS[idx].T)[..., axes]
            else:
                unit = np.zeros(3)
                unit[idx - 3] = 1.0
                col = np.broadcast_to(unit[axes], y.shape).copy()
        columns.append(np.where(valid[..., None], col, np.nan))
    sens = np.stack(columns, axis=-1) if columns else np.zeros((*y.shape, 0))
    return y, sens, valid


def _theta(mech: MechanismBase, budget: Budget, targets: list[tuple[str, Target]]) -> Array:
    """The parameter vector at the inputs' values (a calibrated or declared value replaces the
    nominal; a temperature offset stretches the lengths)."""
    theta = mech.parameters.to_vector()
    for item, (kind, idx) in zip(budget.inputs, targets, strict=True):
        if kind == "parameter":
            assert isinstance(idx, int)
            theta[idx] = item.value
    for item, (kind, idx) in zip(budget.inputs, targets, strict=True):
        if kind == "temperature" and item.value != 0.0:
            assert isinstance(idx, list) and item.alpha is not None
            theta[idx] = theta[idx] * (1.0 + item.alpha * item.value)
    return theta


class Plan:
    """The model at one posture, prepared once for many evaluations (:func:`evaluate`).

    Index arrays say which column of a draw goes where; the stages a budget does not use are
    skipped (without frame or scale inputs the point stays in the plane)."""

    def __init__(self, mech: MechanismBase, budget: Budget, q: ArrayLike,
                 frame: str = "device") -> None:
        self.mech = mech
        self.q0 = as_inputs(q, len(mech.inputs), mech.input_names).reshape(len(mech.inputs))
        self.origin = mech.frame_origin(frame)
        self.base = mech.parameters.to_vector()  # each parameter input's draw replaces its value
        self.values = _values(budget)
        targets = _targets(mech, budget)

        def cols(kind: str) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
            pairs = [(k, idx) for k, (kd, idx) in enumerate(targets) if kd == kind]
            return (np.array([k for k, _ in pairs], dtype=np.intp),
                    np.array([i for _, i in pairs], dtype=np.intp))

        self.param_cols, self.param_idx = cols("parameter")
        self.input_cols, self.input_idx = cols("input")
        self.instrument_cols, self.instrument_idx = cols("instrument")
        self.scale_cols = np.array([k for k, (kd, _) in enumerate(targets) if kd == "scale"],
                                   dtype=np.intp)
        self.scale_pivots = [mech.frame_origin(str(idx)) - self.origin
                             for kd, idx in targets if kd == "scale"]
        self.frame_cols, self.frame_idx = cols("frame")
        self.temperatures = [(k, np.array(idx, dtype=np.intp), budget.inputs[k].alpha)
                             for k, (kd, idx) in enumerate(targets) if kd == "temperature"]
        self.axes = list(mech.space_axes)


def evaluate(plan: Plan, draws: Array) -> tuple[Array, Mask]:
    """The model for M draws of the inputs at the plan's posture.

    Parameters
    ----------
    plan : Plan
    draws : ndarray, shape (M, N)
        Each input's value in each trial (the input's value plus its deviation).

    Returns
    -------
    y : ndarray, shape (M, n_out)
        mm, in the plan's frame.
    valid : ndarray of bool, shape (M,)
        False where a draw makes the posture invalid (out of stroke, not assembled).
    """
    m = len(draws)
    theta = np.empty((m, len(plan.base)), order="F")  # each parameter's column contiguous
    theta[:] = plan.base
    for col, idx in zip(plan.param_cols, plan.param_idx, strict=True):
        theta[:, idx] = draws[:, col]
    for col, idx, alpha in plan.temperatures:
        assert alpha is not None
        theta[:, idx] *= (1.0 + alpha * draws[:, col])[:, None]
    qs = np.empty((m, len(plan.q0)))
    qs[:] = plan.q0
    for col, idx in zip(plan.input_cols, plan.input_idx, strict=True):
        qs[:, idx] += draws[:, col] - plan.values[col]
    point, valid = plan.mech.forward(qs, theta)
    y = point - plan.origin
    if plan.frame_cols.size:
        y3 = plan.mech.embed(y)
        dev = draws[:, plan.frame_cols] - plan.values[plan.frame_cols]
        r = np.zeros((m, 3))
        t = np.zeros((m, 3))
        for j, idx in enumerate(plan.frame_idx):
            (r if idx < 3 else t)[:, idx % 3] += dev[:, j]
        y3 = Rotation.from_euler("xyz", r).apply(y3) + t
        y = y3[:, plan.axes]
    for col, pivot in zip(plan.scale_cols, plan.scale_pivots, strict=True):
        s = draws[:, col] - plan.values[col]
        y = (y - pivot) * (1.0 + s)[:, None] + pivot
    for col, idx in zip(plan.instrument_cols, plan.instrument_idx, strict=True):
        y[:, idx] += draws[:, col] - plan.values[col]
    return y, valid
