"""The corrected device file: the calibrated values in the input's schema, with their
uncertainty beside them and where they come from.

Every section of the input is kept (the writer of its kind writes them all); each estimated
parameter's key gets a comment ``was <nominal>; <estimate> +/- <sigma> <unit>``; a
``[calibration]`` table records the provenance: the campaign file and its SHA-256, the date,
the observations used, what was estimated and held, the held-out errors before and after, the
instrument's uncertainty, the loss and kinverify's version. The date is ``date`` when given,
else the day of ``SOURCE_DATE_EPOCH`` (UTC) when that is set (reproducible builds), else
today (UTC).

**Digits.** Each estimated value is written to the decimal digit ``10^(e - 4)``, with ``e`` the
decimal exponent of its standard uncertainty ``u`` (``floor(log10 u)``, read from ``u`` to 6
significant digits): at most ``u / 10^4``, so that rounding moves it by at most ``u / 20000``
(e.g. ``L2 = 100.348716`` for u = 0.041 mm, ``e2_offset = -59.418`` for u = 9.7 counts). Where
the estimates are so correlated that this would move them jointly by more than
:data:`REPRODUCTION_FRACTION` (1e-3) of their uncertainty, ``sqrt(d^T C^-1 d)`` for the
rounding ``d`` and their covariance ``C``, every value gets one digit more, until it does not.
That joint shift bounds how far any point of the device moves, in its own standard
uncertainties in the direction it moves (its covariance ``J C J^T``): the corrected device
reproduces the calibrated model's points everywhere to within 1e-3 of their uncertainty
(measured on the shipped examples: 1.0e-5 for the joint cutter, 1.0e-4 for the five-bar, both
at 4 digits). The text depends on the estimates only through those digits, so the same
campaign gives the same file on every machine (unless an estimate lies within its last bits of
a rounding boundary, a chance of about 1e-11 per value). A value without a finite uncertainty
keeps 12 significant digits. The measuring frame is rounded by the
same rule, by its own standard uncertainties; held parameters keep their values as the input
had them. The joint cutter's servo ``lead`` follows a new ``kappa`` (its counts per revolution
are hardware and stay whole: :meth:`~kinverify.joint_cutter.mechanism.JointCutter.with_parameters`).

**The measuring frame** the calibration estimated (campaign frame -> instrument) is written as
the named frame ``calibrated`` in ``[calibration.frame]`` (:mod:`kinverify.measuring_frame`),
with the campaign frame it maps; ``verify`` and ``analyze`` show the errors in it beside the
errors as measured.

A calibration without a held-out gain (:attr:`Calibration.gain`: the systematic error it
removes, in quadrature, more than the instrument's uncertainty of a point, significantly over
the points, with no estimate on a bound) is refused
(:class:`~kinverify.errors.CalibrationRefusedError`) unless ``force``; one that did not
converge always is. The diff is between the input and the corrected file, both as kinverify
writes them (so that it shows the values changed and the provenance added, not the input's
comments and layout).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import difflib
import hashlib
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._io import atomic_write_bytes, atomic_write_text, read_input
from .._version import __version__
from ..calibration_record import CalibrationRecord
from ..device import Device
from ..device_file import device_file_text, kind_of
from ..errors import CalibrationRefusedError, InvalidInputError
from ..measuring_frame import FRAME_TABLE, MeasuringFrame
from ..mechanism import display_unit
from .problem import FRAME_DOF

if TYPE_CHECKING:
    from .fit import Calibration

__all__ = ["DIGITS_BELOW_UNCERTAINTY", "REPRODUCTION_FRACTION", "Export", "calibration_date",
           "corrected_device", "export_calibration", "measuring_frame", "rounded",
           "rounded_parameters", "sha256_of"]

#: A calibrated value is written to the digit this many decades below its standard
#: uncertainty's leading digit.
DIGITS_BELOW_UNCERTAINTY = 4
#: A value without a finite uncertainty keeps this many significant digits.
FALLBACK_DIGITS = 12
#: The corrected device's points at the campaign's postures lie within this fraction of the
#: point's standard uncertainty (its smallest direction) of the calibrated model's.
REPRODUCTION_FRACTION = 1e-3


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
            raise InvalidInputError(f"`date` must be YYYY-MM-DD, got {date!r}",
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


def rounded(value: float, u: float | None, digits: int = DIGITS_BELOW_UNCERTAINTY) -> float:
    """``value`` rounded to the digit ``digits`` decades below the leading digit of its
    standard uncertainty ``u`` (same unit); 12 significant digits when ``u`` is None, 0 or not
    finite."""
    value = float(value)
    if u is None or not (math.isfinite(u) and u > 0):
        return float(f"{value:.{FALLBACK_DIGITS}g}")
    exponent = int(f"{u:e}".split("e")[1])
    return round(value, digits - exponent) + 0.0  # no -0.0


def rounded_parameters(cal: Calibration) -> np.ndarray:
    """The calibrated parameter vector (library units), each estimate rounded by its standard
    uncertainty in its unit at the user's edge (degrees for angles: what the file shows); the
    held parameters at the values they were held at (the input's, or a stage's start:
    :mod:`kinverify.calibration.models`).

    Where the estimates are so correlated that the rounding would move them by more than
    :data:`REPRODUCTION_FRACTION` of their joint uncertainty (``sqrt(d^T C^-1 d)``, which
    bounds every point's move in its own standard uncertainties), a digit more, until not.
    """
    names = cal.mechanism.parameters.names
    free = [names.index(n) for n in cal.estimated]
    exact = np.array([cal.parameters[n].estimate for n in cal.estimated])
    for extra in range(9):
        values = cal.mechanism.parameters.to_vector().copy()
        for i, p in enumerate(cal.mechanism.parameters):
            est = cal.parameters[p.name]
            if est.held:
                values[i] = est.estimate
                continue
            factor = display_unit(est.unit)[1]
            u = None if est.std_error is None else est.std_error * factor
            values[i] = rounded(est.estimate * factor, u, DIGITS_BELOW_UNCERTAINTY + extra) / factor
        if _shift(values[free] - exact, np.asarray(cal.covariance)) <= REPRODUCTION_FRACTION:
            break
    return values


def _shift(d: np.ndarray, cov: np.ndarray) -> float:
    """``sqrt(d^T C^-1 d)`` (0 when C cannot say: not finite or singular)."""
    if d.size == 0 or cov.shape != (d.size, d.size) or not np.all(np.isfinite(cov)):
        return 0.0
    try:
        return float(math.sqrt(max(float(d @ np.linalg.solve(cov, d)), 0.0)))
    except np.linalg.LinAlgError:
        return 0.0


def measuring_frame(cal: Calibration, campaign_frame: str) -> MeasuringFrame:
    """The measuring frame a calibration estimated, rounded by its standard uncertainties (see
    the module), as the named frame ``calibrated`` of ``campaign_frame``."""
    se = cal.frame.get("std_errors", {})

    def triple(values: list[float], keys: tuple[str, ...]
               ) -> tuple[tuple[float, float, float], tuple[float, float, float] | None]:
        u = [se.get(k) for k in keys]
        out = tuple(rounded(v, s) for v, s in zip(values, u, strict=True))
        std = (None if any(s is None for s in u) else
               tuple(float(f"{s:.2g}") for s in u if s is not None))
        return out, std  # type: ignore[return-value]

    rotation, rotation_std = triple(cal.frame["rotation_deg"], FRAME_DOF[:3])
    translation, translation_std = triple(cal.frame["translation"], FRAME_DOF[3:])
    return MeasuringFrame("calibrated", campaign_frame, rotation, translation, rotation_std,
                          translation_std)


def _shown(value: float, unit: str, digits: int = 6) -> str:
    name, factor = display_unit(unit)
    return f"{value * factor:.{digits}g} {name}".rstrip()


def _provenance(cal: Calibration, campaign: str, digest: str, date: str,
                device_source: str, frame: MeasuringFrame) -> dict[str, Any]:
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
        "instrument_sigma_mm": cal.instrument_sigma, "loss": cal.loss}
    if cal.prior:   # a regularised calibration: its estimates are maximum a posteriori ones
        record["prior"] = list(cal.prior)
        record["prior_std"] = [float(f"{w * display_unit(cal.parameters[n].unit)[1]:.6g}")
                               for n, w in cal.prior.items()]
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
        # the standard uncertainty each hold was counted with (units at the user's edge): a
        # statistical hold's adds the part of its change the noise does not explain
        held_u = []
        for n in cal.held_correlated:
            p = cal.mechanism.parameters[n]
            u = cal.held_uncertainty.get(n, p.standard_uncertainty or 0.0)
            held_u.append(float(f"{u * display_unit(p.unit)[1]:.6g}"))
        record["held_uncertainty"] = held_u
    record["gain"] = cal.gain
    # a device file holds finite numbers: a value that is not one is left out
    record = {k: (float(f"{x:.6g}") if isinstance(x, float) else x) for k, x in record.items()
              if not (isinstance(x, float) and not math.isfinite(x))}
    # the measuring frame found with them, the instrument's and not the device's: a named
    # frame that verify and analyze apply to a campaign in the same campaign frame
    record[FRAME_TABLE] = frame.as_table()
    return record


def _held_correlation(cal: Calibration) -> np.ndarray | None:
    """The estimates' correlation with the held parameters that reach them, (k, h), from
    :attr:`Calibration.held_covariance` over the estimates' whole standard errors and the held
    parameters' standard uncertainties (None when there is none, or not a finite one)."""
    cross = np.asarray(cal.held_covariance, dtype=np.float64)
    if not cal.held_correlated or cross.shape != (len(cal.estimated), len(cal.held_correlated)):
        return None
    se = np.array([cal.parameters[n].std_error or np.nan for n in cal.estimated])
    u = np.array([cal.held_uncertainty.get(n, cal.mechanism.parameters[n].standard_uncertainty
                                           or np.nan) for n in cal.held_correlated])
    with np.errstate(all="ignore"):
        r = cross / np.outer(se, u)
    return np.clip(r, -1.0, 1.0) if np.isfinite(r).all() else None


def _source_device(cal: Calibration, device: Device | None) -> Device:
    """The device the calibration started from: ``device``, else its mechanism alone."""
    if device is None:
        return Device(cal.mechanism)
    if not isinstance(device, Device):
        raise InvalidInputError(f"device must be the Device calibrated (kinverify.load_device), "
                                f"got {type(device).__name__}", name="device")
    mech = device.mechanism
    if mech.kind != cal.mechanism.kind or mech.parameters.names != cal.mechanism.parameters.names:
        raise InvalidInputError(f"device is a {mech.kind_label} with parameters "
                                f"{', '.join(mech.parameters.names)}: not the device calibrated "
                                f"(a {cal.mechanism.kind_label})", name="device")
    return device


def corrected_device(cal: Calibration, *, campaign: str | Path, date: str | None = None,
                     force: bool = False, campaign_frame: str | None = None,
                     device: Device | None = None, out: str | Path | None = None,
                     notes: Mapping[str, str] | None = None) -> Device:
    """The calibrated device with its calibration record (nothing written); see
    :func:`_corrected` for the parameters (the files beside it: :class:`Export`)."""
    return _corrected(cal, campaign=campaign, date=date, force=force,
                      campaign_frame=campaign_frame, device=device, out=out, notes=notes)[0]


def _corrected(cal: Calibration, *, campaign: str | Path, date: str | None = None,
               force: bool = False, campaign_frame: str | None = None,
               device: Device | None = None, out: str | Path | None = None,
               notes: Mapping[str, str] | None = None) -> tuple[Device, dict[Path, str]]:
    """The calibrated device with its calibration record (nothing written): its estimates
    rounded by their uncertainty (see the module), the measuring frame as its ``calibrated``
    frame, the source device's ``[acceptance]`` and ``[uncertainty]`` tables kept.

    Parameters
    ----------
    cal : Calibration
    campaign : path
        The campaign file calibrated on (its SHA-256 is recorded).
    campaign_frame : str, optional
        The frame of the campaign's points (default: read from ``campaign``).
    date : str, optional
        ``YYYY-MM-DD`` (see :func:`calibration_date`).
    force : bool
        Accept a calibration without a held-out gain.
    device : Device, optional
        The device calibrated (:func:`kinverify.load_device`), whose tables the corrected one
        keeps; default: the calibration's mechanism alone.
    out : path, optional
        Where the device file will be written: the files its mechanism names beside it go
        there (a robot's corrected URDF: :func:`files_beside`).
    notes : mapping, optional
        More provenance for a corrected URDF's comment (e.g. held-out sessions' errors).

    Raises
    ------
    CalibrationRefusedError
        Not converged; or no held-out gain without ``force``.
    InvalidInputError
        A ``device`` that is not the one calibrated.
    """
    source = _source_device(cal, device)
    if cal.status != "converged":
        raise CalibrationRefusedError(f"the calibration did not converge ({cal.message}): no "
                                      "corrected device file is written", reason="not converged")
    if not cal.gain and not force:
        raise CalibrationRefusedError(f"{cal.verdict}: the corrected device file is not "
                                      "written (`force` writes it anyway)", reason="no gain")
    if campaign_frame is None:
        from ..campaign.files import load_measurements

        campaign_frame = load_measurements(campaign, mechanism=cal.mechanism).frame
    frame = measuring_frame(cal, campaign_frame)
    table = _provenance(cal, str(campaign), sha256_of(campaign), calibration_date(date),
                        cal.mechanism.source, frame)
    if notes:   # the model and the other sessions' evidence, in the record as in the URDF
        table["evidence"] = [f"{k}: {v}" for k, v in notes.items()]
    mech = cal.mechanism.with_parameters(rounded_parameters(cal))
    files: dict[Path, str] = {}
    beside = getattr(getattr(mech, "wrapped", mech), "corrected_beside", None)
    if callable(beside):   # corrections the device file names in files beside it (a URDF)
        se = np.array([np.nan if e.std_error is None else e.std_error
                       for e in cal.parameters.values()])
        mech, files = beside(Path(out or "corrected.toml"), std_errors=se,
                             provenance=_provenance_lines(table, notes))
    record = CalibrationRecord.from_table(table, "<memory>", mech.parameters, mech.frames)
    return Device(mech, source.acceptance, source.uncertainty, record), files


def _provenance_lines(table: Mapping[str, Any], notes: Mapping[str, str] | None
                      ) -> dict[str, str]:
    """The calibration record's provenance as lines of text, for a file written beside the
    device file (a robot's corrected URDF keeps them in a comment)."""
    lines = {"calibrated by": str(table["calibrated_by"]), "date": str(table["date"]),
             "campaign": f"{Path(str(table['campaign'])).name} (sha256 "
                         f"{table['campaign_sha256']})",
             "device before": str(table["previous"])}
    if "holdout_rms_after_mm" in table:
        lines["held-out rms"] = (f"{table['holdout_rms_before_mm']:.4g} mm before, "
                                 f"{table['holdout_rms_after_mm']:.4g} mm after "
                                 f"({table['holdout']})")
    return lines | dict(notes or {})


def files_beside(mech: Any, out: str | Path) -> tuple[Path, ...]:
    """The files a corrected device file at ``out`` writes beside it: those the mechanism
    names (``files_beside``, a robot's corrected URDF), none for most."""
    named = getattr(getattr(mech, "wrapped", mech), "files_beside", None)
    return tuple(named(out)) if callable(named) else ()


def _comments(cal: Calibration) -> dict[str, str]:
    """``{dotted key: comment}``: each changed key's old value, new value and sigma."""
    keys = kind_of(cal.mechanism.kind).parameter_keys
    notes: dict[str, list[str]] = {}
    for name, est in cal.parameters.items():
        if est.held or name not in keys:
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
    device : Device
        The calibrated device with its calibration record (its text the file's).
    text : str
        The device file.
    diff : str
        Unified diff, input -> corrected (both as kinverify writes them).
    """

    def __init__(self, cal: Calibration, *, campaign: str | Path, date: str | None = None,
                 force: bool = False, out: str = "corrected",
                 campaign_frame: str | None = None, device: Device | None = None,
                 notes: Mapping[str, str] | None = None) -> None:
        source = _source_device(cal, device)
        corrected, files = _corrected(cal, campaign=campaign, date=date, force=force,
                                      campaign_frame=campaign_frame, device=source, out=out,
                                      notes=notes)
        assert corrected.calibration is not None
        header = (f"kinverify device file, calibrated by kinverify {__version__} on "
                  f"{corrected.calibration.date} from {campaign}\n"
                  f"(the [calibration] table at the end says how; comments give each "
                  "estimate's standard uncertainty)")
        self.text = device_file_text(corrected, header=header, comments=_comments(cal))
        self.device = dataclasses.replace(corrected, text=self.text)
        #: Files the device file names, written beside it first (a robot's corrected URDF).
        self.files = files
        before = device_file_text(source)
        self.diff = "".join(difflib.unified_diff(
            before.splitlines(keepends=True), self.text.splitlines(keepends=True),
            fromfile=cal.mechanism.source, tofile=out))

    def write(self, path: str | Path) -> Path:
        """Write the file, atomically, after the files it names (:attr:`files`, each atomically:
        a device file is never left naming a file that is not there); when a later one cannot
        be written, the ones written before are taken back (removed, or their old bytes put
        back): all of them, or none.

        Raises
        ------
        WriteError
            ``path`` or a file beside it cannot be written.
        """
        written: list[tuple[Path, bytes | None]] = []
        try:
            for companion, text in self.files.items():
                before = companion.read_bytes() if companion.is_file() else None
                atomic_write_text(companion, text)
                written.append((companion, before))
            return atomic_write_text(path, self.text)
        except BaseException:
            for companion, before in reversed(written):
                with contextlib.suppress(OSError):
                    if before is None:
                        companion.unlink()
                    else:
                        atomic_write_bytes(companion, before)
            raise


def export_calibration(cal: Calibration, out: str | Path, *, campaign: str | Path,
                       date: str | None = None, force: bool = False,
                       campaign_frame: str | None = None,
                       device: Device | None = None) -> Export:
    """Write the corrected device file to ``out``, atomically; return it and its diff
    (``campaign_frame``: the frame of the campaign's points, default read from ``campaign``;
    ``device``: the device calibrated, whose tables the file keeps).

    Raises
    ------
    CalibrationRefusedError
        See :func:`corrected_device`.
    WriteError
        ``out`` cannot be written.
    """
    export = Export(cal, campaign=campaign, date=date, force=force, out=str(out),
                    campaign_frame=campaign_frame, device=device)
    export.write(out)
    return export
