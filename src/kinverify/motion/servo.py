"""Servo simulation: how each actuator's controller realizes the encoder setpoints.

Plant (per actuator): a DC motor driving a lead screw, armature inductance neglected,

    J w' = Kt (V - Ke w) / R - b w,     theta' = w,

with the shaft angle theta read by an incremental encoder of ``lead / kappa`` counts per turn
(count = floor(theta / 2 pi * counts_per_rev): quantization). The plant is discretized exactly
(zero-order hold on V, scipy's matrix exponential), so the simulation has no integration error.

Controller: a discrete PID at the control rate on the count error e = E_desired - E_measured,
with velocity feed-forward and voltage saturation:

    V = clip(kp e + ki sum(e) dt + kd (e_k - e_(k-1)) / dt + kff dE_desired/dt, -Vmax, Vmax)

(the integral is frozen while the output saturates: anti-windup). No load force acts on the
blade: the simulation shows tracking, not cutting forces.
"""

from __future__ import annotations

import dataclasses
import io
import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from .._io import atomic_write_text
from ..errors import InvalidInputError, KinverifyError
from ..joint_cutter.drive import ServoParameters
from ..joint_cutter.encoders import lengths_from_counts
from ..joint_cutter.mechanism import JointCutter
from ..progress import Progress
from .setpoints import MAX_SAMPLES

__all__ = ["PROGRESS_EVERY", "ServoRun", "plant_velocity_gain", "simulate_servo",
           "write_servo_run"]

Array = NDArray[np.float64]

#: The simulation tells its progress every this many samples (:func:`simulate_servo`).
PROGRESS_EVERY = 10_000


def plant_velocity_gain(p: ServoParameters, kappa: float) -> float:
    """Steady-state encoder speed per volt, counts/s per V: Kt / (Kt Ke + b R) * counts/rad."""
    counts_per_rad = (p.lead / abs(kappa)) / (2 * math.pi)
    return p.torque_constant / (p.torque_constant * p.back_emf + p.damping * p.resistance) \
        * counts_per_rad


def _discretize(p: ServoParameters, dt: float) -> tuple[Array, Array]:
    a = np.array([[0.0, 1.0],
                  [0.0, -(p.torque_constant * p.back_emf / p.resistance + p.damping)
                   / p.inertia]])
    b = np.array([0.0, p.torque_constant / (p.resistance * p.inertia)])
    m = np.zeros((3, 3))
    m[:2, :2] = a
    m[:2, 2] = b
    e = expm(m * dt)
    return e[:2, :2], e[:2, 2]


@dataclasses.dataclass(frozen=True)
class ServoRun:
    """A simulated run: desired and actual counts, voltages, and the tracking statistics.

    Attributes
    ----------
    t : ndarray, shape (n,)
        s.
    desired, actual : ndarray of int64, shape (n, 2)
        Encoder counts.
    voltage : ndarray, shape (n, 2)
        V applied during each control period.
    voltage_max : ndarray, shape (2,)
        The amplifiers' saturation, V.
    hold : float
        Seconds at the end during which the setpoint holds still.
    """

    t: Array
    desired: NDArray[np.int64]
    actual: NDArray[np.int64]
    voltage: Array
    hold: float
    rate: float
    voltage_max: Array

    @property
    def error(self) -> NDArray[np.int64]:
        """desired - actual, counts, shape (n, 2)."""
        return self.desired - self.actual

    @property
    def saturated(self) -> Array:
        """Share of control periods at the voltage limit, per actuator."""
        return np.mean(np.abs(self.voltage) >= self.voltage_max * (1 - 1e-12), axis=0)

    def statistics(self) -> dict:
        """Tracking statistics per actuator, counts (steady state: the last sample of the hold)."""
        e = self.error.astype(float)
        tail = self.t >= self.t[-1] - 0.1 * self.hold if self.hold > 0 else self.t >= self.t[-1]
        return {
            "max_abs_error_counts": np.abs(e).max(axis=0).tolist(),
            "rms_error_counts": np.sqrt(np.mean(e**2, axis=0)).tolist(),
            "steady_state_error_counts": e[-1].astype(int).tolist(),
            "max_abs_error_last_tenth_of_hold": np.abs(e[tail]).max(axis=0).tolist(),
            "saturated_share": self.saturated.tolist(),
        }


