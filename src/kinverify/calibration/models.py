"""Which parameters to calibrate: the models a user names, fitted in stages, and the choice
among them that does not overfit.

=============== =========================================================================
model           estimates (beside the measuring frame)
=============== =========================================================================
registration    the markers' positions on the tip (a robot's; none for other mechanisms)
offsets         the registration's, and every joint offset the postures identify
full            every parameter the postures identify (a full model is never minimal: the
                rank test holds what the frame, the markers or another joint absorbs)
significant     the full model's candidates, each kept only when the data determine it
                better than its tolerance or move it (the calibration's statistical hold)
regularised     the full model's, with a Gaussian prior on all but the offsets model's: the
                maximum a posteriori estimate (ridge regression) at each prior width of
                :data:`PRIOR_WIDTHS`, the width chosen as ``auto`` chooses a model
=============== =========================================================================

The regularised model's prior is centred on the device's values (nominal: the placements'
errors zero) and holds every parameter of the full model but the markers and the offsets,
which stay as free as in the offsets model (and any parameter ``free`` names). A prior that
does not depend on the data keeps the k-fold honest: each fold's estimate is its own. Its
widths are multiples of each parameter's prior scale (:func:`prior_scale`): its tolerance as a
standard uncertainty where the device states one, else 1 mm for a length and 1 mrad for an
angle (two errors that move a point 1 m away alike). Between the offsets model (a width of
zero) and the full model (no prior, an infinite width), the width is the one number the choice
sets: by the validation session when there is one, else by the training session's held-out
points (k-fold, or leaving one point out with ``folds`` 0), every width on the same folds and
scored on every observation (each fit's flagged outliers too).

Each model after the registration starts where the one before it ended (``offsets`` from the
registration's markers, ``full`` and ``significant`` from the offsets): at a marker's nominal
position on a joint's axis, that joint's offset moves nothing and would be held for it.

``auto`` fits them all and chooses the one with the smallest rms 3-D error on the validation
session (``--validate``) when there is one, else on the training session's held-out points
(within :data:`TIE` of the smallest, the simpler model); never on a hold-out session. The
choice and every model's score are said. A choice made on the validation session is the best
of several on it: its figure there is optimistic, and only a hold-out session
(``--holdout``) measures the chosen model without that bias.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..campaign.records import MeasurementSet
from ..errors import InvalidInputError
from ..mechanism import Mechanism, MechanismBase, Parameter, as_mechanism
from .fit import calibrate
from .problem import default_scale, fix_and_free
from .problem import expand_names as expand_names  # the tests import it from here
from .sessions import SessionResult, session_errors, session_result

__all__ = ["CHOICES", "MODELS", "PRIOR_WIDTHS", "ModelChoice", "SessionCalibration",
           "calibrate_model", "calibrate_sessions", "model_parameters", "prior_scale"]

#: The models, in the order they are fitted.
MODELS = ("registration", "offsets", "full", "significant", "regularised")
#: The regularised model's prior widths, in multiples of each parameter's prior scale.
PRIOR_WIDTHS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0)
#: Scores within this share of the smallest tie: the choice takes the simpler model (the
#: weaker prior among the widths), not a difference the next seed would reverse.
TIE = 1e-3
#: What ``--model`` takes.
CHOICES = (*MODELS, "auto")


def _is_offset(name: str) -> bool:
    return name.endswith((".offset", "_offset"))


def model_parameters(mech: Mechanism, model: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The parameters a model estimates whatever the statistics say (``free``) and those it
    may estimate when the data determine them (``candidates``, ``free`` among them).

    Raises
    ------
    InvalidInputError
        An unknown model.
    """
    if model not in MODELS:
        raise InvalidInputError(f"model must be one of {', '.join(CHOICES)}, got {model!r}",
                                name="model")
    m = as_mechanism(mech)
    gauge = m.calibration_gauge()
    names = [p.name for p in m.parameters if p.name not in gauge and not p.fixed
             and p.tolerance != 0]
    markers = tuple(n for n in names if n.startswith("marker."))
    offsets = tuple(n for n in names if _is_offset(n))
    if model == "registration":
        return markers, markers
    if model == "offsets":
        return (*markers, *offsets), (*markers, *offsets)
    if model in ("full", "regularised"):
        return tuple(names), tuple(names)
    return markers, tuple(names)


def prior_scale(p: Parameter) -> float:
    """A parameter's prior scale, in its unit: its tolerance as a standard uncertainty where it
    is stated, else 1 mm for a length and 1 mrad for an angle, else the solver's scale (see
    the module)."""
    if p.standard_uncertainty is not None and p.standard_uncertainty > 0:
        return float(p.standard_uncertainty)
    return {"mm": 1.0, "rad": 1e-3}.get(p.unit, default_scale(p))


