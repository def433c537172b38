"""Calibrating a mechanism's parameters and the measuring frame from a campaign.

:func:`calibrate` runs, for any :class:`~kinverify.mechanism.MechanismBase`:

1. the commanded inputs (the campaign's columns, else the inverse kinematics of its nominal
   points with the nominal parameters, said so: :func:`.problem.observations`);
2. a best-fit frame with the nominal parameters, by least squares (the registration's): the
   error a better measuring frame alone would leave ("before"; the least-squares frame gives
   the nominal device its smallest rms, so that the gain is not flattered by the baseline);
3. the candidates: every parameter not held by the device file (``fixed``), by ``fix``, by the
   mechanism's gauge (:meth:`~kinverify.mechanism.PlanarMechanism.calibration_gauge`) or by a
   tolerance of 0;
4. their identifiability (:mod:`.identifiability`): what the campaign cannot tell apart is held
   at nominal, with the reason;
5. the fit (:mod:`.solver`) and a **statistical hold**: a parameter the campaign determines no
   better than its own uncertainty (the standard error from the noise above its standard
   uncertainty) is held at nominal too, the worst first, and the fit repeated -- estimating it
   would add noise, not information; a parameter named in ``free`` is exempt;
6. the standard errors: the noise's, sigma^2 (J^T W J)^-1, **plus** what the held parameters'
   own uncertainty does to the estimates (a held parameter is not known exactly: its
   tolerance, propagated through the sensitivity of the estimates to its value, G Sigma_h G^T
   with G = -(J^T W J)^-1 J^T W J_h; the "consider covariance" of orbit determination). The
   gauge's parameters are conventions, not uncertain, and add nothing;
7. outliers flagged, never dropped: an observation with a residual coordinate beyond
   :data:`OUTLIER_SIGMAS` times the larger of the instrument sigma and the residuals' robust
   spread (1.4826 MAD: where the model leaves errors larger than the instrument's, an
   observation is an outlier only against the others); the robust loss has already
   down-weighted it;
8. the validation of :mod:`.validation` on points held out, and the verdict
   (:attr:`Calibration.gain`).

The instrument's standard uncertainty per coordinate comes from ``instrument_sigma`` when
given, else from a gauge study (the pooled standard deviation of its measured distances over
sqrt(2): a distance is the difference of two measured points), else it is estimated from the
campaign (the residuals' robust spread: 1.4826 times the median absolute deviation of the
residual coordinates of a robust fit of the identifiable parameters, corrected for the
unknowns fitted), and the result says which. The robust loss's scale is the larger of that
sigma and the residuals' robust spread (``loss_scale``): a sigma stated smaller than the
residuals show would turn the loss into an absolute-deviation fit and its standard errors
too small.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats
from numpy.typing import NDArray

from .._display import Table, Tabular, result_repr
from .._threads import one_blas_thread
from .._version import __version__
from ..campaign.records import GaugeStudy, MeasurementSet
from ..errors import DatasetError, InvalidInputError
from ..formatting import p_clause
from ..mechanism import Mechanism, MechanismBase, as_mechanism, display_unit
from ..progress import Progress
from .identifiability import CORRELATION_LIMIT, Identifiability, analyse
from .problem import (
    FRAME_DOF,
    Observations,
    Problem,
    candidate_parameters,
    default_scale,
    observations,
)
from .solver import BOUND_FACTOR, LOSSES, FitResult, Loss, fit, loss_weights, scales_of
from .validation import Validation, planned_folds, validate_calibration

__all__ = ["OUTLIER_SIGMAS", "Calibration", "ParameterEstimate", "calibrate",
           "instrument_sigma_of"]

Array = NDArray[np.float64]

#: A residual coordinate beyond this many instrument sigmas flags its observation.
OUTLIER_SIGMAS = 3.5
#: A parameter the data move by more than this many noise standard errors is estimated,
#: however poorly determined (the Wald test of a statistical hold): three, so that the
#: parameters kept by chance are few (a kept parameter is a selected one: one kept at two
#: standard errors by chance is not covered by its estimate +/- 2 standard errors).
HOLD_Z = 3.0
#: The level of the tests that decide a statistical hold: the Wald test's two-sided level at
#: :data:`HOLD_Z`, and that of the likelihood ratio (or F) test of the residuals.
HOLD_ALPHA = float(2.0 * scipy.stats.norm.sf(HOLD_Z))
#: The level of the model's chi-square test (whether it explains the measurements to their
#: noise), either tail.
FIT_ALPHA = 0.05


def instrument_sigma_of(gauge: GaugeStudy) -> float:
    """The instrument's standard uncertainty per coordinate from a gauge study: the pooled
    sample standard deviation of its measured distances over sqrt(2), mm."""
    dev = np.asarray(gauge.deviations, dtype=np.float64)
    pooled = float(np.sqrt(np.mean(np.var(dev, axis=0, ddof=1))))
    return pooled / math.sqrt(2.0)


@dataclasses.dataclass(frozen=True)
class ParameterEstimate:
    """One parameter's calibration: its nominal value, its estimate and how sure it is.

    ``std_error`` is the whole standard uncertainty of the estimate (the noise's and the held
    parameters'); ``std_error_noise`` the noise's alone. Both None for a held parameter.
    ``reason`` says why a parameter is held, or why one the noise leaves no better known than
    its tolerance is estimated all the same (the test that kept it); None otherwise.
    """

    name: str
    unit: str
    nominal: float
    estimate: float
    std_error: float | None
    std_error_noise: float | None
    held: bool
    reason: str | None
    tolerance: float | None
    at_bound: bool = False
    tolerance_kind: str = "band"

    @property
    def beyond_tolerance(self) -> bool:
        """Whether the estimate lies outside the nominal's tolerance band (a standard
        uncertainty u counts as a band of sqrt(3) u): a part out of its drawing, or a
        parameter standing in for another."""
        if self.held or self.tolerance is None or self.tolerance <= 0:
            return False
        half = self.tolerance if self.tolerance_kind == "band" else self.tolerance * math.sqrt(3)
        return abs(self.change) > half

    @property
    def change(self) -> float:
        """estimate - nominal, in the parameter's unit."""
        return self.estimate - self.nominal

    @property
    def change_over_sigma(self) -> float | None:
        """The change in standard errors (None when held)."""
        if self.std_error is None or not self.std_error > 0:
            return None
        return self.change / self.std_error

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready, in the parameter's unit inside the library (rad for angles)."""
        return {"unit": self.unit, "nominal": self.nominal, "estimate": self.estimate,
                "change": self.change, "std_error": self.std_error,
                "std_error_noise": self.std_error_noise,
                "change_over_sigma": self.change_over_sigma, "fixed": self.held,
                "reason": self.reason, "tolerance": self.tolerance,
                "tolerance_kind": self.tolerance_kind, "at_bound": self.at_bound,
                "beyond_tolerance": self.beyond_tolerance}


