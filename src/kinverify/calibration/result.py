"""A calibration's result: every parameter's estimate and how sure it is
(:class:`ParameterEstimate`), the frame, the evidence, the validation and the verdict
(:class:`Calibration`), as text, tables and JSON. :mod:`.fit` computes it."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import scipy.stats
from numpy.typing import NDArray

from .._display import Table, Tabular, result_repr
from .._version import __version__
from ..formatting import p_clause
from ..mechanism import MechanismBase
from .identifiability import Identifiability
from .solver import BOUND_FACTOR
from .validation import Validation

__all__ = ["FIT_ALPHA", "Calibration", "ParameterEstimate"]

Array = NDArray[np.float64]

#: The level of the model's chi-square test (whether it explains the measurements to their
#: noise), either tail.
FIT_ALPHA = 0.05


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
    prior : dict
        ``{name: width}`` of the estimates a Gaussian prior held near the device's values (a
        regularised calibration: maximum a posteriori), in their units; empty: none.
    baseline : str
        What "before" is, the model every held-out and in-sample comparison starts from: the
        nominal device, or the model a staged fit started from (``the offsets model``), each
        with its best-fit frame.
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
    prior: dict[str, float] = dataclasses.field(default_factory=dict)
    baseline: str = "the nominal device"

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
                    "`instrument_sigma`)")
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
                    "explains: check the measurements' units (mm) and that `device` is the "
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
                    "workspace: an optimal design, `design_calibration`)")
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
                    "the workspace: an optimal design, `design_calibration`)" + caveat)
        if self.gain:
            return (f"held-out rms {h.nominal_rms:.4g} mm -> {h.calibrated_rms:.4g} mm "
                    f"({h.ratio:.3g} times smaller, {h.method}): it removes a systematic error "
                    f"of {removed:.3g} mm (in quadrature), more than the instrument's "
                    f"uncertainty of a point ({self.gain_threshold:.3g} mm), significantly "
                    f"({test}): the calibration helps" + caveat)
        return (f"held-out rms {h.nominal_rms:.4g} mm -> {h.calibrated_rms:.4g} mm "
                f"({h.method}): the systematic error it removes, {removed:.3g} mm in "
                f"quadrature, is no more than the instrument's uncertainty of a point "
                f"({self.gain_threshold:.3g} mm); {self.baseline} with a fitted frame is as "
                "good (to do better: measure more postures spread over the workspace, "
                "an optimal design, `design_calibration`, and check the device file and the "
                "instrument's "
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
            "prior": dict(self.prior) or None, "baseline": self.baseline,
            "validation": self.validation.as_dict() if self.validation is not None else None,
        }


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None