@dataclasses.dataclass(frozen=True)
class ModelChoice:
    """The model calibrated, and how it was chosen.

    Attributes
    ----------
    model : str
        The model of the result.
    asked : str
        What was asked (a model, or ``auto``).
    scores : dict
        ``{model: rms mm}`` on what the choice looked at (``auto`` only; the regularised
        model's at its chosen width).
    by : str
        What the choice looked at (``auto``, or the regularised model's width): the validation
        session, or the k-fold.
    stages : dict
        ``{model: Calibration}`` of every model fitted (the regularised one at its chosen
        width).
    width : float or None
        The regularised model's chosen prior width, in multiples of the prior scales (None:
        not fitted).
    widths : dict
        ``{width: rms mm}`` of every prior width tried, on what the choice looked at (inf: no
        held-out error; None in :meth:`as_dict`).
    """

    model: str
    asked: str
    scores: dict[str, float]
    by: str
    stages: dict[str, Any]
    width: float | None = None
    widths: dict[float, float] = dataclasses.field(default_factory=dict)

    def _named(self, model: str) -> str:
        if model == "regularised" and self.width is not None:
            return (f"regularised model (prior width {self.width:g} x the prior scales: the "
                    "tolerances as standard uncertainties, else 1 mm and 1 mrad)")
        return f"{model} model"

    @property
    def why(self) -> str:
        """The choice in one sentence."""
        tie = f"within {TIE:.1%} of the smallest rms 3-D error on {self.by}"
        if self.asked != "auto":
            head = f"the {self._named(self.model)}, as asked"
            if self.model == "regularised" and self.widths and self.width is not None:
                head += (f"; its width the smallest rms 3-D error on {self.by}"
                         if self.widths[self.width] == min(self.widths.values())
                         else f"; its width the weakest prior {tie}")
            return head
        if self.scores[self.model] > min(self.scores.values()):
            return (f"auto: the {self._named(self.model)}, the simplest {tie} ("
                    + self._ranked() + ")")
        return (f"auto: the {self._named(self.model)}, the smallest rms 3-D error on "
                f"{self.by} ({self._ranked()})")

    def _ranked(self) -> str:
        return ", ".join(
            f"{k}{f' (width {self.width:g})' if k == 'regularised' and self.width else ''} "
            + (f"{v:.3f} mm" if math.isfinite(v) else "no held-out error")
            for k, v in sorted(self.scores.items(), key=lambda kv: kv[1]))

    def as_dict(self) -> dict[str, Any]:
        def finite(v: float) -> float | None:
            return v if math.isfinite(v) else None

        return {"model": self.model, "asked": self.asked, "by": self.by or None,
                "scores": {k: finite(v) for k, v in self.scores.items()}, "why": self.why,
                "prior_width": self.width,
                "prior_widths": {f"{k:g}": finite(v) for k, v in self.widths.items()} or None,
                "estimated": {k: list(c.estimated) for k, c in self.stages.items()}}


def _rebased(cal: Any, mech: MechanismBase, model: str, outside: set[str],
             freed: Sequence[str], previous: str | None) -> Any:
    """A stage's calibration told against the device as given (its nominal values), not the
    stage's start (the ``previous`` model's estimate; None: the device), the parameters
    outside its model held for that reason, and a parameter held where the previous model put
    it said so."""
    why = f"not in the {model} model"

    def reason(n: str, r: str | None) -> str | None:
        if n in outside:
            return why
        if r and n not in freed:
            r = r.replace("although `free` named it", f"although the {model} model names it")
        if r and previous and cal.parameters[n].estimate != mech.parameters[n].nominal:
            r = r.replace("held at its nominal value", f"held at the {previous} model's "
                          "estimate")
        return r

    params = {n: dataclasses.replace(e, nominal=mech.parameters[n].nominal,
                                     reason=reason(n, e.reason))
              for n, e in cal.parameters.items()}
    held = {n: reason(n, r) or "" for n, r in cal.identifiability.held.items()}
    return dataclasses.replace(
        cal, mechanism=mech, parameters=params,
        identifiability=dataclasses.replace(cal.identifiability, held=held),
        baseline=f"the {previous} model" if previous else cal.baseline)


