"""The position budget of a device's point (GUM, JCGM 100): where the device puts its point,
given what it is told. Its inputs: the parameters' tolerances from the device file's
``[parameters]``, or after a calibration its estimates' standard errors and their correlation
with the parameters it held (the ``[calibration]`` record, read and checked with the device
file: :class:`kinverify.calibration_record.CalibrationRecord`), and each
commanded input's quantisation. The budget itself: :mod:`.budget`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..calibration_record import CalibrationRecord
from ..mechanism import MechanismBase, display_unit
from .budget import Budget, Input

__all__ = ["position_budget"]

Array = NDArray[np.float64]


def _parameter_input(p: Any, source: str) -> Input | None:
    if p.tolerance is None or not p.tolerance > 0:
        return None
    if p.tolerance_kind == "band":
        return Input(p.name, "parameter", p.name, p.nominal, p.tolerance / math.sqrt(3.0),
                     p.unit, "rectangular", "B", math.inf,
                     f"{source}: tolerance +/- {_shown(p.tolerance, p.unit)}, rectangular")
    return Input(p.name, "parameter", p.name, p.nominal, p.tolerance, p.unit, "normal", "B",
                 math.inf, f"{source}: standard uncertainty {_shown(p.tolerance, p.unit)}")


def _shown(value: float, unit: str) -> str:
    name, factor = display_unit(unit)
    return f"{value * factor:.4g} {name}"


def position_budget(mech: MechanismBase,
                    calibration: CalibrationRecord | None = None) -> Budget:
    """The position budget of a device's point: its parameters' uncertainties, its commanded
    inputs' quantisation, and (when stated) the temperature.

    By default each parameter with a tolerance in the device file's ``[parameters]`` enters
    (a +/- band as rectangular, a standard uncertainty as normal), and after a calibration
    (its ``[calibration]`` table) the estimated parameters enter with their standard errors,
    correlated. A calibration holds some parameters at nominal and the estimates absorb part
    of a held one's true deviation: the two are correlated (``held_correlation``, G Sigma_h
    over the standard uncertainties), and such a held parameter enters correlated with the
    estimates, as **normal** with its tolerance's standard uncertainty (a correlated input
    must be normal: the GUM's result is the same, a Monte Carlo's coverage interval a little
    wider than a rectangular one's would be). Each input with a command resolution enters as
    +/- half a step, rectangular. The device file's ``[uncertainty]`` table and the command
    line's inputs come on top: :func:`kinverify.uncertainty.table.device_budget` (an input
    they declare replaces the calibration's, and its correlations).

    ``calibration`` is the device file's ``[calibration]`` record
    (:attr:`kinverify.device.Device.calibration`), read and checked with the file.
    """
    params = mech.parameters
    cal = calibration if calibration is not None and calibration.covariance_known else None
    inputs: list[Input] = []
    calibrated_names: tuple[str, ...] = ()
    held: tuple[str, ...] = ()
    when = (calibration.date if calibration is not None else None) or "?"
    if cal is not None:
        assert cal.std_errors is not None
        for name, s in zip(cal.estimated, cal.std_errors, strict=True):
            p = params[name]
            inputs.append(Input(name, "parameter", name, p.nominal, float(s), p.unit, "normal",
                                "A", math.inf, f"calibration of {when}: standard uncertainty "
                                f"{_shown(float(s), p.unit)} (correlated)"))
        calibrated_names, held = cal.estimated, cal.held_correlated
    for p in params:
        if p.name in calibrated_names:
            continue
        item = _parameter_input(p, "device file [parameters]")
        if item is not None and p.name in held:
            kind = "tolerance +/-" if p.tolerance_kind == "band" else "standard uncertainty"
            item = dataclasses.replace(item, distribution="normal", source=(
                f"device file [parameters]: {kind} {_shown(p.tolerance or 0.0, p.unit)}, held by "
                f"the calibration of {when}: normal, correlated with "
                "its estimates"))
            u_hold = cal.held_uncertainty.get(p.name) if cal is not None else None
            if u_hold is not None and not math.isclose(u_hold, item.u, rel_tol=1e-5):
                item = dataclasses.replace(item, u=u_hold, source=(
                    f"held by the calibration of {when} with the "
                    f"standard uncertainty {_shown(u_hold, p.unit)}: its tolerance's "
                    "and the part of its change the noise does not explain; normal, "
                    "correlated with its estimates"))
        if item is not None:
            inputs.append(item)
    for c, step in zip(mech.inputs, mech.command_resolution, strict=True):
        if step is not None and step > 0:
            inputs.append(Input(f"{c.name} step", "input", c.name, 0.0,
                                step / 2.0 / math.sqrt(3.0), c.unit, "rectangular", "B",
                                math.inf, f"commanded in steps of {_shown(step, c.unit)}: "
                                "+/- half a step, rectangular"))
    correlation = np.eye(len(inputs))
    if cal is not None:
        where = [i.name for i in inputs]
        at = np.array([where.index(x) for x in (*cal.estimated, *cal.held_correlated)],
                      dtype=np.intp)
        correlation[np.ix_(at, at)] = cal.correlation
    return Budget(tuple(inputs), correlation)
