"""From a cutting path to setpoints at the control rate, for any planar mechanism.

:func:`plan_setpoints` samples the path's motion profile at the control rate, runs the inverse
kinematics of every sample in one vectorized call, and derives each actuator's speed from the
Jacobian (input rates = (d(point)/d(inputs))^-1 v, exactly, then the mechanism's actuator
rates) and its acceleration as the central difference of that speed. Speeds and accelerations
are checked against the device file's ``[limits]``; the first violating sample is reported. A
path that leaves the workspace is refused with the first segment and point that do, and the
limit violated.

The setpoints CSV, the file a controller loads, has the column ``t`` (s) and then the
mechanism's columns (:meth:`~kinverify.mechanism.PlanarMechanism.setpoint_columns`):

- joint cutter: ``x, z, theta1, theta2, r1, r2, E1, E2``: the blade centre C in the **device
  frame** (mm), joint angles (rad), actuator lengths (mm) and whole encoder counts;
- five-bar: ``x, y, q1, q2``: P in the device frame (mm) and the commanded angles (**rad**).
"""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._io import atomic_write_text
from ..csvfile import number, read_table, refuse_unknown_columns
from ..errors import (
    DatasetError,
    InvalidInputError,
    KinverifyError,
    LimitExceededError,
    PathOutsideWorkspaceError,
    UnreachableError,
)
from ..mechanism import PlanarMechanism, display_unit
from .paths import CuttingPath
from .profiles import ChainedProfile, MotionProfile

__all__ = ["MAX_SAMPLES", "Setpoints", "check_path", "plan_setpoints", "read_setpoints",
           "write_setpoints"]

Array = NDArray[np.float64]


def _raise_outside(mech: PlanarMechanism, path: CuttingPath, s: Array, pts: Array,
                   valid: NDArray[np.bool_]) -> None:
    k = int(np.argmin(valid))
    seg = int(path.segment_of(s[k])) + 1
    a, b = (float(c) for c in pts[k])
    try:
        mech.checked_inverse(pts[k], path.frame)
    except UnreachableError as e:
        raise PathOutsideWorkspaceError(
            f"{path.source}: segment {seg} leaves the workspace at ({a:.3f}, {b:.3f}) mm "
            f"({path.frame} frame), {s[k]:.3f} mm along the path: {e}", segment=seg,
            where=(a, b), point=e.point, limit=e.limit, excess=e.excess) from None
    raise AssertionError("unreachable")  # pragma: no cover


def _path_points(path: CuttingPath, s: Array) -> tuple[Array, Array]:
    """Points (n, 2) in the path's frame and unit tangents (n, 2) at arc lengths s."""
    a, b, ta, tb = path.evaluate(s)
    return np.column_stack([a, b]), np.column_stack([ta, tb])


def check_path(mech: PlanarMechanism, path: CuttingPath, *, spacing: float = 0.1) -> None:
    """Refuse a path that leaves the workspace anywhere (sampled every ``spacing`` mm).

    Raises
    ------
    PathOutsideWorkspaceError
        Naming the first segment and point that leave it, and the limit violated.
    InvalidInputError
        A path in a frame the mechanism does not know.
    """
    n = max(2, int(np.ceil(path.length / spacing)) + 1)
    s = np.linspace(0.0, path.length, n)
    pts, _ = _path_points(path, s)
    _, ok = mech.inverse(mech.to_device(pts, path.frame))
    if not ok.all():
        _raise_outside(mech, path, s, pts, ok)


