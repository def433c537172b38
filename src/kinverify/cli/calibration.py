"""The calibration command: kinverify calibrate."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import click
from rich.table import Table

from ..examples import COORDINATES_FILE, GAUGE_FILE, example_path
from ..formatting import with_uncertainty
from ._common import (
    INSTRUMENT_SIGMA,
    InputFile,
    OutputFile,
    console,
    device_note,
    device_option,
    emit_json,
    format_option,
    json_option,
    names_option,
    progress_bar,
    read_campaign,
    result_failure,
    split_names,
    styled,
)

if TYPE_CHECKING:   # the calibration (scipy.optimize) is imported when the command runs
    from ..calibration.solver import Loss

__all__ = ["calibrate"]

#: --model's choices (kinverify.calibration.models.CHOICES, named here so that the command
#: line's start imports none of the calibration).
MODEL_CHOICES = ("registration", "offsets", "full", "significant", "regularised", "auto")


@click.command()
@click.argument("data", required=False, default=None,
                type=InputFile())
@device_option
@click.option("--gauge", "gauge_file", type=InputFile(),
              default=None, help="Gauge-study CSV: the instrument's uncertainty (default: the "
                                 "embedded one when DATA is not given).")
@click.option("--instrument-sigma", type=INSTRUMENT_SIGMA, default=None,
              metavar="MM",
              help="The instrument's standard uncertainty per coordinate, mm (overrides "
                   "--gauge; without either it is estimated from the campaign).")
@names_option("--fix", "Parameters to hold at their nominal values, comma-separated.")
@names_option("--free", "Parameters to estimate even where the device file holds them or the "
                        "campaign determines them poorly, comma-separated.")
@click.option("--model", type=click.Choice(MODEL_CHOICES), default=None,
              help="What to estimate beside the measuring frame: registration (a robot's "
                   "markers), offsets (and every identifiable joint offset), full (every "
                   "identifiable parameter), significant (those the data determine), "
                   "regularised (the full model under a Gaussian prior at the offsets "
                   "model's estimate, its width chosen as auto chooses), or auto (the one of "
                   "smallest error on --validate, else on the k-fold). Default: every "
                   "parameter the data determine, in one stage.")
@click.option("--validate", "validate_file", type=InputFile(), default=None,
              help="Another session of the same device: predicted with the training estimate, "
                   "and the one a model choice (--model auto) may look at (the training "
                   "session itself is refused: it is not another).")
@click.option("--holdout", "holdout_files", type=InputFile(), multiple=True,
              help="A session only predicted and reported: never fitted, never looked at by "
                   "a choice (repeatable). The training or the --validate session (the same "
                   "file, or the same observations) is refused: it would not be held out.")
@click.option("--loss", type=click.Choice(["soft_l1", "huber", "linear"]), default="soft_l1",
              show_default=True, help="Robust loss (f_scale: the instrument's uncertainty), or "
                                      "linear least squares.")
@click.option("--folds", type=click.IntRange(min=0), default=5, show_default=True,
              callback=lambda _c, _p, v: _folds(v),
              help="k of the k-fold validation (0: leave-one-point-out only).")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=0, show_default=True,
              help="Seed of the k-fold split.")
@click.option("--out", type=OutputFile(), default=None,
              help="Write the corrected device file here (without a held-out gain it is not "
                   "written, exit 1; an existing file is refused unless --force).")
@click.option("--force", is_flag=True, help="Write --out without a held-out gain, or over an "
                                            "existing file.")
@click.option("--date", default=None, metavar="YYYY-MM-DD",
              help="The calibration's date in the corrected file (default: SOURCE_DATE_EPOCH's "
                   "day when set, else today, UTC).")
@format_option
@json_option
def calibrate(data: Path | None, device_file: Path | None, gauge_file: Path | None,
              instrument_sigma: float | None, fix: tuple[str, ...], free: tuple[str, ...],
              model: str | None, validate_file: Path | None, holdout_files: tuple[Path, ...],
              loss: str, folds: int, seed: int, out: Path | None, force: bool,
              date: str | None, data_format: str | None, as_json: bool) -> None:
    """Calibrate a device's kinematic parameters and the measuring frame from a campaign.

    Says what the campaign can and cannot identify (and holds the rest at nominal, with the
    reason), fits the rest with a robust loss, validates on held-out points and, with --out,
    writes the corrected device file with its provenance. With no DATA: the embedded paper
    campaign (5 points: little can be identified, and the result says so).

    DATA is a measurement CSV (docs/measurements.md), e.g. a plan of kinverify design
    --optimal N with its measured_x, measured_y, measured_z filled in, in mm, in any frame of
    the instrument's (the calibration fits it); a posture that could not be measured is deleted
    from the file; replicates are welcome.

    Example: kinverify calibrate examples/five_bar_calibration.csv --device
    examples/five_bar.toml --instrument-sigma 0.02 --out five_bar_calibrated.toml
    """
    import numpy as np

    from ..calibration.export import Export, calibration_date
    from ..calibration.models import calibrate_sessions
    from ..campaign.files import load_gauge_study, load_measurements
    from ..device import load_device
    from ..errors import CalibrationRefusedError

    if out is not None and out.exists() and not force:
        raise click.ClickException(f"{out} exists: choose another --out, or pass --force to "
                                   "overwrite it")
    if date is not None:
        calibration_date(date)  # a bad date is refused before the work, not after it
    dev = load_device(device_file)
    mech = dev.mechanism
    if out is not None:
        _refuse_companion(mech, out, force)
    data_path = data or example_path(COORDINATES_FILE)
    gauge_path = gauge_file or (example_path(GAUGE_FILE) if data is None else None)
    m = (read_campaign(data_path, data_format, mech) if data is not None
         else load_measurements(data_path, mechanism=mech))
    gauge = load_gauge_study(gauge_path) if gauge_path else None
    # --format reads every session of the calibration alike
    validate = ((str(validate_file), read_campaign(validate_file, data_format, mech))
                if validate_file is not None else None)
    holdouts = [(str(f), read_campaign(f, data_format, mech)) for f in holdout_files]
    _refuse_repeated_sessions([("training", str(data_path), m)]
                              + ([("--validate", *validate)] if validate else [])
                              + [("--holdout", f, h) for f, h in holdouts])
    with progress_bar("calibrate: the fit and its validation folds", "fits") as bar:
        done = calibrate_sessions(mech, m, model=model, validate=validate, holdouts=holdouts,
                                  gauge=gauge, instrument_sigma=instrument_sigma,
                                  loss=cast("Loss", loss), fix=split_names(fix),
                                  free=split_names(free), folds=folds,
                                  rng=np.random.default_rng(seed), progress=bar)
    cal = done.calibration
    export = None
    refused = None
    proven = None if cal.gain else done.validated_gain
    if out is not None:
        try:
            export = Export(cal, campaign=data_path, date=date, force=force or bool(proven),
                            out=str(out), campaign_frame=m.frame, device=dev,
                            notes=done.notes() | ({"gain": proven} if proven else {}))
        except CalibrationRefusedError as e:
            refused = e
    doc = done.as_dict() | {"data": str(data_path), "device": device_note(mech, device_file),
                            "out": str(out) if export else None,
                            "files": [str(f) for f in export.files] if export else [],
                            "diff": export.diff if export else None}
    if as_json:
        emit_json(doc)
    else:
        _print(cal, doc, data_path, device_note(mech, device_file), m.notes)
        _print_sessions(done)
        if proven:
            console.print(f"  {proven}" + (": the corrected device is written on that evidence"
                                           if out is not None else ""),
                          markup=False, highlight=False)
    if refused is not None:
        # a result, not a bad input: one line (the verdict is above, or in the JSON), exit 1
        why = ("the calibration did not converge" if refused.reason == "not converged" else
               "no held-out gain (the verdict says why); --force writes it anyway")
        raise result_failure(f"{out} not written: {why}")
    if export is not None and out is not None:
        export.write(out)
        if not as_json:
            beside = "".join(f" and {out.parent / f.name}" for f in export.files)
            console.print(f"  wrote {out}{beside}; the change against the input (both as "
                          "kinverify writes them):")
            console.print(export.diff, markup=False, highlight=False)


def _refuse_companion(mech: Any, out: Path, force: bool) -> None:
    """Before the work: a robot's corrected URDF goes beside --out (its name with .urdf), which
    must not be --out itself, nor a file there without --force."""
    from ..calibration.export import files_beside

    for beside in files_beside(mech, out):
        if beside.resolve() == out.resolve():
            raise click.ClickException(f"--out {out}: a robot's corrected URDF is written "
                                       f"beside the device file, as {beside.name}: the same "
                                       "file; name the device file .toml")
        if beside.exists() and not force:
            raise click.ClickException(f"{beside} exists (it may hold someone's work; the "
                                       "corrected URDF is written there, beside --out): choose "
                                       "another --out, or pass --force to overwrite it")


def _refuse_repeated_sessions(sessions: list[tuple[str, str, Any]]) -> None:
    """A session given in two roles (or twice): the same file, or the same observations (a
    copy). A held-out or validation session that is the training one is not held out."""
    import os

    import numpy as np

    for k, (role, name, m) in enumerate(sessions):
        for other_role, other_name, o in sessions[:k]:
            same_file = os.path.exists(name) and os.path.exists(other_name) and \
                os.path.samefile(name, other_name)
            same = same_file or (
                m.measured.shape == o.measured.shape and np.array_equal(m.measured, o.measured)
                and (m.inputs is None) == (o.inputs is None)
                and (m.inputs is None or np.array_equal(m.inputs, o.inputs)))
            if same and role == other_role:
                raise click.ClickException(f"{role} {name} is given twice (also as "
                                           f"{other_name}): one session, once")
            if same:
                what = "is" if same_file else "holds the same observations as"
                raise click.ClickException(f"{role} {name} {what} the {other_role.lstrip('-')} "
                                           f"session {other_name}: a session held out (or "
                                           "validating) is another session of the device")


def _signed(value: float, u: float | None) -> str:
    """``+0.3014 ± 0.0019``: a signed result with its uncertainty, rounded by GUM 7.2.6."""
    v, shown = with_uncertainty(value, u, 4)
    v = v if v.startswith("-") else "+" + v
    return v if shown is None else f"{v} ± {shown}"


def _shown(value: float | None, unit: str, digits: int = 6) -> str:
    from ..mechanism import display_unit

    if value is None:
        return ""
    _, factor = display_unit(unit)
    return f"{value * factor:.{digits}g}"


def _print(cal: Any, doc: dict[str, Any], data_path: Path, device: str,
           notes: tuple[str, ...]) -> None:
    from ..mechanism import display_unit

    console.print(styled(("kinverify calibrate", "bold"), f": {cal.observations} observations "
                         f"of {cal.points} points ({data_path.name}); {device}"))
    for note in notes:
        console.print(f"  note: {note}")
    console.print(f"  inputs: {cal.inputs_from}")
    console.print(f"  instrument: {cal.instrument_sigma:.4g} mm per coordinate, "
                  f"{cal.sigma_from}")
    console.print(f"  identifiable: {cal.identified}")
    t = Table(title="Parameters", title_justify="left",
              caption="+/-: the estimate's standard uncertainty, from the noise and the held "
                      "parameters' tolerances; noise's: from the noise alone (what decides a "
                      "hold)", caption_justify="left")
    for col, just in (("parameter", "left"), ("unit", "left"), ("nominal", "right"),
                      ("estimate", "right"), ("change", "right"), ("+/-", "right"),
                      ("noise's", "right"), ("change/sigma", "right"), ("note", "left")):
        t.add_column(col, justify=just)  # type: ignore[arg-type]
    outside = [n for n, p in cal.parameters.items() if p.held and p.reason
               and p.reason.startswith("not in the ") and p.reason.endswith(" model")]
    for name, p in cal.parameters.items():
        if name in outside:   # a model's own choice: said once below, not row by row
            continue
        unit, factor = display_unit(p.unit)
        ratio = p.change_over_sigma
        note = ", ".join(n for n, flag in (("at a bound", p.at_bound),
                                            ("beyond its tolerance", p.beyond_tolerance)) if flag)
        if p.held:
            cells = ["held", "", "", ""]
        else:
            # GUM 7.2.6: the uncertainty to two significant digits (rounded up), the estimate
            # and its change to the same decimal; the noise's part to two digits
            se = p.std_error * factor if p.std_error is not None else None
            estimate, u = with_uncertainty(p.estimate * factor, se, 6)
            change, _ = with_uncertainty(p.change * factor, se, 6)
            noise = (with_uncertainty(0.0, p.std_error_noise * factor)[1]
                     if p.std_error_noise is not None else None)
            cells = [estimate, change, u or "", noise or ""]
        t.add_row(name, unit, _shown(p.nominal, p.unit), *cells,
                  "" if ratio is None else f"{ratio:+.2f}", note)
    console.print(t)
    held = cal.identifiability.held
    if held:
        console.print("  held:")
        by_reason: dict[str, list[str]] = {}
        for name, reason in held.items():
            by_reason.setdefault(reason, []).append(name)
        for reason, names in by_reason.items():   # many for one reason: said once
            if len(names) > 3:
                console.print(f"    {len(names)} parameters: {reason} ({', '.join(names[:3])}, "
                              "...; all in --json)", markup=False, highlight=False)
            else:
                for name in names:
                    console.print(f"    {name}: {reason}", markup=False, highlight=False)
    f = cal.frame
    se = f["std_errors"]
    rot = ", ".join(f"{d} {_signed(v, se[d])}" for d, v in zip(("rx", "ry", "rz"),
                                                             f["rotation_deg"], strict=True))
    tra = ", ".join(f"{d} {_signed(v, se[d])}" for d, v in zip(("tx", "ty", "tz"),
                                                             f["translation"], strict=True))
    console.print(f"  measuring frame: rotation (deg) {rot}; translation (mm) {tra}")
    corr = sorted(cal.identifiability.correlated, key=lambda c: -abs(c[2]))
    mech_corr = [c for c in corr if c[0] in cal.estimated and c[1] in cal.estimated]
    if mech_corr:
        shown = ", ".join(f"{a}-{b} {r:+.3f}" for a, b, r in mech_corr[:5])
        more = f" (+{len(mech_corr) - 5} more in --json)" if len(mech_corr) > 5 else ""
        console.print(f"  correlated estimates (|r| > 0.9): {shown}{more}")
    o = cal.identifiability.observability
    console.print(f"  base set (frame + {len(cal.identifiability.base) - 6} combinations): "
                  f"condition number {cal.identifiability.condition_number:.4g}; observability "
                  f"O1 {o['O1']:.3g}, O2 {o['O2']:.3g}, O3 {o['O3']:.3g}, O4 {o['O4']:.3g}, "
                  f"O5 {o['O5']:.3g}")
    if cal.prior:
        console.print(f"  prior: {_prior_line(cal)}", markup=False, highlight=False)
    r = doc["residuals"]
    pair = bool(cal.estimated)   # nothing estimated: one model, no before/after pair
    if pair:
        before = ("nominal parameters" if cal.baseline == "the nominal device"
                  else cal.baseline)
        console.print(f"  in-sample error: rms {r['before']['rms']:.4f} -> "
                      f"{r['after']['rms']:.4f} mm, max {r['before']['max']:.4f} -> "
                      f"{r['after']['max']:.4f} mm ({before} with a best-fit frame "
                      "-> calibrated)")
    else:
        console.print(f"  in-sample error: rms {r['before']['rms']:.4f} mm, max "
                      f"{r['before']['max']:.4f} mm (nominal parameters with a best-fit frame; "
                      "nothing estimated)")
    v = cal.validation
    for h in ([v.holdout] + ([v.kfold] if v.kfold is not None and v.kfold is not v.holdout
                              else [])) if v is not None and v.holdout is not None else []:
        kept = f", {len(h.flagged)} flagged observation(s) apart" if h.flagged else ""
        if pair:
            console.print(f"  held-out error ({h.method}, {h.folds} folds{kept}): rms "
                          f"{h.nominal_rms:.4f} -> {h.calibrated_rms:.4f} mm, max "
                          f"{h.nominal_max:.4f} -> {h.calibrated_max:.4f} mm")
        else:
            console.print(f"  held-out error ({h.method}, {h.folds} folds{kept}): rms "
                          f"{h.nominal_rms:.4f} mm, max {h.nominal_max:.4f} mm")
        if h.flagged and h.flagged_nominal_rms is not None:
            console.print(f"  held-out error of the flagged observations: rms "
                          f"{h.flagged_nominal_rms:.4f} -> {h.flagged_calibrated_rms:.4f} mm")
    if v is not None and v.note:
        console.print(f"  validation: {v.note}")
    console.print(f"  fit: {cal.model_fit}; {cal.status} ({cal.loss} loss)")
    if cal.outliers:
        ids = ", ".join(f"{cal.point_ids[i]} (observation {i + 1})" for i in cal.outliers)
        console.print(f"  outliers (kept, down-weighted by the robust loss): {ids}")
    console.print(f"  verdict: {cal.verdict}")


def _prior_line(cal: Any) -> str:
    """A regularised calibration's prior in a line: its widths by unit, at the user's edge."""
    from ..mechanism import display_unit

    widths: dict[str, set[float]] = {}
    for name, width in cal.prior.items():
        unit, factor = display_unit(cal.parameters[name].unit)
        widths.setdefault(unit, set()).add(width * factor)
    shown = "; ".join(f"{', '.join(f'{w:.3g}' for w in sorted(ws))} {u}"
                      for u, ws in widths.items())
    return (f"a Gaussian prior at the device's values (the table's nominal) holds "
            f"{len(cal.prior)} estimates near them (maximum a posteriori), standard deviations "
            f"{shown} (each in --json: prior, in the parameters' units)")


def _print_sessions(done: Any) -> None:
    """The model choice and every other session's error, by posture group."""
    if done.choice is not None:
        console.print(f"  model: {done.choice.why}", markup=False, highlight=False)
    if not done.sessions:
        return
    t = Table(title="Other sessions, predicted with the training estimate (rms 3-D error, mm; "
                    "nominal: the registration alone)", title_justify="left")
    for col, just in (("session", "left"), ("role", "left"), ("postures", "left"),
                      ("n", "right"), ("nominal", "right"), ("calibrated", "right"),
                      ("se", "right")):
        t.add_column(col, justify=just)  # type: ignore[arg-type]

    def se(v: float | None) -> str:
        return "" if v is None else f"{v:.2f}"

    for s in done.sessions:
        d = s.as_dict()
        t.add_row(Path(s.file).name, s.role, "all", str(s.n), f"{s.nominal_rms:.3f}",
                  f"{s.calibrated_rms:.3f}", se(s.calibrated_rms_se))
        for g, v in d["groups"].items():
            if v["n"]:
                t.add_row("", "", g, str(v["n"]), f"{v['nominal_rms']:.3f}",
                          f"{v['calibrated_rms']:.3f}", se(v["calibrated_rms_se"]))
    console.print(t)
    console.print("se: the calibrated rms's standard error over the session's postures (delta "
                  "method: an rms over few postures is known to no better)", markup=False,
                  highlight=False)


def _folds(value: int) -> int:
    """--folds: 0 (none) or at least 2 (a 1-fold split validates nothing)."""
    if value == 1:
        raise click.BadParameter("1 fold validates nothing: give 0 (no k-fold) or 2 or more",
                                 param_hint="--folds")
    return value
