"""The corrected device file: the calibrated values in the input's schema, with their
uncertainty beside them and where they come from.

Every section of the input is kept (the writer of its kind writes them all); each estimated
parameter's key gets a comment ``was <nominal>; <estimate> +/- <sigma> <unit>``; a
``[calibration]`` table records the provenance: the campaign file and its SHA-256, the date,
the observations used, what was estimated and held, the held-out errors before and after, the
instrument's uncertainty, the loss and kinverify's version. The date is ``date`` when given,
else the day of ``SOURCE_DATE_EPOCH`` (UTC) when that is set (reproducible builds), else
today (UTC).

A calibration whose held-out error does not fall by more than the instrument's uncertainty is
refused (:class:`~kinverify.errors.CalibrationRefusedError`) unless ``force``; one that did not
converge always is. The diff is between the input and the corrected file, both as kinverify
writes them (so that it shows the values changed and the provenance added, not the input's
comments and layout).
"""

from __future__ import annotations

import datetime as _dt
import difflib
import hashlib
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _toml
from .._io import atomic_write_text, read_input
from .._version import __version__
from ..device_file import KINDS, device_file_text
from ..errors import CalibrationRefusedError, InvalidInputError
from ..mechanism import PlanarMechanism, display_unit

if TYPE_CHECKING:
    from .fit import Calibration

__all__ = ["Export", "calibration_date", "corrected_device", "export_calibration", "sha256_of"]


def calibration_date(date: str | None = None,
                     environ: Mapping[str, str] | None = None) -> str:
    """The date of a calibration, ``YYYY-MM-DD``: ``date`` (checked), else the UTC day of
    ``SOURCE_DATE_EPOCH``, else today (UTC).

    Raises
    ------
    InvalidInputError
        A date that is not ``YYYY-MM-DD``, or a SOURCE_DATE_EPOCH that is not whole seconds.
    """
    env = os.environ if environ is None else environ
    if date is not None:
        try:
            return _dt.date.fromisoformat(date).isoformat()
        except ValueError:
            raise InvalidInputError(f"--date must be YYYY-MM-DD, got {date!r}",
                                    name="date") from None
    epoch = env.get("SOURCE_DATE_EPOCH")
    if epoch is not None:
        try:
            return _dt.datetime.fromtimestamp(int(epoch), _dt.UTC).date().isoformat()
        except (ValueError, OverflowError, OSError):
            raise InvalidInputError(f"SOURCE_DATE_EPOCH must be whole seconds since 1970, got "
                                    f"{epoch!r}", name="SOURCE_DATE_EPOCH") from None
    return _dt.datetime.now(_dt.UTC).date().isoformat()


