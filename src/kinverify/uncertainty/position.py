"""The position budget of a device's point (GUM, JCGM 100): where the device puts its point,
given what it is told. Its inputs: the parameters' tolerances from the device file's
``[parameters]``, or after a calibration its estimates' standard errors and their correlation
with the parameters it held (the ``[calibration]`` table, read and checked here), and each
commanded input's quantisation. The budget itself: :mod:`.budget`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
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


@dataclasses.dataclass(frozen=True)
class _Calibrated:
    """A device file's ``[calibration]`` covariance: the estimates' names and standard errors
    (library units), and the correlation of the estimates and the held parameters that reach
    them (``held``, whose standard uncertainties are their tolerances'), in that order."""

    names: list[str]
    se: Array
    held: list[str]
    correlation: Array
    held_u: dict[str, float] = dataclasses.field(default_factory=dict)


def _numbers(rows: object, n: int, m: int) -> bool:
    return isinstance(rows, list) and len(rows) == n and all(
        isinstance(row, list) and len(row) == m and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in row)
        for row in rows)


def _provenance(mech: MechanismBase) -> dict[str, Any]:
    """The device file's ``[calibration]`` table the mechanism carries ({} when none)."""
    return dict(getattr(mech, "provenance", {}))


def _calibrated(mech: MechanismBase) -> _Calibrated | None:
    """The calibrated parameters' names, standard errors (library units) and correlation, and
    their correlation with the held parameters (``held_correlated``, ``held_correlation``,
    when the calibration wrote them), from the device file's ``[calibration]`` table, when a
    calibration wrote them."""
    prov = _provenance(mech)
    names, se, corr = prov.get("estimated"), prov.get("std_errors"), prov.get("correlation")
    if se is None and corr is None:
        return None         # a calibration that wrote no covariance: the tolerances stand
    params = mech.parameters
    n = len(names) if isinstance(names, list) else 0
    if not (isinstance(names, list) and names and all(
            isinstance(x, str) and x in params.names for x in names)):
        raise InvalidInputError(f"calibration.estimated must list the estimated parameters by "
                                f"name (of {', '.join(params.names)}), got {names!r}",
                                name="estimated")
    if not (isinstance(se, list) and len(se) == n and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in se)):
        raise InvalidInputError(f"calibration.std_errors must be {n} numbers, one per estimated "
                                f"parameter, got {se!r}", name="std_errors")
    if not _numbers(corr, n, n):
        raise InvalidInputError(f"calibration.correlation must be a {n} x {n} table of numbers",
                                name="correlation")
    held, cross = prov.get("held_correlated", []), prov.get("held_correlation")
    if not (isinstance(held, list) and len(set(held)) == len(held) and all(
            isinstance(x, str) and x in params.names and x not in names
            and params[x].uncertain for x in held)):
        raise InvalidInputError(f"calibration.held_correlated must list held parameters with a "
                                f"tolerance, by name, each once, got {held!r}",
                                name="held_correlated")
    h = len(held)
    if cross is None and h == 0:
        cross = [[] for _ in range(n)]
    if not _numbers(cross, n, h):
        raise InvalidInputError(f"calibration.held_correlation must be a {n} x {h} table of "
                                f"numbers (a row per estimated parameter, a column per "
                                f"held_correlated), got {cross!r}", name="held_correlation")
    held_u = prov.get("held_uncertainty")
    if held_u is not None and not (isinstance(held_u, list) and len(held_u) == h and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            and v > 0 for v in held_u)):
        raise InvalidInputError(f"calibration.held_uncertainty must be {h} positive numbers, "
                                f"one per held_correlated, got {held_u!r}",
                                name="held_uncertainty")
    held_lib = ({x: float(v) / display_unit(params[x].unit)[1]
                 for x, v in zip(held, held_u, strict=True)} if held_u is not None else {})
    factors = [display_unit(params[x].unit)[1] for x in names]
    s = np.array(se, dtype=np.float64) / np.array(factors)
    r = np.eye(n + h)
    r[:n, :n] = np.array(corr, dtype=np.float64)
    if h:
        r[:n, n:] = np.array(cross, dtype=np.float64)
        r[n:, :n] = r[:n, n:].T
    if not np.isfinite(r).all() or not np.isfinite(s).all() or (s < 0).any():
        raise InvalidInputError("calibration: std_errors and correlation must be finite and "
                                "non-negative", name="correlation")
    lam, vec = np.linalg.eigh(0.5 * (r + r.T))
    worst = max(float(np.abs(r - r.T).max()), float(np.abs(np.diag(r) - 1.0).max()),
                float(np.abs(r).max()) - 1.0, -float(lam.min()))
    if worst > 1e-4:   # more than the 6 digits it was written to can explain
        which = "correlation with calibration.held_correlation is" if h else "correlation is"
        raise InvalidInputError(f"calibration.{which} not a correlation matrix (off by "
                                f"{worst:.2g}: symmetric, unit diagonal, |r| <= 1, positive "
                                f"semi-definite)", name="correlation")
    # written to 6 digits, a near-singular correlation may have lost its semi-definiteness:
    # the nearest one with the same eigenvectors, its diagonal 1 again
    r = (vec * np.clip(lam, 0.0, None)) @ vec.T
    d = np.sqrt(np.clip(np.diag(r), 1e-300, None))
    r = r / np.outer(d, d)
    np.fill_diagonal(r, 1.0)
    return _Calibrated(list(names), s, list(held), r, held_lib)


def position_budget(mech: MechanismBase) -> Budget:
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
    """
    params = mech.parameters
    cal = _calibrated(mech)
    inputs: list[Input] = []
    calibrated_names: list[str] = []
    held: list[str] = []
    if cal is not None:
        when = _provenance(mech).get("date", "?")
        for name, s in zip(cal.names, cal.se, strict=True):
            p = params[name]
            inputs.append(Input(name, "parameter", name, p.nominal, float(s), p.unit, "normal",
                                "A", math.inf, f"calibration of {when}: standard uncertainty "
                                f"{_shown(float(s), p.unit)} (correlated)"))
        calibrated_names, held = cal.names, cal.held
    for p in params:
        if p.name in calibrated_names:
            continue
        item = _parameter_input(p, "device file [parameters]")
        if item is not None and p.name in held:
            kind = "tolerance +/-" if p.tolerance_kind == "band" else "standard uncertainty"
            item = dataclasses.replace(item, distribution="normal", source=(
                f"device file [parameters]: {kind} {_shown(p.tolerance or 0.0, p.unit)}, held by "
                f"the calibration of {_provenance(mech).get('date', '?')}: normal, correlated with "
                "its estimates"))
            u_hold = cal.held_u.get(p.name) if cal is not None else None
            if u_hold is not None and not math.isclose(u_hold, item.u, rel_tol=1e-5):
                item = dataclasses.replace(item, u=u_hold, source=(
                    f"held by the calibration of {_provenance(mech).get('date', '?')} with the "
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
        at = np.array([where.index(x) for x in (*cal.names, *cal.held)], dtype=np.intp)
        correlation[np.ix_(at, at)] = cal.correlation
    return Budget(tuple(inputs), correlation)
