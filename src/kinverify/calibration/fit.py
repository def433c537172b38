"""Calibrating a mechanism's parameters and the measuring frame from a campaign.

:func:`calibrate` runs, for any :class:`~kinverify.mechanism.MechanismBase`:

1. the commanded inputs (the campaign's columns, else the inverse kinematics of its nominal
   points with the nominal parameters, said so: :func:`.problem.observations`);
2. a best-fit frame with the nominal parameters, by least squares (the registration's): the
   error a better measuring frame alone would leave ("before"; the least-squares frame gives
   the nominal device its smallest rms, so that the gain is not flattered by the baseline);
3. the candidates: every parameter not held by the device file (``fixed``), by ``fix``, by the
   mechanism's gauge (:meth:`~kinverify.mechanism.MechanismBase.calibration_gauge`) or by a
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
from typing import Literal

import numpy as np
import scipy.stats
from numpy.typing import NDArray

from .._threads import one_blas_thread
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
    fix_and_free,
    observations,
)
from .result import FIT_ALPHA, Calibration, ParameterEstimate, _finite
from .solver import LOSSES, FitResult, Loss, fit, loss_weights, prior_rows, scales_of
from .validation import planned_folds, validate_calibration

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


def instrument_sigma_of(gauge: GaugeStudy) -> float:
    """The instrument's standard uncertainty per coordinate from a gauge study: the pooled
    sample standard deviation of its measured distances over sqrt(2), mm."""
    dev = np.asarray(gauge.deviations, dtype=np.float64)
    pooled = float(np.sqrt(np.mean(np.var(dev, axis=0, ddof=1))))
    return pooled / math.sqrt(2.0)



def _checked_prior(prior: Mapping[str, float] | None, mech: MechanismBase
                   ) -> dict[str, float]:
    """The prior's widths, each a positive finite number for a parameter of ``mech``."""
    if not prior:
        return {}
    names = set(mech.parameters.names)
    for name, width in prior.items():
        if name not in names:
            raise InvalidInputError(f"the prior names {name!r}, not a parameter of "
                                    f"{mech.name}", name="prior")
        if isinstance(width, bool) or not isinstance(width, int | float) \
                or not (math.isfinite(width) and width > 0):
            raise InvalidInputError(f"the prior width of {name} must be a positive number in "
                                    f"its unit, got {width!r}", name="prior")
    return {n: float(w) for n, w in prior.items()}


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
                          "parameters (no gauge study or `instrument_sigma` given)")


def _weighted_ss(result: FitResult, weights: Array) -> float:
    """sum w r^2 of a fit's residual coordinates with fixed weights ``w`` (the full model's:
    the robust loss's weights held fixed, so that two fits' sums compare)."""
    return float(np.sum(weights * result.residuals ** 2))


def _widths(prior: Mapping[str, float] | None, mech: MechanismBase,
            free: Sequence[int] | NDArray[np.intp]) -> Array | None:
    """The prior widths of the free parameters ``free`` (inf: none), or None: no prior."""
    if not prior:
        return None
    params = mech.parameters
    return np.array([prior.get(params[int(i)].name, math.inf) for i in free])


