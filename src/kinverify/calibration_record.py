"""What a calibration wrote into a device file: its ``[calibration]`` table, typed.

``kinverify calibrate --out`` writes the corrected device file with a ``[calibration]`` table
(:mod:`kinverify.calibration.export`): where the parameter values come from (the campaign and
its SHA-256, the date, the held-out errors, ...), what was estimated and what held, the
estimates' standard errors and correlation (units at the user's edge: degrees for angles), and
the measuring frame it estimated (``[calibration.frame]``, :mod:`kinverify.measuring_frame`).

:meth:`CalibrationRecord.from_table` reads it once, when the device file is read
(:mod:`kinverify.device_file`), and checks it against the device's parameters and frames: the
names, and that the standard errors and the correlation describe a covariance. The record keeps
the whole table as read (so that the file writes back as it was) and gives the numbers in the
library's units (mm, rad): what an uncertainty budget of the corrected device reads
(:func:`kinverify.uncertainty.budget.position_budget`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import DeviceFileError
from .measuring_frame import FRAME_TABLE, MeasuringFrame
from .mechanism import ParameterSet, display_unit

__all__ = ["CALIBRATION_TABLE", "CalibrationRecord"]

#: The device file's table a calibration writes.
CALIBRATION_TABLE = "calibration"

Array = NDArray[np.float64]


def _frozen(value: Any) -> Any:
    """A deep, read-only copy of a table's value: tables as mapping proxies, lists as tuples."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: _frozen(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(_frozen(v) for v in value)
    return value