def calibrate_model(mech: Mechanism, campaign: MeasurementSet, model: str, *,
                    validate: MeasurementSet | None = None, validate_label: str = "",
                    fix: Sequence[str] = (), free: Sequence[str] = (),
                    **options: Any) -> tuple[Any, ModelChoice]:
    """Calibrate ``mech`` on ``campaign`` with a model (see the module), or choose one.

    Parameters
    ----------
    mech : Mechanism
    campaign : MeasurementSet
        The training session.
    model : str
        One of :data:`CHOICES`.
    validate : MeasurementSet, optional
        The one session ``auto`` may look at.
    fix, free : sequence of str
        Held out of, or added to, every model (names or glob patterns).
    **options
        The calibration's other options (loss, instrument sigma, folds, rng, progress).

    Returns
    -------
    Calibration, ModelChoice
        The chosen model's calibration (told against ``mech``'s nominal values) and the choice.
    """
    if model not in CHOICES:
        raise InvalidInputError(f"model must be one of {', '.join(CHOICES)}, got {model!r}",
                                name="model")
    device = as_mechanism(mech)
    names = device.parameters.names
    held, freed = fix_and_free(names, fix, free)   # as calibrate reads them
    fixed = set(held)
    both = fixed & set(freed)
    if both:
        raise InvalidInputError(f"{', '.join(sorted(both))} both fixed and freed", name="fix")
    wanted = MODELS if model == "auto" else MODELS[:MODELS.index(model) + 1]
    if model in ("full", "significant", "regularised"):
        wanted = ("registration", "offsets", model)
    by = ""
    folds = options.get("folds", 5)
    campaign_points = len(dict.fromkeys(campaign.point))
    if model in ("auto", "regularised"):
        by = (f"the validation session {validate_label}".rstrip() if validate is not None
              else "the training session's k-fold held-out points" if folds >= 2
              else "the training session's leave-one-point-out held-out points")
    folds_for_choice = model in ("auto", "regularised") and validate is None
    # a candidate's score needs one scheme: the k-fold when asked, else leaving one point out
    scored: bool | str = ("k-fold" if folds >= 2 else True) if folds_for_choice else False
    # every candidate is scored on the same k folds: each call shuffles with a copy of the
    # caller's generator, not with one generator advancing from call to call
    given = options.pop("rng", None)

    def calibrate_one(*args: Any, **kwargs: Any) -> Any:
        return calibrate(*args, rng=copy.deepcopy(given), **kwargs)

    def score(cal: Any) -> float:
        if validate is not None:
            return float(np.sqrt(np.mean(session_errors(cal, validate) ** 2)))
        # every observation's held-out error, the fit's flagged outliers too: the candidates
        # are compared on the same points (each flags its own)
        v = cal.validation
        held = None if v is None else v.kfold if v.kfold is not None else v.holdout
        if held is None:
            return math.inf
        return float(np.sqrt(np.mean(held.calibrated ** 2)))

    def best(scores: Mapping[Any, float], order: Callable[[Any], Any]) -> Any:
        """The smallest score; within :data:`TIE` of it, the first in ``order``."""
        finite = [v for v in scores.values() if math.isfinite(v)]
        if not finite:
            raise InvalidInputError(
                f"nothing held out to choose by: the training session's {campaign_points} "
                f"points give no held-out error at `folds` {folds} (too few to leave some "
                f"out with {len(names)} parameters, or too many to leave one out at a time "
                "without folds): give another session (`validate`), more points or `folds` "
                "of 2 or more", name="folds")
        low = min(finite)
        return min((k for k, v in scores.items() if v <= low * (1 + TIE)), key=order)

    stages: dict[str, Any] = {}
    calls: dict[str, tuple[MechanismBase, dict[str, Any]]] = {}
    widths: dict[float, float] = {}
    width = None
    start: MechanismBase = device
    flat = set(model_parameters(device, "offsets")[0])   # the markers and the offsets
    for name in wanted:
        forced, candidates = model_parameters(device, name)
        forced = tuple(n for n in (*forced, *freed) if n not in fixed)
        allowed = {*candidates, *freed} - fixed
        hold = tuple(n for n in names if n not in allowed)
        last = name == wanted[-1] and model not in ("auto", "regularised")
        call = {"free": forced, "fix": hold, **options}
        shrunk = sorted(n for n in allowed if n not in flat and n not in freed)
        if name != "regularised" or not shrunk:
            stages[name] = calibrate_one(start, campaign, validate=True if last else scored,
                                         **call)
        else:
            tried = {}
            for k in PRIOR_WIDTHS:
                prior = {n: k * prior_scale(device.parameters[n]) for n in shrunk}
                tried[k] = calibrate_one(start, campaign, validate=scored, **call,
                                         prior=prior)
                widths[k] = score(tried[k])
            width = best(widths, lambda k: -k)   # within a tie: the weaker prior
            call["prior"] = tried[width].prior
            stages[name] = tried[width]
        calls[name] = (start, call)
        if name in ("registration", "offsets"):
            start = start.with_parameters(stages[name].calibrated.parameters)
    scores: dict[str, float] = {}
    chosen = model
    if model == "auto":
        scores = {k: score(c) for k, c in stages.items()}
        chosen = best(scores, MODELS.index)   # within a tie: the simpler model
    result = stages[chosen]
    if result.validation is None or scored == "k-fold":   # validate the choice in full
        begun, call = calls[chosen]
        result = calibrate_one(begun, campaign, validate=True, **call)
    _, candidates = model_parameters(device, chosen)
    outside = {n for n in names if n not in {*candidates, *freed} and n not in fixed}
    previous = {"registration": None, "offsets": "registration"}.get(chosen, "offsets")
    return (_rebased(result, device, chosen, outside, freed, previous),
            ModelChoice(chosen, model, scores, by, stages, width, widths))


