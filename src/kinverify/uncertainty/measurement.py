"""The measurement budget of an instrument (GUM, JCGM 100): how well it sees a mechanism's
point. Its inputs: the instrument's repeatability on each coordinate and its scale error (from
a gauge study, or stated), and the measuring frame's six DOFs with their covariance (from a
registration: :func:`~.budget.frame_covariance_of`). The budget itself: :mod:`.budget`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from ..mechanism import MechanismBase
from .budget import Budget, Input

__all__ = ["instrument_budget", "measurement_inputs"]

Array = NDArray[np.float64]
_FRAME_UNITS = {"rx": "rad", "ry": "rad", "rz": "rad", "tx": "mm", "ty": "mm", "tz": "mm"}


def instrument_budget(mech: MechanismBase, *, gauge: Any = None,
                      instrument_sigma: float | None = None,
                      measurement_frame: str | None = None) -> Budget:
    """The instrument's inputs: its repeatability on each coordinate and, from a gauge study,
    its scale error.

    From a gauge study (known distances d_j measured n_j times): the repeatability per
    coordinate is the pooled standard deviation of the measured distances over sqrt(2) (a
    distance is the difference of two points), type A with sum(n_j - 1) degrees of freedom;
    the scale error is the least-squares slope s of the mean deviations b_j on d_j through the
    origin, with its standard error u_s, uncorrected (the measurements are taken as read) and
    so counted as uncertainty: u = sqrt(s^2 + u_s^2) (as ISO 15530-3 counts a bias).
    ``instrument_sigma`` (mm) overrides the gauge's repeatability (type B).
    ``measurement_frame`` is the frame the instrument measures in (its work object): the
    scale error pivots about its origin, whatever frame the results are given in (default:
    ``home`` where the device has one, else ``device``).
    """
    pivot = measurement_frame or ("home" if "home" in mech.frames else "device")
    mech.frame_origin(pivot)
    sigma = None
    dof = math.inf
    source = ""
    scale_u = None
    scale_source = ""
    if gauge is not None:
        dev = np.asarray(gauge.deviations, dtype=np.float64)            # (n, k)
        actual = np.asarray(gauge.actual, dtype=np.float64).reshape(-1)  # (k,)
        n = dev.shape[0]
        pooled = float(np.sqrt(np.mean(np.var(dev, axis=0, ddof=1))))
        if not pooled > 0:
            from ..errors import DatasetError

            raise DatasetError("the gauge study's measured distances do not vary (their "
                               "standard deviation is 0, a display's resolution?): state the "
                               "instrument's repeatability (`instrument_sigma`)",
                               path=gauge.source)
        sigma = pooled / math.sqrt(2.0)
        dof = float(actual.size * (n - 1))
        source = (f"gauge study {gauge.source.rsplit('/', 1)[-1]}: pooled standard deviation "
                  f"{pooled:.4g} mm of {actual.size} distances over sqrt(2)")
        b = dev.mean(axis=0)
        s = float(np.dot(actual, b) / np.dot(actual, actual))
        resid = b - s * actual
        se = (float(np.sqrt(np.sum(resid**2) / max(actual.size - 1, 1) / np.dot(actual, actual)))
              if actual.size > 1 else 0.0)
        scale_u = math.hypot(s, se)
        scale_source = (f"gauge study: the instrument reads {abs(s):.3%} "
                        f"{'short' if s < 0 else 'long'} (+/- {se:.2%}), uncorrected: counted "
                        "as uncertainty")
    if instrument_sigma is not None:
        if isinstance(instrument_sigma, bool) or not isinstance(instrument_sigma, int | float) \
                or not (math.isfinite(instrument_sigma) and instrument_sigma > 0):
            raise InvalidInputError(f"the instrument's standard uncertainty must be a positive "
                                    f"length in mm, got {instrument_sigma!r}",
                                    name="instrument_sigma")
        sigma, dof, source = float(instrument_sigma), math.inf, "stated: `instrument_sigma`"
    return measurement_inputs(mech, instrument_sigma=sigma, instrument_dof=dof,
                              instrument_source=source, scale_u=scale_u,
                              scale_source=scale_source, scale_frame=pivot)


def measurement_inputs(mech: MechanismBase, *, instrument_sigma: float | None = None,
                       instrument_dof: float = math.inf, instrument_source: str = "",
                       scale_u: float | None = None, scale_source: str = "",
                       scale_frame: str = "device", frame_covariance: Array | None = None,
                       frame_source: str = "") -> Budget:
    """The measurement budget: the instrument's repeatability on each coordinate of the
    mechanism's plane, its relative scale error, and the measuring frame's six DOFs with
    their covariance (rad and mm, the registration's order rx, ry, rz, tx, ty, tz). The scale
    error pivots about the origin of ``scale_frame``, the frame the instrument measures in."""
    inputs: list[Input] = []
    if instrument_sigma is not None:
        for axis in mech.output_names:
            inputs.append(Input(f"instrument {axis}", "instrument", axis, 0.0, instrument_sigma,
                                "mm", "normal", "A" if math.isfinite(instrument_dof) else "B",
                                instrument_dof, instrument_source))
    if scale_u is not None:
        inputs.append(Input("instrument scale", "scale", scale_frame, 0.0, scale_u, "1",
                            "normal", "B", math.inf,
                            f"{scale_source} (about the {scale_frame} frame's origin)"))
    n0 = len(inputs)
    correlation_block = None
    if frame_covariance is not None:
        cov = np.asarray(frame_covariance, dtype=np.float64)
        if cov.shape != (6, 6):
            raise InvalidInputError(f"a frame covariance is 6 x 6, got {cov.shape}",
                                    name="frame_covariance")
        sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        keep = [k for k in range(6) if sd[k] > 0]
        for k in keep:
            dof = ("rx", "ry", "rz", "tx", "ty", "tz")[k]
            inputs.append(Input(f"frame {dof}", "frame", dof, 0.0, float(sd[k]),
                                _FRAME_UNITS[dof], "normal", "A", math.inf, frame_source))
        with np.errstate(all="ignore"):
            full = cov / np.outer(sd, sd)
        correlation_block = np.clip(full[np.ix_(keep, keep)], -1.0, 1.0)
        np.fill_diagonal(correlation_block, 1.0)
    correlation = np.eye(len(inputs))
    if correlation_block is not None:
        correlation[n0:, n0:] = correlation_block
    return Budget(tuple(inputs), correlation)