@dataclasses.dataclass(frozen=True)
class Calibration(Tabular):
    """A calibration's result: every parameter, the frame, the evidence, the validation.

    In a notebook: a short ``repr``, an HTML table and ``to_frame()``, every parameter's
    nominal value, estimate and uncertainty in its unit inside the library (mm, rad, counts;
    the table says which), indexed by name.

    Attributes
    ----------
    mechanism : Mechanism
        The device as it was given (its nominal parameters).
    calibrated : Mechanism
        The device with the estimates (frames pinned where they were).
    parameters : dict
        ``{name: ParameterEstimate}`` of every parameter, in order.
    frame : dict
        The measuring frame (campaign frame -> instrument): ``rotation_deg`` (rx, ry, rz,
        fixed-axis x-y-z, degrees), ``translation`` (mm) and their ``std_errors``.
    identifiability : Identifiability
        Of the candidate parameters at the campaign's postures; its ``held`` names every held
        parameter with the reason, its ``correlated`` the pairs of the final estimates (frame
        included) correlated beyond 0.9.
    covariance : ndarray, shape (k, k)
        Of the estimated mechanism parameters (``estimated``), in their units (the whole
        covariance: noise and held parameters).
    correlation : ndarray, shape (6 + k, 6 + k)
        Of every unknown (``unknowns``: the frame's six DOFs, then ``estimated``).
    unknowns : tuple of str
    estimated : tuple of str
    before, after : ndarray, shape (n,)
        |measured - predicted| per observation with the nominal parameters and a best-fit
        frame, and with the calibrated ones, mm.
    weights : ndarray, shape (n,)
        Each observation's robust weight (its smallest coordinate weight).
    outliers : tuple of int
        Observations flagged (a residual coordinate beyond 3.5 times the larger of the
        instrument sigma and the residuals' robust spread), by index.
    instrument_sigma : float
        The instrument's standard uncertainty per coordinate, mm; ``sigma_from`` says whence.
    residual_sigma : float
        The fit's weighted residual standard deviation per coordinate, mm.
    loss : str
    loss_scale : float
        The robust loss's ``f_scale``, mm: the larger of the instrument sigma and the residuals'
        robust spread after a first least-squares fit.
    status : str
        ``converged``, or ``not converged`` (with ``message``).
    validation : Validation or None
    inputs_from : str
        Where the commanded inputs came from, in words.
    inputs_commanded : bool
        Whether they are the campaign's (else the inverse kinematics of its nominal points).
    points, observations : int
    point_ids : tuple of str
        Each observation's point.
    chi_square : float or None
        sum (r / instrument_sigma)^2 of the residual coordinates of the observations the fit
        kept (the flagged outliers apart); None when the sigma was estimated from them.
    chi_square_dof : int
        Its degrees of freedom: 3 x the observations kept - the unknowns fitted.
    held_covariance : ndarray, shape (k, h)
        The cross-covariance of the estimates (``estimated``, rows) with the held parameters
        whose uncertainty reaches them (``held_correlated``, columns), G Sigma_h in their units:
        an estimate absorbs part of a held parameter's true deviation from nominal, so the two
        are correlated (an uncertainty budget of the corrected device needs it).
    held_correlated : tuple of str
    held_uncertainty : dict
        ``{name: u}`` of each of ``held_correlated``: the standard uncertainty its hold was
        counted with, in its unit (its tolerance's; for a statistical hold, with the part of
        its change the noise does not explain added, sqrt(u^2 + max(change^2 - se^2, 0))).
    """

    mechanism: MechanismBase
    calibrated: MechanismBase
    parameters: dict[str, ParameterEstimate]
    frame: dict[str, Any]
    identifiability: Identifiability
    covariance: Array
    correlation: Array
    unknowns: tuple[str, ...]
    estimated: tuple[str, ...]
    before: Array
    after: Array
    weights: Array
    outliers: tuple[int, ...]
    instrument_sigma: float
    sigma_from: str
    residual_sigma: float
    loss: str
    loss_scale: float
    status: str
    message: str
    validation: Validation | None
    inputs_from: str
    points: int
    observations: int
    point_ids: tuple[str, ...] = ()
    inputs_commanded: bool = True
    chi_square: float | None = None
    chi_square_dof: int = 0
    held_covariance: Array = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))
    held_correlated: tuple[str, ...] = ()
    held_uncertainty: dict[str, float] = dataclasses.field(default_factory=dict)

    @property
    def gain_threshold(self) -> float:
        """What the systematic error removed must exceed to count as a gain: the instrument's
        standard uncertainty of a point, sqrt(3) sigmas per coordinate, mm."""
        return math.sqrt(3.0) * self.instrument_sigma

    @property
    def removed(self) -> float | None:
        """The systematic error the calibration removes from held-out points, in quadrature:
        sqrt(nominal_rms^2 - calibrated_rms^2), mm (0 when it removes none; None without a
        validation, or when a held-out posture could not be predicted). The noise adds in
        quadrature to both rms values, so their difference would understate what is removed
        where the noise is comparable to it."""
        v = self.validation
        if v is None or v.holdout is None:
            return None
        h = v.holdout
        if not (math.isfinite(h.nominal_rms) and math.isfinite(h.calibrated_rms)):
            return None
        return math.sqrt(max(h.nominal_rms**2 - h.calibrated_rms**2, 0.0))

    @property
    def gain_p(self) -> float | None:
        """The one-sided p of the held-out improvement: Wilcoxon's signed-rank test of each
        point's nominal minus calibrated mean squared held-out error (the flagged outliers
        apart; a point's replicates are one sample, held out together), None without a
        validation or with no point changed."""
        v = self.validation
        if v is None or v.holdout is None or self.removed is None:
            return None
        h = v.holdout
        keep = np.ones(len(h.nominal), dtype=bool)
        keep[list(h.flagged)] = False
        ids = np.asarray(self.point_ids, dtype=object)[keep]
        if ids.size == 0:
            return None
        _, group = np.unique(ids, return_inverse=True)
        count = np.bincount(group)
        diff = (np.bincount(group, weights=h.nominal[keep] ** 2)
                - np.bincount(group, weights=h.calibrated[keep] ** 2)) / count
        if not np.any(diff != 0):
            return None
        with np.errstate(all="ignore"):
            p = scipy.stats.wilcoxon(diff, alternative="greater").pvalue
        return float(p)

    @property
    def gain(self) -> bool:
        """Whether the calibration is a gain: the systematic error removed (:attr:`removed`)
        exceeds :attr:`gain_threshold`, and the held-out improvement over the points is
        significant (:attr:`gain_p` below :data:`FIT_ALPHA`). False without a validation,
        when a held-out posture could not be predicted, or when nothing is estimated."""
        removed, p = self.removed, self.gain_p
        return (bool(self.estimated) and removed is not None and removed > self.gain_threshold
                and p is not None and p < FIT_ALPHA and not self.on_bound)

    @property
    def on_bound(self) -> tuple[str, ...]:
        """The estimated parameters on a bound of :data:`BOUND_FACTOR` tolerances: no
        estimate there (the device file or the model is wrong), so no gain either."""
        return tuple(n for n, p in self.parameters.items() if p.at_bound)

    @property
    def identified(self) -> str:
        """What the campaign identified, in one sentence."""
        ident = self.identifiability
        candidates = len(ident.names) - 6
        structural = len(ident.base) - 6
        stat = structural - len(self.estimated)
        text = (f"{self.points} point(s), {self.observations} observation(s): the measuring "
                f"frame and {structural} combination(s) of the {candidates} candidate "
                f"parameter(s) are determined in principle (rank {ident.rank})")
        if stat > 0:
            text += (f"; the noise leaves {stat} of them no better known than their tolerance "
                     "and the data do not move them: held")
        kept = [n for n in self.estimated if self.parameters[n].reason]
        if kept:
            text += (f"; {', '.join(kept)} no better known than their tolerance but moved by "
                     "the data: estimated")
        names = ", ".join(self.estimated) if self.estimated else "none"
        return text + f"; estimated: {names}"

    @property
    def chi_square_p(self) -> float | None:
        """The upper-tail p of the residuals' chi-square on its degrees of freedom (None when
        the instrument's sigma was estimated from the residuals, or no degree is left)."""
        if self.chi_square is None or self.chi_square_dof < 1:
            return None
        return float(scipy.stats.chi2.sf(self.chi_square, self.chi_square_dof))

    @property
    def model_fit(self) -> str:
        """Whether the model explains the measurements to their noise, in one sentence: the
        chi-square test of the residual coordinates the fit kept (outliers apart) against the
        instrument's sigma, on their degrees of freedom, at :data:`FIT_ALPHA` either way."""
        rs, s = self.residual_sigma, self.instrument_sigma
        if self.sigma_from.startswith("estimated"):
            return (f"the residuals are {rs:.3g} mm per coordinate; the instrument's "
                    "uncertainty was estimated from them, so whether the model explains the "
                    "measurements to their noise cannot be judged (give a gauge study or "
                    "--instrument-sigma)")
        p_upper = self.chi_square_p
        if p_upper is None or self.chi_square is None:
            return (f"the residuals are {rs:.3g} mm per coordinate; no degree of freedom is "
                    "left to test them against the instrument's uncertainty")
        dof = self.chi_square_dof
        p_lower = float(scipy.stats.chi2.cdf(self.chi_square, dof))
        apart = (f", the {len(self.outliers)} flagged observation(s) apart"
                 if self.outliers else "")
        test = (f"chi-square {self.chi_square:.4g} on {dof} degrees of freedom{apart}, "
                f"{self.chi_square / dof:.3g} per degree")
        ratio = rs / s
        rs = s * math.sqrt(self.chi_square / dof)   # of what the fit kept: the test's own
        if ratio > 100.0:
            return (f"the residuals ({self.residual_sigma:.3g} mm per coordinate) are "
                    f"{ratio:.3g} times the "
                    f"instrument's uncertainty ({s:.3g} mm), far beyond what a calibration "
                    "explains: check the measurements' units (mm) and that --device is the "
                    "campaign's device")
        if p_upper < FIT_ALPHA:
            return (f"the residuals ({rs:.3g} mm per coordinate) exceed the instrument's "
                    f"uncertainty ({s:.3g} mm): {test}, {p_clause(p_upper)}: the model leaves "
                    "an error it does not explain (an effect it lacks, a wrong device file, or "
                    "an instrument less precise than stated)")
        if p_lower < FIT_ALPHA:
            return (f"the residuals ({rs:.3g} mm per coordinate) are smaller than the "
                    f"instrument's uncertainty ({s:.3g} mm) allows: {test}, lower tail "
                    f"{p_clause(p_lower)}: the instrument is more precise than stated, or the "
                    "fit follows the noise")
        return (f"the residuals ({rs:.3g} mm per coordinate) are consistent with the "
                f"instrument's uncertainty ({s:.3g} mm): {test}, {p_clause(p_upper)}: the "
                "model explains the measurements to their noise")

    @property
    def verdict(self) -> str:
        """The outcome in one sentence (held-out errors of the observations the fit kept; the
        flagged outliers apart)."""
        v = self.validation
        if self.status != "converged":
            return f"the fit did not converge ({self.message}): no corrected device"
        if not self.estimated:
            shown = ""
            if v is not None and v.holdout is not None and math.isfinite(v.holdout.nominal_rms):
                shown = (f", held-out rms {v.holdout.nominal_rms:.4g} mm "
                         f"({v.holdout.method})")
            return ("nothing estimated (every parameter held, each with its reason): the "
                    f"nominal device with its best-fit frame{shown}; no calibrated device to "
                    "compare with it (to estimate: measure more postures spread over the "
                    "workspace, kinverify design --optimal N)")
        if v is None or v.holdout is None:
            return ("no held-out validation (" + (v.note if v is not None and v.note
                                                  else "not run") + "): the gain is unproven")
        h = v.holdout
        if not (math.isfinite(h.nominal_rms) and math.isfinite(h.calibrated_rms)):
            return ("a held-out posture could not be assembled with the parameters fitted "
                    "without it: the gain is unproven")
        bound = self.on_bound
        caveat = ""
        if h.flagged and h.flagged_nominal_rms is not None \
                and h.flagged_calibrated_rms is not None:
            caveat += (f"; the {len(h.flagged)} observation(s) flagged as outliers are "
                       f"validated apart: held-out rms {h.flagged_nominal_rms:.4g} mm -> "
                       f"{h.flagged_calibrated_rms:.4g} mm")
        removed = self.removed or 0.0
        test = (f"Wilcoxon's test of the {self.points} point(s)' improvement, "
                f"{p_clause(self.gain_p)}")
        if removed > self.gain_threshold and bound:
            return (f"held-out rms {h.nominal_rms:.4g} mm -> {h.calibrated_rms:.4g} mm "
                    f"({h.method}): it removes {removed:.3g} mm (in quadrature), but with "
                    f"{', '.join(bound)} on a bound of {BOUND_FACTOR:g} tolerances, where no "
                    "estimate is trusted: the device file or the model is wrong there, and "
                    "the gain is not a calibration's (check the device file and the model)"
                    + caveat)
        if removed > self.gain_threshold and not self.gain:
            return (f"held-out rms {h.nominal_rms:.4g} mm -> {h.calibrated_rms:.4g} mm "
                    f"({h.method}): it removes {removed:.3g} mm (in quadrature), more than "
                    f"the instrument's uncertainty of a point ({self.gain_threshold:.3g} mm), "
                    f"but not significantly over the points ({test}, not below "
                    f"{FIT_ALPHA:g}): the gain is unproven (measure more postures spread over "
                    "the workspace, kinverify design --optimal N)" + caveat)
        if self.gain:
            return (f"held-out rms {h.nominal_rms:.4g} mm -> {h.calibrated_rms:.4g} mm "
                    f"({h.ratio:.3g} times smaller, {h.method}): it removes a systematic error "
                    f"of {removed:.3g} mm (in quadrature), more than the instrument's "
                    f"uncertainty of a point ({self.gain_threshold:.3g} mm), significantly "
                    f"({test}): the calibration helps" + caveat)
        return (f"held-out rms {h.nominal_rms:.4g} mm -> {h.calibrated_rms:.4g} mm "
                f"({h.method}): the systematic error it removes, {removed:.3g} mm in "
                f"quadrature, is no more than the instrument's uncertainty of a point "
                f"({self.gain_threshold:.3g} mm); the nominal device with a fitted frame is as "
                "good (to do better: measure more postures spread over the workspace, "
                "kinverify design --optimal N, and check the device file and the instrument's "
                "sigma)" + (f"; {', '.join(bound)} on a bound of {BOUND_FACTOR:g} tolerances: "
                            "the device file or the model may be wrong there" if bound else "")
                + caveat)

    def __repr__(self) -> str:
        lines = [f"{self.observations} observations of {self.points} points; "
                 f"{self.status} ({self.loss} loss); device {self.mechanism.kind}: "
                 f"{self.mechanism.name}",
                 f"estimated: {', '.join(self.estimated) or 'none'}; held: "
                 f"{len(self.parameters) - len(self.estimated)} of {len(self.parameters)}; "
                 f"instrument sigma {self.instrument_sigma:.4g} mm"]
        v = self.validation
        if v is not None and v.holdout is not None:
            h = v.holdout
            lines.append(f"held-out rms {h.nominal_rms:.4g} -> {h.calibrated_rms:.4g} mm "
                         f"({h.method}); gain: {'yes' if self.gain else 'no'}")
        return result_repr("Calibration", lines)

    def _table(self) -> Table:
        ps = list(self.parameters.values())
        summary = [("observations", f"{self.observations} of {self.points} points"),
                   ("instrument", f"{self.instrument_sigma:.4g} mm per coordinate, "
                                  f"{self.sigma_from}"),
                   ("identifiable", self.identified),
                   ("fit", f"{self.status} ({self.loss} loss): {self.model_fit}"),
                   ("in-sample rms", f"{np.sqrt(np.mean(self.before**2)):.4f} -> "
                                     f"{np.sqrt(np.mean(self.after**2)):.4f} mm (nominal "
                                     "parameters with a best-fit frame -> calibrated)"),
                   ("verdict", self.verdict)]
        return Table(
            "Calibration: each parameter, in its unit inside the library (angles in rad)",
            {"parameter": [p.name for p in ps], "unit": [p.unit for p in ps],
             "nominal": [p.nominal for p in ps], "estimate": [p.estimate for p in ps],
             "change": [p.change for p in ps], "std_error": [p.std_error for p in ps],
             "std_error_noise": [p.std_error_noise for p in ps],
             "change_over_sigma": [p.change_over_sigma for p in ps],
             "held": [p.held for p in ps], "tolerance": [p.tolerance for p in ps],
             "at_bound": [p.at_bound for p in ps],
             "beyond_tolerance": [p.beyond_tolerance for p in ps],
             "reason": [p.reason for p in ps]},
            summary, index="parameter")

    def as_dict(self) -> dict[str, Any]:
        """Every number, JSON-ready (the document of ``kinverify calibrate --json``)."""
        def stats(e: Array) -> dict[str, float]:
            return {"rms": float(np.sqrt(np.mean(e**2))), "max": float(e.max()),
                    "mean": float(e.mean())}

        return {
            "kinverify": __version__, "status": self.status, "message": self.message,
            "verdict": self.verdict, "gain": self.gain, "gain_threshold": self.gain_threshold,
            "removed": self.removed, "gain_p": self.gain_p,
            "identified": self.identified, "model_fit": self.model_fit,
            "mechanism": {"kind": self.mechanism.kind, "name": self.mechanism.name},
            "inputs_from": self.inputs_from, "observations": self.observations,
            "points": self.points, "loss": self.loss,
            "instrument_sigma": self.instrument_sigma, "instrument_sigma_from": self.sigma_from,
            "loss_scale": self.loss_scale, "inputs_commanded": self.inputs_commanded,
            "residual_sigma": self.residual_sigma,
            "chi_square": {"value": self.chi_square, "dof": self.chi_square_dof,
                           "p": self.chi_square_p},
            "parameters": {k: v.as_dict() for k, v in self.parameters.items()},
            "frame": self.frame, "identifiability": self.identifiability.as_dict(),
            "estimated": list(self.estimated),
            "correlation": {"unknowns": list(self.unknowns),
                            "matrix": [[_finite(v) for v in row] for row in self.correlation]},
            "held_covariance": {"estimated": list(self.estimated),
                                "held": list(self.held_correlated),
                                "matrix": [[_finite(v) for v in row]
                                           for row in self.held_covariance]},
            "residuals": {"before": stats(self.before), "after": stats(self.after),
                          "per_observation": {"point": list(self.point_ids),
                                              "before": self.before.tolist(),
                                              "after": self.after.tolist(),
                                              "weight": self.weights.tolist()}},
            "outliers": list(self.outliers),
            "validation": self.validation.as_dict() if self.validation is not None else None,
        }


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def _checked_sigma(instrument_sigma: float) -> float:
    if isinstance(instrument_sigma, bool) or not isinstance(instrument_sigma, int | float) \
            or not (math.isfinite(instrument_sigma) and instrument_sigma > 0):
        raise InvalidInputError(f"the instrument's standard uncertainty must be a positive "
                                f"length in mm, got {instrument_sigma!r}",
                                name="instrument_sigma")
    return float(instrument_sigma)