@dataclasses.dataclass(frozen=True)
class SessionCalibration:
    """A calibration with its model choice and the other sessions it predicts.

    Attributes
    ----------
    calibration : Calibration
    choice : ModelChoice or None
        None when no model was named (the calibration's own choice of what to estimate).
    sessions : tuple of SessionResult
        The validation session first, then the hold-out ones, in the order given.
    """

    calibration: Any
    choice: ModelChoice | None
    sessions: tuple[SessionResult, ...]

    @property
    def validated_gain(self) -> str | None:
        """The validation session's proof of a gain, in one sentence (None: it proves none,
        or there is no validation session). A hold-out session decides nothing."""
        cal = self.calibration
        for s in self.sessions:
            if s.role == "validate" and cal.estimated and s.gain(cal.gain_threshold):
                return (f"the validation session {s.file} proves the gain: rms "
                        f"{s.nominal_rms:.3f} -> {s.calibrated_rms:.3f} mm, {s.removed():.3f} "
                        f"mm removed in quadrature (more than {cal.gain_threshold:.3g} mm), "
                        f"p = {s.gain_p():.2g}")
        return None

    def notes(self) -> dict[str, str]:
        """The model and each session's errors as provenance lines (a corrected URDF's)."""
        out = {}
        if self.choice is not None:
            out["model"] = self.choice.why
        for s in self.sessions:
            out[f"{s.role} {s.file}"] = (f"{s.n} postures, rms {s.nominal_rms:.3f} mm "
                                         f"(registration) -> {s.calibrated_rms:.3f} mm")
        return out

    def as_dict(self) -> dict[str, Any]:
        """The calibration's document with ``model`` and ``validation.sessions``."""
        doc = self.calibration.as_dict()
        doc["model"] = self.choice.as_dict() if self.choice is not None else None
        validation = doc.get("validation") or {}
        doc["validation"] = validation | {"sessions": [s.as_dict() for s in self.sessions]}
        return doc


def calibrate_sessions(mech: Mechanism, campaign: MeasurementSet, *,
                       model: str | None = None,
                       validate: tuple[str, MeasurementSet] | None = None,
                       holdouts: Sequence[tuple[str, MeasurementSet]] = (),
                       fix: Sequence[str] = (), free: Sequence[str] = (),
                       **options: Any) -> SessionCalibration:
    """Calibrate on a training session, with a model or the calibration's own choice, and
    predict the other sessions of the same device with the training estimate.

    Parameters
    ----------
    mech : Mechanism
    campaign : MeasurementSet
        The training session.
    model : str, optional
        One of :data:`CHOICES`; None: every candidate the data determine (the calibration's
        statistical hold), in one stage.
    validate : (label, MeasurementSet), optional
        The one session ``auto`` may look at; predicted and reported.
    holdouts : sequence of (label, MeasurementSet)
        Sessions only predicted and reported: never fitted, never looked at by a choice.
    fix, free : sequence of str
        Names or glob patterns (see :func:`calibrate_model`).
    **options
        The calibration's other options.

    Raises
    ------
    DatasetError
        A session of another device (other inputs), or one the device cannot take.
    """
    device = as_mechanism(mech)
    sessions = ([("validate", *validate)] if validate is not None else []) + [
        ("holdout", *h) for h in holdouts]
    choice = None
    reference = None
    if model is None:
        cal = calibrate(device, campaign, fix=fix, free=free, **options)
    else:
        cal, choice = calibrate_model(device, campaign, model,
                                      validate=validate[1] if validate else None,
                                      validate_label=validate[0] if validate else "",
                                      fix=fix, free=free, **options)
        reference = choice.stages["registration"]
    if sessions and reference is None:
        _, first = calibrate_model(device, campaign, "registration", fix=fix,
                                   **{**options, "folds": 0})
        reference = first.stages["registration"]
    results = tuple(session_result(label, role, m, cal, reference, campaign)
                    for role, label, m in sessions)
    return SessionCalibration(cal, choice, results)