def simulate_servo(device: JointCutter, t: ArrayLike, desired: ArrayLike, *,
                   hold: float = 0.2, progress: Progress | None = None) -> ServoRun:
    """Simulate both actuators following whole-count setpoints.

    Parameters
    ----------
    device : JointCutter
        Needs a ``[servo]`` section; its ``rate`` must match the setpoints' period.
    t : array_like, shape (n,)
        Setpoint times, s, equally spaced.
    desired : array_like of int, shape (n, 2)
        Encoder setpoints.
    hold : float
        Seconds to keep holding the last setpoint after the path ends (to see the settling).
    progress : callable, optional
        Told ``(samples simulated, samples)`` every :data:`PROGRESS_EVERY` samples and at the
        end (:mod:`kinverify.progress`).

    Raises
    ------
    KinverifyError
        No ``[servo]`` section, or a setpoint period that differs from the servo rate.
    StrokeLimitError
        A setpoint whose actuator length is outside its stroke (the first one named).
    InvalidInputError
        More than :data:`~kinverify.motion.setpoints.MAX_SAMPLES` samples with the hold.
    """
    if device.servo is None:
        raise KinverifyError(f"{device.source}: the device file has no [servo] section: the "
                             "servo simulation needs the motors and the controller")
    tv = np.asarray(t, dtype=np.float64)
    des = np.asarray(desired, dtype=np.int64).reshape(-1, 2)
    dt = float(np.mean(np.diff(tv)))
    for i, p in enumerate(device.servo):
        if abs(dt * p.rate - 1.0) > 1e-6:
            raise KinverifyError(f"setpoints every {dt * 1000:.4f} ms but actuator {i + 1}'s "
                                 f"controller runs at {p.rate:g} Hz ({1000 / p.rate:.4f} ms)")
    if not math.isfinite(hold) or hold < 0 or len(tv) + hold / dt >= MAX_SAMPLES:
        raise InvalidInputError(f"a hold of {hold:g} s at {1 / dt:g} Hz gives "
                                f"{len(tv) + hold / dt:.3g} samples, more than "
                                f"{MAX_SAMPLES:,}: hold for less", name="hold")
    lengths_from_counts(device.geometry, des[:, 0], des[:, 1])   # every setpoint in stroke
    n_hold = round(hold / dt)
    if n_hold:
        tv = np.concatenate([tv, tv[-1] + dt * np.arange(1, n_hold + 1)])
        des = np.vstack([des, np.repeat(des[-1:], n_hold, axis=0)])
    n = len(tv)
    g = device.geometry
    cpr = np.array([p.lead / abs(k) for p, k in zip(device.servo, (g.kappa1, g.kappa2),
                                                     strict=True)])
    sign = np.sign([g.kappa1, g.kappa2])
    counts_per_rad = cpr / (2 * math.pi)
    discrete = [_discretize(p, dt) for p in device.servo]
    ad, bd = np.array([d[0] for d in discrete]), np.array([d[1] for d in discrete])
    kp, ki, kd, kff, vmax = (np.array([getattr(p, k) for p in device.servo])
                             for k in ("kp", "ki", "kd", "kff", "voltage_max"))
    v_des = np.gradient(des.astype(float), dt, axis=0)
    # the shaft starts at rest on the first setpoint's count (homing has put it there)
    state = np.zeros((2, 2))
    state[:, 0] = (des[0] * sign + 0.5) / counts_per_rad
    actual = np.empty((n, 2), dtype=np.int64)
    volts = np.empty((n, 2))
    integral = np.zeros(2)
    prev = np.zeros(2)
    for k in range(n):
        meas = np.floor(state[:, 0] * counts_per_rad).astype(np.int64) * sign.astype(np.int64)
        actual[k] = meas
        e = (des[k] - meas).astype(float)
        deriv = (e - prev) / dt if k else np.zeros(2)
        prev = e
        u = kp * e + ki * integral + kd * deriv + kff * v_des[k]
        v = np.clip(u, -vmax, vmax)
        integral += np.where(v == u, e * dt, 0.0)
        volts[k] = v
        v_shaft = v * sign  # the motor turns the way the encoder counts
        state = np.einsum("aij,aj->ai", ad, state) + bd * v_shaft[:, None]
        if progress is not None and (k + 1) % PROGRESS_EVERY == 0:
            progress(k + 1, n)
    if progress is not None:
        progress(n, n)
    return ServoRun(tv, des, actual, volts, n_hold * dt, 1.0 / dt, vmax)


def write_servo_run(run: ServoRun, path: str | Path) -> Path:
    """Write a simulation as CSV, atomically: ``t`` (s), desired and actual counts of both
    actuators, and their voltages (V)."""
    buf = io.StringIO()
    buf.write("t,E1_desired,E2_desired,E1_actual,E2_actual,V1,V2\n")
    for k in range(len(run.t)):
        buf.write(f"{run.t[k]:.6f},{run.desired[k, 0]},{run.desired[k, 1]},{run.actual[k, 0]},"
                  f"{run.actual[k, 1]},{run.voltage[k, 0]:.6f},{run.voltage[k, 1]:.6f}\n")
    return atomic_write_text(path, buf.getvalue())