@dataclasses.dataclass(frozen=True)
class Setpoints:
    """Setpoints at the control rate, and the actuator rates they imply.

    Attributes
    ----------
    t : ndarray, shape (n,)
        s.
    points : ndarray, shape (n, 2)
        The path's points, mm, device frame (the mechanism's output order).
    inputs : ndarray, shape (n, 2)
        Their inverse kinematics, in input units (float counts, radians); NaN when read.
    commanded : ndarray, shape (n, 2)
        What the controller is sent (whole counts; angles at the command resolution).
    speed, acceleration : ndarray, shape (n, 2)
        Actuator speeds and accelerations in ``units``; NaN when read from a file.
    rate : float
        Hz.
    columns : dict
        The file's columns after ``t``: ``{name: (values, format)}``.
    input_names : tuple of str
    units : (str, str)
        Of ``speed`` and ``acceleration`` (mm/s and mm/s^2; rad/s and rad/s^2).
    """

    t: Array
    points: Array
    inputs: Array
    commanded: Array
    speed: Array
    acceleration: Array
    rate: float
    columns: dict[str, tuple[Any, str]]
    input_names: tuple[str, ...]
    units: tuple[str, str]

    def column(self, name: str) -> NDArray[Any]:
        """One column of the file, e.g. ``sp.column("theta1")``."""
        if name not in self.columns:
            raise KinverifyError(f"no setpoint column {name!r} (columns: "
                                 f"{', '.join(self.columns)})")
        return np.asarray(self.columns[name][0])

    @property
    def counts(self) -> NDArray[np.int64]:
        """The commanded inputs as whole numbers, shape (n, 2) (the joint cutter's counts)."""
        return np.rint(self.commanded).astype(np.int64)

    def summary(self) -> dict[str, Any]:
        """Samples, rate, duration, peak actuator rates (in their units at the user's edge)
        and the commanded inputs' ranges, for --json."""
        speed_unit, accel_unit = (display_unit(u) for u in self.units)

        def peak(values: Array, factor: float) -> list[float] | None:
            if not np.isfinite(values).any():
                return None
            return (np.nanmax(np.abs(values), axis=0) * factor).tolist()

        out: dict[str, Any] = {
            "samples": len(self.t), "rate_hz": self.rate, "duration_s": float(self.t[-1]),
            "max_speed": peak(self.speed, speed_unit[1]), "speed_unit": speed_unit[0],
            "max_acceleration": peak(self.acceleration, accel_unit[1]),
            "acceleration_unit": accel_unit[0]}
        for k, name in enumerate(self.input_names):
            c = self.commanded[:, k]
            if name.startswith("e"):
                out[f"{name}_range"] = [int(c.min()), int(c.max())]
            else:
                out[f"{name}_deg_range"] = np.degrees([c.min(), c.max()]).tolist()
        return out


#: The most setpoints one plan (or one servo simulation) holds: 10^7 samples, about 3 hours
#: at 1 kHz, a few GB at most as arrays.
MAX_SAMPLES = 10_000_000


def plan_setpoints(mech: PlanarMechanism, path: CuttingPath,
                   profile: MotionProfile | ChainedProfile, *, rate: float = 1000.0,
                   check_limits: bool = True) -> Setpoints:
    """Sample ``profile`` along ``path`` at ``rate`` Hz and turn every sample into setpoints.

    Raises
    ------
    PathOutsideWorkspaceError
        A sample the device cannot reach (first segment and point named).
    LimitExceededError
        The first sample that exceeds an actuator's speed or acceleration limit (when the
        device file has ``[limits]`` and ``check_limits``).
    InvalidInputError
        More than :data:`MAX_SAMPLES` setpoints (a speed too low, a rate too high), said
        before anything is allocated.
    """
    if abs(profile.length - path.length) > 1e-9 * max(1.0, path.length):
        raise KinverifyError(f"the profile covers {profile.length:.6f} mm but the path is "
                             f"{path.length:.6f} mm long")
    dt = 1.0 / rate
    wanted = profile.duration * rate
    if not wanted < MAX_SAMPLES:
        raise InvalidInputError(
            f"the path takes {profile.duration:.4g} s: at {rate:g} Hz that is {wanted:.3g} "
            f"setpoints, more than {MAX_SAMPLES:,}: raise the speed or lower the rate",
            name="rate")
    n = int(np.ceil(wanted - 1e-9)) + 1
    t = (np.arange(n) * dt).astype(np.float64)
    s, v, _ = profile.evaluate(t)
    pts, tangent = _path_points(path, s)
    device = mech.to_device(pts, path.frame)
    q, ok = mech.inverse(device)
    if not ok.all():
        _raise_outside(mech, path, s, pts, ok)
    for i, c in enumerate(mech.inputs):  # an angle known modulo 2 pi continues along the path
        if c.unit == "rad":
            q[:, i] = np.unwrap(q[:, i])
    jac = mech.jacobian_inputs(q)
    input_rates = np.linalg.solve(jac, (tangent * v[:, None])[..., None])[..., 0]
    speed = np.asarray(mech.actuator_rates(input_rates), dtype=np.float64)
    accel: Array = (np.asarray(np.gradient(speed, dt, axis=0), dtype=np.float64) if n > 2
                    else np.zeros_like(speed))
    if check_limits and mech.limits is not None:
        _check_limits(mech, t, s, speed, accel)
    commanded = mech.command(q)
    return Setpoints(t, device, q, commanded, speed, accel, rate,
                     mech.setpoint_columns(device, q, commanded), mech.input_names,
                     mech.actuator_units)


