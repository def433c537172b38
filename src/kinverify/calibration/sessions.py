"""Other sessions of the same device predicted with a calibration fitted on one: the held-out
error that no fold of the training session can give (another day, other postures, the
instrument set up again).

A session is predicted with the training estimate whole: the calibrated device and the
measuring frame fitted on the training session (a session measured in another frame of the
instrument is another experiment: register it first). Its error is the 3-D distance between
each measured point and the predicted one, mm.

Its postures are grouped against the training ones, because extrapolation is where a model
with many parameters fails:

- ``repeated``: every joint within :data:`REPEAT_TOLERANCE` of one training posture;
- ``new``: not repeated, every joint within the training range widened by :data:`MARGIN`;
- ``out of range``: some joint beyond the training range by more than :data:`MARGIN`.

Both thresholds are in SI units, as FIGAROH states them: radians for a revolute joint, metres
for a prismatic one (0.01 m = 10 mm inside).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..campaign.records import MeasurementSet
from ..errors import DatasetError
from ..mechanism import Coordinate, MechanismBase
from .problem import Problem, observations

__all__ = ["GROUPS", "MARGIN", "REPEAT_TOLERANCE", "SessionResult", "frame_vector",
           "posture_groups", "session_errors", "session_result"]

Array = NDArray[np.float64]

#: A joint repeats a training posture's within this, rad (or m for a prismatic joint).
REPEAT_TOLERANCE = 0.01
#: A joint beyond the training range by more than this is out of range, rad (or m).
MARGIN = 0.05
#: The posture groups, in the order they are reported.
GROUPS = ("repeated", "new", "out of range")


def frame_vector(cal: Any) -> Array:
    """A calibration's measuring frame as the solver's six unknowns (rad, mm)."""
    return np.concatenate([np.radians(cal.frame["rotation_deg"]),
                           np.asarray(cal.frame["translation"], dtype=np.float64)])


def session_errors(cal: Any, m: MeasurementSet, mech: MechanismBase | None = None) -> Array:
    """The 3-D error (n,), mm, of each observation of ``m`` predicted with the calibration's
    device (or ``mech``) and its measuring frame.

    Raises
    ------
    DatasetError
        A session the device cannot take (its inputs, its postures).
    """
    device = cal.calibrated if mech is None else mech
    obs = observations(m, device)
    predicted = Problem(device, obs, []).predict(frame_vector(cal))
    return np.asarray(np.linalg.norm(obs.measured - predicted, axis=1), dtype=np.float64)


def _si(inputs: Sequence[Coordinate]) -> Array:
    """The factor from each input's unit to SI (mm -> m), 1 for radians."""
    return np.array([1e-3 if c.unit == "mm" else 1.0 for c in inputs])


def posture_groups(training: Array, postures: Array, inputs: Sequence[Coordinate]
                   ) -> NDArray[np.str_]:
    """Each posture's group against the training postures (see the module).

    Parameters
    ----------
    training : ndarray, shape (n, k)
    postures : ndarray, shape (m, k)
        Inputs in the library's units (rad, mm); a ``marker`` input is ignored.
    inputs : sequence of Coordinate
        The k inputs.

    Returns
    -------
    ndarray of str, shape (m,)
    """
    keep = [i for i, c in enumerate(inputs) if c.unit != "index"]
    scale = _si(inputs)[keep]
    t = np.asarray(training, dtype=np.float64)[:, keep] * scale
    q = np.asarray(postures, dtype=np.float64)[:, keep] * scale
    lo, hi = t.min(axis=0), t.max(axis=0)
    beyond = np.any((q < lo - MARGIN) | (q > hi + MARGIN), axis=1)
    repeated = np.zeros(len(q), dtype=bool)
    for start in range(0, len(q), 4096):   # (block, n, k) at a time: bounded memory
        block = q[start:start + 4096]
        near = np.all(np.abs(block[:, None, :] - t[None, :, :]) <= REPEAT_TOLERANCE, axis=2)
        repeated[start:start + 4096] = np.any(near, axis=1)
    out = np.where(repeated, GROUPS[0], np.where(beyond, GROUPS[2], GROUPS[1]))
    return np.asarray(out, dtype=np.str_)


def _rms(e: Array) -> float | None:
    return float(np.sqrt(np.mean(e ** 2))) if e.size else None