def _estimated_sigma(result: FitResult) -> tuple[float, str]:
    r = result.residuals
    n, p = r.size, result.problem.size
    s = float(1.4826 * np.median(np.abs(r - np.median(r))) * math.sqrt(n / max(n - p, 1)))
    return max(s, 1e-6), ("estimated from the campaign: 1.4826 x the median absolute deviation "
                          "of the residual coordinates of a robust fit of the identifiable "
                          "parameters (no gauge study or --instrument-sigma given)")


def _weighted_ss(result: FitResult, weights: Array) -> float:
    """sum w r^2 of a fit's residual coordinates with fixed weights ``w`` (the full model's:
    the robust loss's weights held fixed, so that two fits' sums compare)."""
    return float(np.sum(weights * result.residuals ** 2))


def _solve(mech: MechanismBase, obs: Observations, candidates: list[int], frame0: Array,
           exempt: set[str], loss: Loss, sigma: float | None
           ) -> tuple[FitResult, Identifiability, dict[str, str], dict[str, str],
                      dict[str, float], float, float]:
    """Identifiability, the fit, the statistical holds tested.

    Returns the fit, the identifiability, the holds, the parameters kept although poorly
    determined (with the test that kept them), the statistically held parameters' standard
    uncertainties (sqrt(u^2 + max(change^2 - se^2, 0)): their tolerance's and the part of
    their change the noise does not explain; a part out of its tolerance by less than the
    noise can show is not assumed within it), the
    instrument sigma (``sigma``, or the
    residuals' robust spread when None) and the loss scale: the larger of that sigma and the
    spread (a stated sigma below what the residuals show would make the robust loss an
    absolute-deviation fit whose covariance is too small). The spread is 1.4826 MAD of the
    residual coordinates of a soft_l1 fit of the identifiable parameters, scaled by a first
    least-squares fit's MAD, corrected for the unknowns fitted.

    A parameter is a candidate for the statistical hold when the noise leaves it no better
    known than its own uncertainty; it is held only when the data do not move it: its change
    within :data:`HOLD_Z` noise standard errors of nominal (the Wald test), and holding it
    with the others held so far raising the residuals' chi-square (with the full model's
    robust weights, over sigma^2) by no more than the chi-square quantile of
    1 - :data:`HOLD_ALPHA` with as many degrees of freedom as parameters held (the likelihood
    ratio test against the model with every identifiable parameter free). When the sigma is
    not stated, or the full model's residuals exceed it (their chi-square test rejects at
    :data:`FIT_ALPHA`), the rise is judged against the full model's own residual variance
    instead (the F test). Either test keeps it estimated, and the reason names the test.
    """
    params = mech.parameters
    probe = Problem(mech, obs, candidates)
    x_nominal = np.concatenate([frame0, params.to_vector()[candidates]])
    ident = analyse(probe.jacobian(x_nominal), probe.names, scales_of(probe), len(obs),
                    prefer=tuple(exempt), units=probe.units, source=obs.source)
    held = {k: (v + " (although --free named it: no campaign of these postures can estimate "
                "it)" if k in exempt else v) for k, v in ident.held.items()}
    free = [i for i in candidates if params[i].name not in held]
    start = np.concatenate([frame0, params.to_vector()[free]])
    first = fit(Problem(mech, obs, free), start, loss="linear", f_scale=1.0)
    # the residuals' robust spread: a least-squares fit's residuals are pulled by outliers,
    # so fit again with a robust loss at their MAD and take the MAD of that fit's
    second = fit(first.problem, first.x, loss="soft_l1", f_scale=_estimated_sigma(first)[0])
    spread = _estimated_sigma(second)[0]
    stated = sigma is not None
    sigma = spread if sigma is None else sigma
    scale = max(sigma, spread)
    full = fit(Problem(mech, obs, free), np.concatenate([frame0, params.to_vector()[free]]),
               loss=loss, f_scale=scale)
    weights = loss_weights(full.residuals, loss, scale)
    ss_full = _weighted_ss(full, weights)
    dof_full = full.residuals.size - full.problem.size
    # the likelihood ratio test's scale: the stated sigma while the full model explains the
    # residuals to it (chi-square test), else the full model's own residual variance (F test)
    chi2_full = ss_full / sigma**2
    use_f = (not stated or dof_full < 1
             or float(scipy.stats.chi2.sf(chi2_full, max(dof_full, 1))) < FIT_ALPHA)
    s2_full = ss_full / dof_full if dof_full >= 1 else math.inf
    kept: dict[str, str] = {}
    u_held: dict[str, float] = {}
    stat_held: list[int] = []
    result = full
    while True:
        se = np.sqrt(np.abs(np.diag(result.covariance)))[6:]
        theta = result.problem.parameters(result.x)
        ratio = [(se[k] / default_scale(params[i]) if np.isfinite(se[k]) else np.inf, k)
                 for k, i in enumerate(free)
                 if params[i].name not in exempt and params[i].name not in kept]
        worst = max(ratio, default=(0.0, -1))
        if worst[0] <= 1.0:
            return result, ident, held, kept, u_held, sigma, scale
        k = worst[1]
        i = free[k]
        p = params[i]
        u = default_scale(p)
        change = float(theta[i] - p.nominal)
        poorly = (f"the campaign's noise alone leaves it +/- {_in_unit(se[k], p.unit)}, no "
                  f"better than its own uncertainty +/- {_in_unit(u, p.unit)} (its tolerance "
                  "as a standard uncertainty)")
        z = abs(change) / se[k] if np.isfinite(se[k]) and se[k] > 0 else 0.0
        p_wald = float(2.0 * scipy.stats.norm.sf(z))
        if z > HOLD_Z:
            kept[p.name] = (f"{poorly}, but the data move it {_in_unit(change, p.unit)} from "
                            f"nominal, {z:.3g} standard errors (Wald test: more than "
                            f"{HOLD_Z:g}, {p_clause(p_wald)}): estimated, not held")
            continue
        trial_free = [j for j in free if j != i]
        trial = fit(Problem(mech, obs, trial_free),
                    np.concatenate([result.x[:6], np.delete(result.x[6:], k)]),
                    loss=loss, f_scale=scale)
        dof = len(stat_held) + 1
        rise_ss = max(_weighted_ss(trial, weights) - ss_full, 0.0)
        if use_f:
            stat = rise_ss / dof / s2_full
            p_lr = float(scipy.stats.f.sf(stat, dof, dof_full)) if dof_full >= 1 else 1.0
            test = (f"raises the residuals' sum of squares by {stat:.3g} times the full "
                    f"model's residual variance per parameter held (F test on {dof} and "
                    f"{dof_full} degrees of freedom, {p_clause(p_lr)}")
        else:
            stat = rise_ss / sigma**2
            p_lr = float(scipy.stats.chi2.sf(stat, dof))
            test = (f"raises the residuals' chi-square by {stat:.3g} on {dof} degree(s) of "
                    f"freedom (likelihood ratio test, {p_clause(p_lr)}")
        if p_lr < HOLD_ALPHA:
            kept[p.name] = (f"{poorly}, but holding it {test} < {HOLD_ALPHA:.2g}): estimated, "
                            "not held")
            continue
        held[p.name] = (f"{poorly}, and the data do not move it: its change "
                        f"{_in_unit(change, p.unit)} is {z:.2g} standard errors (Wald test, "
                        f"{p_clause(p_wald)}) and holding it {test}): estimating it would add "
                        "noise; held at its nominal value")
        stat_held.append(i)
        # the part of its change the noise does not explain (E[change^2] = delta^2 + se^2)
        # added to its tolerance's uncertainty: a part out of its tolerance by less than
        # the noise can show is not assumed within it
        u_held[p.name] = math.sqrt(u**2 + max(change**2 - se[k]**2, 0.0))
        free = trial_free
        result = trial