def sha256_of(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, hex.

    Raises
    ------
    InvalidInputError
        An unreadable file, naming it.
    """
    try:
        return hashlib.sha256(read_input(path)).hexdigest()
    except OSError as e:
        raise InvalidInputError(f"cannot read {path}: {e.strerror}", name="campaign") from None


def _shown(value: float, unit: str, digits: int = 6) -> str:
    name, factor = display_unit(unit)
    return f"{value * factor:.{digits}g} {name}".rstrip()


def _provenance(cal: Calibration, campaign: str, digest: str, date: str,
                device_source: str) -> dict[str, Any]:
    v = cal.validation
    h = v.holdout if v is not None else None
    record: dict[str, Any] = {
        "calibrated_by": f"kinverify {__version__} calibrate", "date": date,
        "campaign": campaign, "campaign_sha256": digest, "previous": device_source,
        "observations": cal.observations, "points": cal.points,
        "inputs": ("commanded" if cal.inputs_commanded
                   else "inverse kinematics of the nominal points"),
        "estimated": list(cal.estimated),
        "held": [n for n, p in cal.parameters.items() if p.held],
        "instrument_sigma_mm": cal.instrument_sigma, "loss": cal.loss,
        # the measuring frame found with them: the instrument's, not the device's (for the
        # record; nothing reads it back)
        "frame_rotation_deg": [float(f"{v:.6g}") for v in cal.frame["rotation_deg"]],
        "frame_translation_mm": [float(f"{v:.6g}") for v in cal.frame["translation"]]}
    if h is not None:
        record |= {"holdout": h.method, "holdout_rms_before_mm": h.nominal_rms,
                   "holdout_rms_after_mm": h.calibrated_rms,
                   "holdout_max_before_mm": h.nominal_max,
                   "holdout_max_after_mm": h.calibrated_max}
    # the estimates' standard uncertainties (units at the user's edge, in the order of
    # `estimated`) and correlation: an uncertainty budget of the corrected device reads them
    record["std_errors"] = [
        float(f"{(p.std_error or 0.0) * display_unit(p.unit)[1]:.6g}")
        for p in (cal.parameters[n] for n in cal.estimated)]
    k = len(cal.estimated)
    corr = np.asarray(cal.correlation)[6:6 + k, 6:6 + k] if k else np.zeros((0, 0))
    record["correlation"] = [[float(f"{v:.6g}") for v in row] for row in corr]
    # and their correlation with the held parameters whose tolerance reaches them (rows in the
    # order of `estimated`, columns of `held_correlated`): an estimate absorbs part of a held
    # parameter's deviation, so the budget must not take the two as independent
    cross = _held_correlation(cal)
    if cross is not None:
        record["held_correlated"] = list(cal.held_correlated)
        record["held_correlation"] = [[float(f"{v:.6g}") for v in row] for row in cross]
    record["gain"] = cal.gain
    # a device file holds finite numbers: a value that is not one is left out
    return {k: (float(f"{x:.6g}") if isinstance(x, float) else x) for k, x in record.items()
            if not (isinstance(x, float) and not math.isfinite(x))}


def _held_correlation(cal: Calibration) -> np.ndarray | None:
    """The estimates' correlation with the held parameters that reach them, (k, h), from
    :attr:`Calibration.held_covariance` over the estimates' whole standard errors and the held
    parameters' standard uncertainties (None when there is none, or not a finite one)."""
    cross = np.asarray(cal.held_covariance, dtype=np.float64)
    if not cal.held_correlated or cross.shape != (len(cal.estimated), len(cal.held_correlated)):
        return None
    se = np.array([cal.parameters[n].std_error or np.nan for n in cal.estimated])
    u = np.array([cal.mechanism.parameters[n].standard_uncertainty or np.nan
                  for n in cal.held_correlated])
    with np.errstate(all="ignore"):
        r = cross / np.outer(se, u)
    return np.clip(r, -1.0, 1.0) if np.isfinite(r).all() else None


def corrected_device(cal: Calibration, *, campaign: str | Path, date: str | None = None,
                     force: bool = False) -> PlanarMechanism:
    """The calibrated device with its provenance (nothing written).

    Parameters
    ----------
    cal : Calibration
    campaign : path
        The campaign file calibrated on (its SHA-256 is recorded).
    date : str, optional
        ``YYYY-MM-DD`` (see :func:`calibration_date`).
    force : bool
        Accept a calibration without a held-out gain.

    Raises
    ------
    CalibrationRefusedError
        Not converged; or no held-out gain without ``force``.
    """
    if cal.status != "converged":
        raise CalibrationRefusedError(f"the calibration did not converge ({cal.message}): no "
                                      "corrected device file is written", reason="not converged")
    if not cal.gain and not force:
        raise CalibrationRefusedError(f"{cal.verdict}: the corrected device file is not "
                                      "written (--force writes it anyway)", reason="no gain")
    record = _provenance(cal, str(campaign), sha256_of(campaign), calibration_date(date),
                         cal.mechanism.source)
    return cal.calibrated.with_provenance(record)


def _comments(cal: Calibration) -> dict[str, str]:
    """``{dotted key: comment}``: each changed key's old value, new value and sigma."""
    keys: dict[str, str] = KINDS[cal.mechanism.kind].PARAMETER_KEYS
    notes: dict[str, list[str]] = {}
    for name, est in cal.parameters.items():
        if est.held:
            continue
        key = keys[name]
        sigma = "" if est.std_error is None else f" +/- {_shown(est.std_error, est.unit, 3)}"
        notes.setdefault(key, []).append(
            f"{name} was {_shown(est.nominal, est.unit)}, now "
            f"{_shown(est.estimate, est.unit)}{sigma}")
    return {k: "; ".join(v) for k, v in notes.items()}


class Export:
    """A corrected device file, as text, and its diff against the input.

    Attributes
    ----------
    device : PlanarMechanism
        The calibrated device with its provenance.
    text : str
        The device file.
    diff : str
        Unified diff, input -> corrected (both as kinverify writes them).
    """

    def __init__(self, cal: Calibration, *, campaign: str | Path, date: str | None = None,
                 force: bool = False, out: str = "corrected") -> None:
        self.device = corrected_device(cal, campaign=campaign, date=date, force=force)
        header = (f"kinverify device file, calibrated by kinverify {__version__} on "
                  f"{self.device.provenance['date']} from {campaign}\n"
                  f"(the [calibration] table at the end says how; comments give each "
                  "estimate's standard uncertainty)")
        self.text = _text(self.device, header, _comments(cal))
        before = device_file_text(cal.mechanism)
        self.diff = "".join(difflib.unified_diff(
            before.splitlines(keepends=True), self.text.splitlines(keepends=True),
            fromfile=cal.mechanism.source, tofile=out))

    def write(self, path: str | Path) -> Path:
        """Write the file, atomically.

        Raises
        ------
        WriteError
            ``path`` cannot be written.
        """
        return atomic_write_text(path, self.text)


def _text(device: PlanarMechanism, header: str, comments: dict[str, str]) -> str:
    module = KINDS[device.kind]
    doc, notes = module.to_document(device)
    return _toml.dumps(doc, notes | comments, header=header)


def export_calibration(cal: Calibration, out: str | Path, *, campaign: str | Path,
                       date: str | None = None, force: bool = False) -> Export:
    """Write the corrected device file to ``out``, atomically; return it and its diff.

    Raises
    ------
    CalibrationRefusedError
        See :func:`corrected_device`.
    WriteError
        ``out`` cannot be written.
    """
    export = Export(cal, campaign=campaign, date=date, force=force, out=str(out))
    export.write(out)
    return export