def rms_standard_error(e: Array) -> float | None:
    """The standard error of the rms of errors ``e`` (n,) as an estimate of the rms over such
    postures, mm: the delta method, sd(e^2) / (2 rms sqrt(n)) (None below 2 errors; 0 when
    every error is 0)."""
    e = np.asarray(e, dtype=np.float64)
    if e.size < 2:
        return None
    rms = float(np.sqrt(np.mean(e ** 2)))
    if rms == 0:
        return 0.0
    return float(np.std(e ** 2, ddof=1) / (2.0 * rms * np.sqrt(e.size)))


@dataclasses.dataclass(frozen=True)
class SessionResult:
    """A session predicted with the training estimate.

    Attributes
    ----------
    file : str
    role : str
        ``validate`` (a model choice may look at it) or ``holdout`` (only reported).
    nominal, calibrated : ndarray, shape (n,)
        3-D errors, mm: of the reference model (the nominal device with the best-fit frame and
        markers only: the registration) and of the calibrated one.
    groups : ndarray of str, shape (n,)
        Each observation's posture group (:func:`posture_groups`).
    """

    file: str
    role: str
    nominal: Array
    calibrated: Array
    groups: NDArray[np.str_]

    @property
    def n(self) -> int:
        return len(self.calibrated)

    @property
    def nominal_rms(self) -> float:
        return float(np.sqrt(np.mean(self.nominal ** 2)))

    @property
    def calibrated_rms(self) -> float:
        return float(np.sqrt(np.mean(self.calibrated ** 2)))

    @property
    def calibrated_rms_se(self) -> float | None:
        """The calibrated rms's standard error over the session's postures
        (:func:`rms_standard_error`), mm."""
        return rms_standard_error(self.calibrated)

    def removed(self) -> float:
        """The systematic error the calibration removes from the session, in quadrature:
        sqrt(nominal_rms^2 - calibrated_rms^2), mm (0 when it removes none)."""
        return float(np.sqrt(max(self.nominal_rms ** 2 - self.calibrated_rms ** 2, 0.0)))

    def gain_p(self) -> float:
        """The one-sided p of the improvement: Wilcoxon's signed-rank test of each
        observation's nominal minus calibrated squared error (1 when nothing changed)."""
        from scipy.stats import wilcoxon

        d = self.nominal ** 2 - self.calibrated ** 2
        if not np.any(d != 0):
            return 1.0
        return float(wilcoxon(d, alternative="greater").pvalue)

    def gain(self, threshold: float, alpha: float = 0.05) -> bool:
        """Whether the session proves a gain: more than ``threshold`` mm removed (the
        calibration's: the instrument's uncertainty of a point) and a significant improvement
        over the observations (p below ``alpha``)."""
        return self.removed() > threshold and self.gain_p() < alpha

    def as_dict(self) -> dict[str, Any]:
        """``{file, role, n, nominal_rms, calibrated_rms, calibrated_rms_se, removed, gain_p,
        groups: {group: {n, nominal_rms, calibrated_rms, calibrated_rms_se}}}`` (mm; ``_se``:
        the rms's standard error over the postures, :func:`rms_standard_error`)."""
        groups = {}
        for g in GROUPS:
            sel = self.groups == g
            groups[g] = {"n": int(sel.sum()), "nominal_rms": _rms(self.nominal[sel]),
                         "calibrated_rms": _rms(self.calibrated[sel]),
                         "calibrated_rms_se": rms_standard_error(self.calibrated[sel])}
        return {"file": self.file, "role": self.role, "n": self.n,
                "nominal_rms": self.nominal_rms, "calibrated_rms": self.calibrated_rms,
                "calibrated_rms_se": self.calibrated_rms_se,
                "removed": self.removed(), "gain_p": self.gain_p(), "groups": groups}


def session_result(file: str, role: str, m: MeasurementSet, cal: Any, reference: Any,
                   training: MeasurementSet) -> SessionResult:
    """Predict session ``m`` with the calibration ``cal`` and with the ``reference``
    calibration (the registration), its postures grouped against ``training``'s.

    Raises
    ------
    DatasetError
        A session without the device's inputs, or one it cannot take.
    """
    mech = cal.calibrated
    if m.inputs is None or training.inputs is None or m.input_names != training.input_names:
        raise DatasetError(f"the session has not the inputs of {mech.name} "
                           f"({', '.join(mech.input_names)}): is it the same robot's?",
                           path=m.source)
    return SessionResult(file, role, session_errors(reference, m), session_errors(cal, m),
                         posture_groups(training.inputs, m.inputs, mech.inputs))