def _in_unit(value: float, unit: str) -> str:
    """A value with its unit at the user's edge (degrees for radians), 3 digits."""
    name, factor = display_unit(unit)
    return f"{value * factor:.3g} {name}"


#: A gauge parameter whose effect the estimated unknowns reproduce to within this share is a
#: pure convention (a rigid motion the frame and the estimates absorb exactly).
_PURE_GAUGE = 1e-6


def _consider_covariance(result: FitResult, mech: MechanismBase, obs: Observations,
                         held: Sequence[int], u_held: Mapping[str, float] | None = None
                         ) -> tuple[Array, Array, tuple[str, ...]]:
    """The estimates' covariance from the held parameters' own uncertainty: G Sigma_h G^T, G
    = -(J^T J)^-1 J^T J_h (the sensitivity of the estimates to a held value; the M-estimate's
    mean psi' cancels); and the cross-covariance of the unknowns (frame, estimates) with the
    held parameters that count, G Sigma_h, (6 + k, h), with their names: the estimates move
    with a held parameter's true value.

    A gauge parameter counts only when it is not a pure convention at the solution: when a
    held parameter (an offset held by the file, say) keeps the estimates from absorbing its
    rigid motion exactly. ``u_held`` overrides a held parameter's standard uncertainty (a
    statistical hold's: its tolerance's and the part of its change the noise does not explain).
    """
    params = mech.parameters
    uncertain = [i for i in held if params[i].uncertain]
    none = np.zeros((len(result.covariance), 0))
    if not uncertain:
        return np.zeros_like(result.covariance), none, ()
    problem = result.problem
    wide = Problem(mech, obs, [*problem.free, *uncertain], theta=problem.theta)
    x_wide = np.concatenate([result.x, problem.theta[uncertain]])
    jac = wide.jacobian(x_wide)
    j_free, j_held = jac[:, :problem.size], jac[:, problem.size:]
    with np.errstate(all="ignore"):
        gain, *_ = np.linalg.lstsq(j_free, -j_held, rcond=None)
        rest = np.linalg.norm(j_held + j_free @ gain, axis=0)
        size = np.linalg.norm(j_held, axis=0)
    gauge = mech.calibration_gauge()
    keep = np.array([params[i].name not in gauge or not rest[k] <= _PURE_GAUGE * size[k]
                     for k, i in enumerate(uncertain)])
    if not np.all(np.isfinite(gain)):
        return np.full_like(result.covariance, np.inf), none, ()
    u = u_held or {}
    var = np.array([u.get(params[i].name, params[i].standard_uncertainty or 0.0)
                    for i in uncertain]) ** 2 * keep
    cross = gain * var
    counted = np.flatnonzero(var > 0)
    return (np.asarray(cross @ gain.T), np.asarray(cross[:, counted]),
            tuple(params[uncertain[k]].name for k in counted))


