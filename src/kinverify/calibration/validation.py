"""Validation that cannot lie: the calibration judged on points it did not see.

Every replicate of a point is held out together (a point's replicates share its posture: one
left in the training set would tell the fit where the held-out one is). For each fold, on the
training points only:

(a) the nominal parameters with a least-squares best-fit measuring frame: the error a better
    frame alone would leave (least squares gives the nominal device its smallest rms: the
    baseline does not flatter the gain);
(b) the calibration: the frame and the same estimated parameters, fitted again with the
    calibration's loss (the set of estimated parameters is the full campaign's: the folds
    measure how well the values are determined, not the choice of what to estimate);

and both predict the held-out points. The held-out error of (b) against (a) is the honest
gain of calibrating; the in-sample residuals flatter it, the more the more parameters.

Observations the full fit flagged as outliers (``exclude``) are never trained on and never
counted in the held-out statistics: a gross error would otherwise be "validated" against (and
inflate both rms values alike); each is still predicted by its fold's fit, and its errors are
reported apart (``flagged``).

When no parameter is estimated the calibrated model is the nominal one: each fold fits the
frame once and the two columns are the same numbers (no before/after pair).

Two schemes: **leave one point out** (as many folds as points; up to :data:`LOPO_LIMIT`
points) and **k-fold** (the points shuffled by a seeded generator into k groups). ``holdout``
is the leave-one-point-out result, or the k-fold one for a larger campaign (``method`` says
which).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..mechanism import Mechanism, MechanismBase, as_mechanism
from ..progress import Progress, Tally
from .problem import Observations, Problem
from .solver import Loss, fit

__all__ = ["LOPO_LIMIT", "HoldOut", "Validation", "fold_assignment", "planned_folds",
           "validate_calibration"]

Array = NDArray[np.float64]

#: Leave-one-point-out up to this many distinct points (one pair of fits each); beyond, the
#: k-fold result stands for it.
LOPO_LIMIT = 60


@dataclasses.dataclass(frozen=True)
class HoldOut:
    """Held-out errors of one validation scheme.

    Attributes
    ----------
    method : str
        ``leave-one-point-out`` or ``k-fold``.
    folds : int
    nominal, calibrated : ndarray, shape (n,)
        |measured - predicted| of each observation when its point was held out, mm: with the
        nominal parameters and a frame fitted to the others (a), with the calibration fitted
        to the others (b).
    unconverged : int
        Folds whose fit did not converge (their predictions are kept, and counted here).
    flagged : tuple of int
        Observations the full fit flagged as outliers: predicted, but neither trained on nor
        counted in the statistics (``flagged_*`` report them apart).
    """

    method: str
    folds: int
    nominal: Array
    calibrated: Array
    unconverged: int = 0
    flagged: tuple[int, ...] = ()

    @property
    def _kept(self) -> NDArray[np.bool_]:
        mask = np.ones(self.nominal.size, dtype=bool)
        mask[list(self.flagged)] = False
        return mask

    @staticmethod
    def _rms(e: Array) -> float:
        return float(np.sqrt(np.mean(e ** 2))) if e.size else float("nan")

    @property
    def nominal_rms(self) -> float:
        """Held-out rms error with the nominal parameters and a best-fit frame, mm (the
        flagged observations apart)."""
        return self._rms(self.nominal[self._kept])

    @property
    def calibrated_rms(self) -> float:
        """Held-out rms error with the calibrated parameters, mm (the flagged apart)."""
        return self._rms(self.calibrated[self._kept])

    @property
    def nominal_max(self) -> float:
        """Largest held-out error with the nominal parameters, mm (the flagged apart)."""
        return float(self.nominal[self._kept].max(initial=0.0))

    @property
    def calibrated_max(self) -> float:
        """Largest held-out error with the calibrated parameters, mm (the flagged apart)."""
        return float(self.calibrated[self._kept].max(initial=0.0))

    @property
    def flagged_nominal_rms(self) -> float | None:
        """The flagged observations' held-out rms with the nominal parameters, mm."""
        return self._rms(self.nominal[list(self.flagged)]) if self.flagged else None

    @property
    def flagged_calibrated_rms(self) -> float | None:
        """The flagged observations' held-out rms with the calibrated parameters, mm."""
        return self._rms(self.calibrated[list(self.flagged)]) if self.flagged else None

    @property
    def ratio(self) -> float:
        """nominal rms / calibrated rms (how many times smaller the error became)."""
        c = self.calibrated_rms
        return self.nominal_rms / c if c > 0 else float("inf")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (None for a held-out posture that could not be predicted)."""
        return {"method": self.method, "folds": self.folds,
                "nominal_rms": _finite(self.nominal_rms),
                "calibrated_rms": _finite(self.calibrated_rms),
                "nominal_max": _finite(self.nominal_max),
                "calibrated_max": _finite(self.calibrated_max), "ratio": _finite(self.ratio),
                "unconverged_folds": self.unconverged,
                "flagged": {"observations": list(self.flagged),
                            "nominal_rms": _finite(self.flagged_nominal_rms),
                            "calibrated_rms": _finite(self.flagged_calibrated_rms)},
                "per_observation": {"nominal": [_finite(v) for v in self.nominal],
                                    "calibrated": [_finite(v) for v in self.calibrated]}}


def _finite(v: float | None) -> float | None:
    return float(v) if v is not None and np.isfinite(v) else None


@dataclasses.dataclass(frozen=True)
class Validation:
    """Both schemes, and why one is missing when it is.

    Attributes
    ----------
    holdout : HoldOut or None
        Leave-one-point-out (or k-fold beyond :data:`LOPO_LIMIT` points).
    kfold : HoldOut or None
    note : str
        Why a scheme was not run, or "".
    """

    holdout: HoldOut | None
    kfold: HoldOut | None
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (the ``validation`` of ``calibrate --json``)."""
        return {"holdout": self.holdout.as_dict() if self.holdout else None,
                "kfold": self.kfold.as_dict() if self.kfold else None, "note": self.note}