def _check_limits(mech: PlanarMechanism, t: Array, s: Array, speed: Array,
                  accel: Array) -> None:
    assert mech.limits is not None
    for quantity, values, unit in (("speed", speed, mech.actuator_units[0]),
                                   ("acceleration", accel, mech.actuator_units[1])):
        shown, factor = display_unit(unit)
        for i, lim in enumerate(mech.limits):
            limit = getattr(lim, quantity)
            bad = np.abs(values[:, i]) > limit * (1 + 1e-9)
            if bad.any():
                k = int(np.argmax(bad))
                value = abs(values[k, i]) * factor
                raise LimitExceededError(
                    f"sample {k} (t = {t[k]:.3f} s, {s[k]:.3f} mm along the path) needs "
                    f"actuator {i + 1} {quantity} {value:.3f} {shown}, above its limit "
                    f"{limit * factor:g} {shown} by {value - limit * factor:.3f}: slow the "
                    "profile down", sample=k, time=float(t[k]), actuator=i + 1,
                    quantity=quantity, value=float(value), limit=limit * factor)


def write_setpoints(sp: Setpoints, path: str | Path) -> Path:
    """Write the setpoints CSV (columns in the module docstring), atomically."""
    buf = io.StringIO()
    buf.write(",".join(["t", *sp.columns]) + "\n")
    cols = [(np.asarray(values), fmt) for values, fmt in sp.columns.values()]
    for k in range(len(sp.t)):
        buf.write(f"{sp.t[k]:.6f}," + ",".join(format(v[k], f) for v, f in cols) + "\n")
    return atomic_write_text(path, buf.getvalue())


def read_setpoints(path: str | Path, mech: PlanarMechanism) -> Setpoints:
    """Read a setpoints CSV back (for the servo simulation): the columns
    :func:`write_setpoints` writes for ``mech``.

    Raises
    ------
    DatasetError
        A missing column, a bad cell (file, line, column), times not increasing evenly, or
        counts that are not whole numbers.
    """
    header, rows, src = read_table(Path(path))
    names = ["t", *mech.setpoint_columns(np.zeros((1, 2)), np.zeros((1, 2)),
                                         np.zeros((1, 2)))]
    for c in names:
        if c not in header:
            raise DatasetError(f"missing column '{c}' (needed: {', '.join(names)})", path=src,
                               column=c)
    refuse_unknown_columns(header, names, src)
    if len(rows) < 2:
        raise DatasetError(f"{len(rows)} setpoint row(s); a simulation needs at least 2",
                           path=src)
    col = {c: header.index(c) for c in names}
    data = np.array([[number(cells[col[c]], path=src, line=line, column=c) for c in names]
                     for line, cells in rows])
    commanded = data[:, [names.index(c) for c in mech.command_columns]]
    if mech.inputs[0].unit == "count":
        for j, c in enumerate(mech.command_columns):
            frac = np.abs(commanded[:, j] - np.round(commanded[:, j]))
            if (frac > 0).any():
                k = int(np.argmax(frac > 0))
                raise DatasetError("counts must be whole numbers", path=src, line=rows[k][0],
                                   column=c)
    dt = np.diff(data[:, 0])
    if (dt <= 0).any() or np.ptp(dt) > 1e-6 * dt.mean() + 1e-9:
        k = int(np.argmax((dt <= 0) | (np.abs(dt - dt.mean()) > 1e-6 * dt.mean() + 1e-9)))
        raise DatasetError("times must increase in equal steps (one control period)", path=src,
                           line=rows[k + 1][0], column="t")
    nan = np.full((len(data), 2), np.nan)
    points = data[:, [names.index(c) for c in mech.output_names]]
    columns = {c: (data[:, names.index(c)], "g") for c in names[1:]}
    return Setpoints(data[:, 0], points, nan, commanded, nan, nan, float(1.0 / dt.mean()),
                     columns, mech.input_names, mech.actuator_units)