@one_blas_thread
def calibrate(mech: Mechanism, campaign: MeasurementSet, *,
              gauge: GaugeStudy | None = None, instrument_sigma: float | None = None,
              loss: Loss = "soft_l1", fix: Sequence[str] = (), free: Sequence[str] = (),
              folds: int = 5, rng: np.random.Generator | None = None,
              validate: bool = True, progress: Progress | None = None) -> Calibration:
    """Calibrate a mechanism's parameters and the measuring frame from a campaign.

    Parameters
    ----------
    mech : Mechanism
        The device, with its nominal parameters, tolerances and fixed flags.
    campaign : MeasurementSet
        Measured points (mm, in a frame of the device), with commanded inputs or nominal
        points.
    gauge : GaugeStudy, optional
        The instrument's gauge study: its standard uncertainty (see the module).
    instrument_sigma : float, optional
        The instrument's standard uncertainty per coordinate, mm (overrides the gauge).
    loss : {"soft_l1", "huber", "linear"}
    fix, free : sequence of str
        Parameters to hold, or to estimate even where the device file holds them or the
        campaign determines them poorly (the statistical hold spares them; a parameter the
        postures cannot tell from others is held all the same, and the reason says so).
    folds : int
        k of the k-fold validation (besides leaving out one point at a time).
    rng : numpy.random.Generator, optional
        Shuffles the points into the k folds (default: seed 0).
    validate : bool
        Run the validation (two fits per fold).
    progress : callable, optional
        Told ``(fits done, fits planned)``: the calibration's own fit counts one, each
        validation fold one more (:func:`~.validation.planned_folds`; the last call
        has done == total: :mod:`kinverify.progress`).

    Raises
    ------
    InvalidInputError
        An unknown loss or parameter name, a parameter both fixed and freed, a freed parameter
        of tolerance 0, a non-positive instrument sigma, or fewer equations than unknowns.
    DatasetError
        Campaign inputs the device cannot take, nominal points it cannot reach, a frame it
        lacks, or postures that do not determine the measuring frame.
    """
    mech = as_mechanism(mech)
    if loss not in LOSSES:
        raise InvalidInputError(f"loss must be one of {', '.join(LOSSES)}, got {loss!r}",
                                name="loss")
    if isinstance(folds, bool) or not isinstance(folds, int) or folds < 0:
        raise InvalidInputError(f"folds must be a whole number >= 0, got {folds!r}",
                                name="folds")
    sigma = _checked_sigma(instrument_sigma) if instrument_sigma is not None else None
    obs = observations(campaign, mech)
    candidates, held = candidate_parameters(mech, fix, free)
    n = len(obs)
    if 3 * n <= 6 + len(free):
        raise InvalidInputError(f"{n} observation(s) give {3 * n} equations for the measuring "
                                f"frame's 6 DOFs and {len(free)} freed parameter(s): measure "
                                "more postures", name="campaign")
    frame_problem = Problem(mech, obs, [])
    frame_only = fit(frame_problem, frame_problem.initial_frame(), loss="linear", f_scale=1.0)
    if sigma is not None:
        sigma_from = "stated: --instrument-sigma"
    elif gauge is not None:
        sigma = instrument_sigma_of(gauge)
        if not sigma > 0:
            raise DatasetError("the gauge study's measured distances do not vary (their "
                               "standard deviation is 0, a display's resolution?): state the "
                               "instrument's uncertainty (`instrument_sigma`)",
                               path=gauge.source)
        sigma_from = (f"the gauge study ({Path(gauge.source).name}): the pooled standard "
                      f"deviation of its distances, {sigma * math.sqrt(2):.4g} mm, over sqrt(2)")
    else:
        sigma_from = ""
    base, ident, auto_held, kept, u_held, sigma, loss_scale = _solve(
        mech, obs, candidates, frame_only.x, set(free), loss, sigma)
    planned = 1 + (planned_folds(len(set(obs.point)), folds) if validate else 0)
    if progress is not None:
        progress(1, planned)
    if not sigma_from:
        sigma_from = _estimated_sigma(base)[1]
    if base.problem.size == 6:
        # nothing estimated: the "calibration" is the nominal device with its least-squares
        # frame, the very model of "before" (no pair differing only by the loss function)
        base = frame_only
    held |= auto_held
    params = mech.parameters
    problem = base.problem
    theta = problem.parameters(base.x)
    held_index = [i for i, p in enumerate(params) if p.name in held]
    cov_noise = base.covariance
    consider, cross, cross_held = _consider_covariance(base, mech, obs, held_index, u_held)
    cov = cov_noise + consider
    se = np.sqrt(np.abs(np.diag(cov)))
    se_noise = np.sqrt(np.abs(np.diag(cov_noise)))
    free_names = problem.names[6:]
    estimates: dict[str, ParameterEstimate] = {}
    for i, p in enumerate(params):
        if p.name in free_names:
            k = 6 + free_names.index(p.name)
            estimates[p.name] = ParameterEstimate(
                p.name, p.unit, p.nominal, float(theta[i]), _finite(se[k]), _finite(se_noise[k]),
                False, kept.get(p.name), p.tolerance, p.name in base.at_bound, p.tolerance_kind)
        else:
            estimates[p.name] = ParameterEstimate(p.name, p.unit, p.nominal, p.nominal, None,
                                                  None, True, held[p.name], p.tolerance,
                                                  tolerance_kind=p.tolerance_kind)
    frame = {"rotation_deg": np.degrees(base.x[:3]).tolist(),
             "translation": base.x[3:6].tolist(),
             "std_errors": {d: _finite(float(np.degrees(e)) if d.startswith("r") else float(e))
                            for d, e in zip(FRAME_DOF, se[:6], strict=True)}}
    mech_cov = cov[6:, 6:]
    comp = base.residuals.reshape(-1, 3)
    weights = loss_weights(comp, loss, loss_scale).min(axis=1)
    spread = max(sigma, _estimated_sigma(base)[0])
    outliers = tuple(int(i) for i in np.flatnonzero(np.abs(comp).max(axis=1)
                                                    > OUTLIER_SIGMAS * spread))
    kept_rows = np.setdiff1d(np.arange(n), np.asarray(outliers, dtype=np.intp))
    chi_square = (None if sigma_from.startswith("estimated")
                  else float(np.sum(comp[kept_rows] ** 2) / sigma**2))
    chi_square_dof = 3 * kept_rows.size - problem.size
    validation = None
    if validate:
        told = None if progress is None else (
            lambda done, total: progress(1 + done, None if total is None else 1 + total))
        validation = validate_calibration(mech, obs, problem.free, base.x, frame_only.x,
                                          loss=loss, f_scale=loss_scale, folds=folds, rng=rng,
                                          exclude=outliers, progress=told)
    ordered = {p.name: held[p.name] for p in params if p.name in held}
    names = problem.names
    d_all = np.sqrt(np.abs(np.diag(cov)))
    with np.errstate(all="ignore"):
        corr_all = cov / np.outer(d_all, d_all)
    correlated = [(names[i], names[j], float(corr_all[i, j])) for i in range(len(names))
                  for j in range(i + 1, len(names))
                  if np.isfinite(corr_all[i, j]) and abs(corr_all[i, j]) > CORRELATION_LIMIT]
    return Calibration(
        mechanism=mech, calibrated=mech.with_parameters(theta), parameters=estimates,
        frame=frame, identifiability=dataclasses.replace(ident, held=ordered,
                                                         correlated=correlated),
        covariance=mech_cov, correlation=np.asarray(corr_all), unknowns=names,
        estimated=free_names,
        before=frame_only.errors, after=base.errors, weights=np.asarray(weights),
        outliers=outliers, instrument_sigma=sigma, sigma_from=sigma_from,
        residual_sigma=base.sigma, loss=loss, loss_scale=loss_scale,
        inputs_commanded=obs.commanded,
        status="converged" if base.success else "not converged", message=base.message,
        validation=validation, inputs_from=obs.inputs_from,
        points=len(dict.fromkeys(obs.point)), observations=n, point_ids=obs.point,
        chi_square=chi_square, chi_square_dof=chi_square_dof,
        held_covariance=cross[6:], held_correlated=cross_held,
        held_uncertainty={h: float(u_held.get(h, params[h].standard_uncertainty or 0.0))
                          for h in cross_held})