def _groups(point: Sequence[str]) -> tuple[list[str], NDArray[np.intp]]:
    names = list(dict.fromkeys(point))
    index = {p: k for k, p in enumerate(names)}
    return names, np.array([index[p] for p in point], dtype=np.intp)


def fold_assignment(point: Sequence[str], folds: int, rng: np.random.Generator
                    ) -> NDArray[np.intp]:
    """Each observation's fold, 0 ... folds - 1: the points shuffled by ``rng`` and dealt
    round the folds, every replicate of a point in its point's fold."""
    names, group = _groups(point)
    perm = rng.permutation(len(names))
    of_point = np.empty(len(names), dtype=np.intp)
    of_point[perm] = np.arange(len(names)) % folds
    return np.asarray(of_point[group])


def planned_folds(points: int, folds: int, lopo: bool = True) -> int:
    """How many folds :func:`validate_calibration` fits (one or two fits each) for a campaign
    of ``points`` distinct points and a k-fold scheme of ``folds``: one per point left out (up
    to :data:`LOPO_LIMIT` points; none without ``lopo`` while a k-fold is asked), and k (none
    when k-fold would be leaving one point out again). Fewer are fitted when a split leaves
    too few equations."""
    if points < 2:
        return 0
    left = points if points <= LOPO_LIMIT and (lopo or int(folds) < 2) else 0
    k = int(folds)
    return left + (0 if (k >= points and left) or k < 2 else min(k, points))


def _scheme(mech: MechanismBase, obs: Observations, free: Sequence[int] | NDArray[np.intp],
            x_full: Array,
            frame0: Array, fold_of: NDArray[np.intp], folds: int, method: str, *,
            loss: Loss, f_scale: float, exclude: Sequence[int] = (),
            tally: Tally | None = None, prior: Array | None = None) -> HoldOut | None:
    nominal = np.full(len(obs), np.nan)
    calibrated = np.full(len(obs), np.nan)
    unconverged = 0
    trainable = np.ones(len(obs), dtype=bool)
    trainable[list(exclude)] = False
    for k in range(folds):
        test = np.flatnonzero(fold_of == k)
        train = np.flatnonzero((fold_of != k) & trainable)
        if test.size == 0:
            continue
        if 3 * train.size <= 6 + len(free):
            return None
        tr, te = obs.subset(train), obs.subset(test)
        frame_fit = fit(Problem(mech, tr, []), frame0, loss="linear", f_scale=1.0)
        nominal[test] = _errors(Problem(mech, te, []), frame_fit.x, te)
        if len(free) == 0:   # nothing estimated: the calibrated model is the nominal one
            calibrated[test] = nominal[test]
            unconverged += int(not frame_fit.success)
            if tally is not None:
                tally.add()
            continue
        cal_fit = fit(Problem(mech, tr, free), x_full, loss=loss, f_scale=f_scale, prior=prior)
        calibrated[test] = _errors(Problem(mech, te, free), cal_fit.x, te)
        unconverged += int(not (frame_fit.success and cal_fit.success))
        if tally is not None:
            tally.add()
    return HoldOut(method, folds, nominal, calibrated, unconverged,
                   tuple(int(i) for i in exclude))