def _plain(value: Any) -> Any:
    """A frozen value as plain dicts and lists again (a copy the caller may change)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _read_only(a: Array) -> Array:
    a.flags.writeable = False
    return a


def _numbers(rows: object, n: int, m: int) -> bool:
    return isinstance(rows, list) and len(rows) == n and all(
        isinstance(row, list) and len(row) == m and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in row)
        for row in rows)


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class CalibrationRecord:
    """A device file's ``[calibration]`` table, checked and typed (library units: mm, rad).

    Attributes
    ----------
    estimated : tuple of str
        The parameters the calibration estimated, in the order of its table.
    held : tuple of str
        The parameters it held at their values.
    estimates : mapping
        ``{name: value}`` of the estimated parameters: the values the device file gives them,
        in each parameter's library unit.
    std_errors : ndarray, shape (k,), or None
        The estimates' standard uncertainties, in the order of :attr:`estimated`, library
        units; None when the calibration wrote no covariance (the tolerances stand).
    correlation : ndarray, shape (k + h, k + h), or None
        The correlation of the estimates and of the held parameters that reach them
        (:attr:`held_correlated`), in that order: symmetric, unit diagonal, positive
        semi-definite (a table written to six digits that lost it is brought back to the
        nearest such matrix with the same eigenvectors). Its leading k x k block is the
        estimates' own.
    held_correlated : tuple of str
        Held parameters whose tolerance reaches the estimates (h of them).
    held_uncertainty : mapping
        ``{name: u}``: the standard uncertainty each of those holds was counted with, library
        units (empty when the table gives none: their tolerances' stand).
    frame : MeasuringFrame or None
        The measuring frame the calibration estimated (``[calibration.frame]``).
    table : mapping
        The whole table as read (read-only), the frame's sub-table included: what the device
        file writes back.
    source : str
        The device file.
    """

    estimated: tuple[str, ...]
    held: tuple[str, ...]
    estimates: Mapping[str, float]
    std_errors: Array | None
    correlation: Array | None
    held_correlated: tuple[str, ...]
    held_uncertainty: Mapping[str, float]
    frame: MeasuringFrame | None
    table: Mapping[str, Any]
    source: str = "<memory>"

    def __eq__(self, other: object) -> bool:
        """The same table of the same estimates (what the record derives from)."""
        if not isinstance(other, CalibrationRecord):
            return NotImplemented
        return (self.as_table() == other.as_table()
                and dict(self.estimates) == dict(other.estimates))

    __hash__ = None  # type: ignore[assignment]   # mutable-looking tables: no hash

    @property
    def covariance_known(self) -> bool:
        """Whether the calibration wrote its estimates' standard errors and correlation."""
        return self.std_errors is not None

    @property
    def date(self) -> str | None:
        """The calibration's date, ``YYYY-MM-DD`` as written (None when the table has none)."""
        value = self.table.get("date")
        return value if isinstance(value, str) else None

    def get(self, key: str, default: Any = None) -> Any:
        """A key of the table (``campaign``, ``campaign_sha256``, ``holdout_rms_after_mm``, ...),
        as read: a copy the caller may change."""
        return _plain(self.table[key]) if key in self.table else default

    def as_table(self) -> dict[str, Any]:
        """The ``[calibration]`` table as read (a copy), the frame's sub-table last."""
        table = _plain(self.table)
        if FRAME_TABLE in table:
            table[FRAME_TABLE] = table.pop(FRAME_TABLE)
        return table

    @classmethod
    def from_table(cls, table: Any, source: str, parameters: ParameterSet,
                   frames: Sequence[str] | Mapping[str, Any] | None = None
                   ) -> CalibrationRecord:
        """The record of a ``[calibration]`` table, checked against the device's parameters
        (their names, units and values) and frames (the measuring frame's ``campaign_frame``
        must be one of them).

        Raises
        ------
        DeviceFileError
            Not a table; a value that is not text, a finite number, true/false or a list of
            them; an unknown parameter; standard errors or a correlation that do not describe
            a covariance; a malformed ``[calibration.frame]``. The message names the file, the
            key and the value.
        """
        if not isinstance(table, dict):
            raise DeviceFileError(f"must be a table [{CALIBRATION_TABLE}]",
                                  key=CALIBRATION_TABLE, value=table, source=source)
        frame = None
        for k, v in table.items():
            if k == FRAME_TABLE:
                frame = MeasuringFrame.from_table(v, source, frames)
                continue
            items = v if isinstance(v, list) else [v]
            flat = [x for item in items for x in (item if isinstance(item, list) else [item])]
            for item in flat:
                if not isinstance(item, str | int | float | bool) or (
                        isinstance(item, float) and not math.isfinite(item)):
                    raise DeviceFileError("must be text, a finite number, true/false or a list "
                                          "(of lists) of them", key=f"calibration.{k}", value=v,
                                          source=source)
        known = parameters.names

        def names(key: str) -> tuple[str, ...]:
            value = table.get(key, [])
            if not (isinstance(value, list) and all(isinstance(x, str) and x in known
                                                    for x in value)):
                raise DeviceFileError(f"must list parameters by name (of {', '.join(known)})",
                                      key=f"calibration.{key}", value=value, source=source)
            return tuple(value)

        estimated, held = names("estimated"), names("held")
        estimates = MappingProxyType({n: float(parameters[n].nominal) for n in estimated})
        covariance = _covariance(table, source, parameters, estimated)
        se, r, held_correlated, held_u = covariance if covariance is not None else (
            None, None, (), {})
        return cls(estimated, held, estimates, se, r, held_correlated,
                   MappingProxyType(held_u), frame, _frozen(table), source)


def _covariance(table: Mapping[str, Any], source: str, params: ParameterSet,
                names: tuple[str, ...]
                ) -> tuple[Array, Array, tuple[str, ...], dict[str, float]] | None:
    """The standard errors (library units), the joint correlation of the estimates and the
    held parameters that reach them, those held parameters and their holds' uncertainties;
    None when the table gives no covariance (a calibration that wrote none)."""
    se, corr = table.get("std_errors"), table.get("correlation")
    if se is None and corr is None:
        return None

    def refuse(key: str, detail: str) -> DeviceFileError:
        return DeviceFileError(detail, key=f"calibration.{key}", value=table.get(key),
                               source=source)

    n = len(names)
    if not names:
        raise refuse("estimated", "must list the estimated parameters by name (of "
                     f"{', '.join(params.names)}): the std_errors and correlation are theirs")
    if not (isinstance(se, list) and len(se) == n and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in se)):
        raise refuse("std_errors", f"must be {n} numbers, one per estimated parameter")
    if not _numbers(corr, n, n):
        raise refuse("correlation", f"must be a {n} x {n} table of numbers")
    held = table.get("held_correlated", [])
    if not (isinstance(held, list) and len(set(held)) == len(held) and all(
            isinstance(x, str) and x in params.names and x not in names
            and params[x].uncertain for x in held)):
        raise refuse("held_correlated", "must list held parameters with a tolerance, by "
                     "name, each once")
    h = len(held)
    cross = table.get("held_correlation")
    if cross is None and h == 0:
        cross = [[] for _ in range(n)]
    if not _numbers(cross, n, h):
        raise refuse("held_correlation", f"must be a {n} x {h} table of numbers (a row per "
                     "estimated parameter, a column per held_correlated)")
    held_u = table.get("held_uncertainty")
    if held_u is not None and not (isinstance(held_u, list) and len(held_u) == h and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            and v > 0 for v in held_u)):
        raise refuse("held_uncertainty", f"must be {h} positive numbers, one per "
                     "held_correlated")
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
        raise refuse("correlation", "std_errors and correlation must be finite and "
                     "non-negative")
    lam, vec = np.linalg.eigh(0.5 * (r + r.T))
    worst = max(float(np.abs(r - r.T).max()), float(np.abs(np.diag(r) - 1.0).max()),
                float(np.abs(r).max()) - 1.0, -float(lam.min()))
    if worst > 1e-4:   # more than the 6 digits it was written to can explain
        with_held = "with calibration.held_correlation, " if h else ""
        raise refuse("correlation", f"{with_held}not a correlation matrix (off by "
                     f"{worst:.2g}: symmetric, unit diagonal, |r| <= 1, positive "
                     "semi-definite)")
    # written to 6 digits, a near-singular correlation may have lost its semi-definiteness:
    # the nearest one with the same eigenvectors, its diagonal 1 again
    r = (vec * np.clip(lam, 0.0, None)) @ vec.T
    d = np.sqrt(np.clip(np.diag(r), 1e-300, None))
    r = r / np.outer(d, d)
    np.fill_diagonal(r, 1.0)
    return _read_only(s), _read_only(r), tuple(held), held_lib