def _solve(mech: MechanismBase, obs: Observations, candidates: list[int], frame0: Array,
           exempt: set[str], loss: Loss, sigma: float | None,
           prior: Mapping[str, float] | None = None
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

    ``prior`` (``{name: width}``) adds a Gaussian prior at the values ``mech`` holds to the
    fit and the holds' trial fits (:func:`~.solver.fit`), not to the spread's: the noise is
    the data's, so that a width means the same whatever the data.
    """
    params = mech.parameters
    probe = Problem(mech, obs, candidates)
    x_nominal = np.concatenate([frame0, params.to_vector()[candidates]])
    ident = analyse(probe.jacobian(x_nominal), probe.names, scales_of(probe), len(obs),
                    prefer=tuple(exempt), units=probe.units, source=obs.source)
    held = {k: (v + " (although `free` named it: no campaign of these postures can estimate "
                "it)" if k in exempt else v) for k, v in ident.held.items()}
    free = [i for i in candidates if params[i].name not in held]
    start = np.concatenate([frame0, params.to_vector()[free]])
    first = fit(Problem(mech, obs, free), start, loss="linear", f_scale=1.0)
    # the residuals' robust spread: a least-squares fit's residuals are pulled by outliers,
    # so fit again with a robust loss at their MAD and take the MAD of that fit's (without
    # the prior: the noise is the data's, whatever the prior's width)
    second = fit(first.problem, first.x, loss="soft_l1", f_scale=_estimated_sigma(first)[0])
    spread = _estimated_sigma(second)[0]
    stated = sigma is not None
    sigma = spread if sigma is None else sigma
    scale = max(sigma, spread)
    full = fit(Problem(mech, obs, free), np.concatenate([frame0, params.to_vector()[free]]),
               loss=loss, f_scale=scale, prior=_widths(prior, mech, free))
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
                 if params[i].name not in exempt and params[i].name not in kept
                 and params[i].name not in (prior or {})]
        worst = max(ratio, default=(0.0, -1))
        if worst[0] <= 1.0:
            return result, ident, held, kept, u_held, sigma, scale
        k = worst[1]
        i = free[k]
        p = params[i]
        u = default_scale(p)
        change = float(theta[i] - p.nominal)
        own = ("its tolerance as a standard uncertainty" if p.standard_uncertainty
               else "no tolerance stated: 1e-3 of its value or of one unit, a guess")
        poorly = (f"the campaign's noise alone leaves it +/- {_in_unit(se[k], p.unit)}, no "
                  f"better than its own uncertainty +/- {_in_unit(u, p.unit)} ({own})")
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
                    loss=loss, f_scale=scale, prior=_widths(prior, mech, trial_free))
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
        # a prior's rows hold the estimates too: G = -(J^T J + f^2 W^-2)^-1 J^T J_h
        rows = prior_rows(problem, result.prior, result.f_scale)[0]
        j_prior = np.zeros((int(np.count_nonzero(rows)), problem.size))
        j_prior[np.arange(j_prior.shape[0]), np.flatnonzero(rows)] = rows[rows > 0]
        gain, *_ = np.linalg.lstsq(np.vstack([j_free, j_prior]),
                                   -np.vstack([j_held, np.zeros((j_prior.shape[0],
                                                                 j_held.shape[1]))]),
                                   rcond=None)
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
              validate: bool | Literal["k-fold"] = True, progress: Progress | None = None,
              prior: Mapping[str, float] | None = None) -> Calibration:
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
        postures cannot tell from others is held all the same, and the reason says so). A
        name may be a glob pattern (``*.offset``, ``marker.*``); what a ``fix`` pattern matches
        and ``free`` names is estimated (``fix=("*",), free=("marker.*",)``).
    folds : int
        k of the k-fold validation (besides leaving out one point at a time).
    rng : numpy.random.Generator, optional
        Shuffles the points into the k folds (default: seed 0).
    validate : bool or "k-fold"
        Run the validation (two fits per fold); ``"k-fold"``: the k-fold alone, not leaving one
        point out, while ``folds`` asks one (a model choice's score; the k-fold stands for it).
    progress : callable, optional
        Told ``(fits done, fits planned)``: the calibration's own fit counts one, each
        validation fold one more (:func:`~.validation.planned_folds`; the last call
        has done == total: :mod:`kinverify.progress`).
    prior : dict, optional
        ``{name: width}``: a Gaussian prior on these parameters, centred on ``mech``'s values,
        of these standard deviations (their units): the estimate is the maximum a posteriori
        one and its covariance the posterior's (:mod:`~.solver`); every validation fold has it
        too. A parameter the prior names is estimated wherever the postures identify it.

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
    widths = _checked_prior(prior, mech)
    # a pattern holds what `free` does not name: --fix '*' --free 'marker.*'
    fix, free = fix_and_free(mech.parameters.names, fix, free)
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
        sigma_from = "stated: `instrument_sigma`"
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
        mech, obs, candidates, frame_only.x, set(free), loss, sigma, widths)
    planned = 1 + (planned_folds(len(set(obs.point)), folds, validate is True)
                   if validate else 0)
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
                                          exclude=outliers, progress=told,
                                          prior=_widths(widths, mech, problem.free),
                                          lopo=validate is True)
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
                          for h in cross_held},
        prior={n: w for n, w in widths.items() if n in free_names})