def _errors(problem: Problem, x: Array, obs: Observations) -> Array:
    with np.errstate(all="ignore"):
        e = np.linalg.norm(obs.measured - problem.predict(x), axis=1)
    return np.asarray(np.where(np.isfinite(e), e, np.inf))


def validate_calibration(mech: Mechanism, obs: Observations,
                         free: Sequence[int] | NDArray[np.intp],
                         x_full: Array, frame0: Array, *, loss: Loss, f_scale: float,
                         folds: int = 5, rng: np.random.Generator | None = None,
                         exclude: Sequence[int] = (),
                         progress: Progress | None = None,
                         prior: Array | None = None, lopo: bool = True) -> Validation:
    """Held-out errors of a calibration: leave one point out, and k-fold.

    Parameters
    ----------
    mech : Mechanism
        The device with its nominal parameters.
    obs : Observations
    free : sequence of int
        The estimated parameters (indices into ``mech.parameters``), as the full fit chose them.
    x_full : ndarray
        The full fit's unknowns (each fold starts from them).
    frame0 : ndarray, shape (6,)
        The frame-only fit's frame (each fold's nominal fit starts from it).
    loss, f_scale
        As for the full fit.
    folds : int
        k of the k-fold scheme (at most the number of points; 0: none).
    rng : numpy.random.Generator, optional
        Shuffles the points into the k folds (default: seed 0, so that a result repeats).
    exclude : sequence of int
        Observations the full fit flagged as outliers (see the module).
    progress : callable, optional
        Told ``(folds fitted, folds planned)`` after each fold (:func:`planned_folds`; the
        last call has done == total: :mod:`kinverify.progress`).
    prior : ndarray, optional
        The free parameters' prior widths, as the full fit had them (every fold has them).
    lopo : bool
        False: no leaving one point out while a k-fold is asked (a model choice's score needs
        the k-fold alone); the k-fold then stands for it.
    """
    mech = as_mechanism(mech)
    names, group = _groups(obs.point)
    m = len(names)
    lopo = lopo or int(folds) < 2
    tally = Tally(progress, planned_folds(m, folds, lopo))
    result = _validate(mech, obs, free, x_full, frame0, names, group, loss=loss,
                       f_scale=f_scale, folds=folds, rng=rng, exclude=exclude, tally=tally,
                       prior=prior, lopo=lopo)
    tally.finish()
    return result


def _validate(mech: MechanismBase, obs: Observations, free: Sequence[int] | NDArray[np.intp],
              x_full: Array, frame0: Array, names: list[str], group: NDArray[np.intp], *,
              loss: Loss, f_scale: float, folds: int, rng: np.random.Generator | None,
              exclude: Sequence[int], tally: Tally, prior: Array | None = None,
              lopo: bool = True) -> Validation:
    m = len(names)
    notes = []
    holdout = None
    if m < 2:
        return Validation(None, None, "a single point: nothing to hold out")
    if m <= LOPO_LIMIT and lopo:
        holdout = _scheme(mech, obs, free, x_full, frame0, group, m, "leave-one-point-out",
                          loss=loss, f_scale=f_scale, exclude=exclude, tally=tally,
                          prior=prior)
        if holdout is None:
            notes.append(f"leaving one of {m} points out leaves fewer equations than the "
                         f"{6 + len(free)} unknowns")
    elif lopo:
        notes.append(f"{m} points: the k-fold result stands for leaving one point out")
    kfold = None
    k = int(folds)
    if k >= m and holdout is not None:
        notes.append(f"{k}-fold validation of {m} points is leaving one point out: not repeated")
    elif k >= 2:
        k = min(k, m)
        gen = rng if rng is not None else np.random.default_rng(0)
        kfold = _scheme(mech, obs, free, x_full, frame0, fold_assignment(obs.point, k, gen), k,
                        "k-fold", loss=loss, f_scale=f_scale, exclude=exclude, tally=tally,
                        prior=prior)
        if kfold is None:
            notes.append(f"a {k}-fold split leaves fewer equations than the "
                         f"{6 + len(free)} unknowns")
    elif folds:
        notes.append(f"{folds}-fold validation needs at least 2 points and 2 folds")
    if holdout is None and (m > LOPO_LIMIT or not lopo):
        holdout = kfold
    return Validation(holdout, kfold, "; ".join(notes))
