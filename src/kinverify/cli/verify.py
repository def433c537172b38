"""The main job: kinverify verify."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from ..examples import COORDINATES_FILE, GAUGE_FILE, example_path
from ._common import (
    INSTRUMENT_SIGMA,
    FloatRange,
    InputFile,
    analysis_options,
    command_bar,
    console,
    device_option,
    emit_json,
    import_libraries,
    json_option,
    names_option,
    nonempty_path,
    result_failure,
    shown_path,
    split_locks,
    split_names,
    styled,
)


@click.command()
@click.argument("data", required=False, default=None,
                type=InputFile())
@click.option("--gauge", "gauge_file", type=InputFile(),
              default=None, help="Gauge-study CSV (default: the embedded one when DATA is not "
                                 "given, none otherwise).")
@device_option
@click.option("--out-dir", "out", type=click.Path(file_okay=False), default="kinverify-report",
              show_default=True, callback=lambda _c, _p, v: nonempty_path(v, "--out-dir"),
              help="Folder for report.html, results.json and figures/ (replaced whole at the "
                   "end of the run; a folder of other files is refused).")
@analysis_options
@click.option("--pdf", is_flag=True, help="Also print the report to report.pdf (headless "
                                          "Chromium).")
@click.option("--paper", type=click.Choice(["A4", "letter"], case_sensitive=False),
              default="A4", show_default=True,
              help="Page size of the printed report (--pdf, or the browser's print).")
@click.option("--observations-csv", is_flag=True,
              help="Also write observations.csv: every observation with its error (results.json "
                   "lists them only for campaigns of up to 10,000).")
@click.option("--calibrate", "with_calibration", is_flag=True,
              help="Also calibrate the device on the campaign: the report gains a calibration "
                   "section (kinverify calibrate writes the corrected device file).")
@click.option("--instrument-sigma", type=INSTRUMENT_SIGMA, default=None,
              metavar="MM",
              help="The instrument's standard uncertainty per coordinate, mm: the U of the "
                   "verdict and of the errors (default: the gauge study's, else the "
                   "replicates' scatter, else unknown: no verdict); with --calibrate, also the "
                   "calibration's.")
@names_option("--fix", "With --calibrate: parameters to hold, comma-separated.")
@names_option("--free", "With --calibrate: parameters to estimate regardless, comma-separated.")
@click.option("--tolerance", type=FloatRange(0, 1e4, min_open=True), default=None,
              metavar="MM", help="The largest position error the device may have, mm: the "
                                 "report opens with the verdict (default: the device file's "
                                 "[acceptance] table, if any).")
@click.option("--fail-on-reject", is_flag=True,
              help="Exit 1 when the verdict is FAIL (for scripted acceptance; a completed "
                   "report exits 0 otherwise).")
@click.option("--date", default=None, metavar="YYYY-MM-DD",
              help="The report's date (default: SOURCE_DATE_EPOCH's day, else the day of a "
                   "store's last measurement, else none: the same inputs give byte-identical "
                   "output).")
@click.option("--db", default=None, metavar="FILE|URL",
              help="Instead of DATA: a campaign store (with --campaign ID); its device "
                   "version unless --device.")
@click.option("--campaign", "campaign_id", type=click.IntRange(min=1), default=None,
              metavar="ID", help="With --db: the campaign to verify.")
@json_option
def verify(data: Path | None, gauge_file: Path | None, device_file: Path | None, out: Path,
           alpha: float, coverage: float, confidence: float, lock: str, fit_scale: bool,
           pdf: bool, paper: str, observations_csv: bool, with_calibration: bool,
           instrument_sigma: float | None,
           fix: tuple[str, ...], free: tuple[str, ...], tolerance: float | None,
           fail_on_reject: bool, date: str | None, db: str | None, campaign_id: int | None,
           as_json: bool) -> None:
    """The main job: verify the kinematics against a measurement campaign, write the report.

    With no DATA it runs on the embedded example: the paper's gauge study and coordinate
    measurements, and the default device. --device takes a device file of any mechanism.

    Example: kinverify verify examples/five_bar_campaign.csv --device examples/five_bar.toml

    Example: kinverify verify --db line3.db --campaign 1
    """
    import dataclasses

    import_libraries("kinverify.device", "kinverify.campaign.files", "kinverify.report.build",
                     "kinverify.report.traceability",
                     *(f"kinverify.report.figures.{name}" for name in (
                         "_save", "statistics", "uncertainty", "verification", "workspace")))
    from ..campaign.files import load_gauge_study, load_measurements
    from ..device import load_device
    from ..report import build_report
    from ..report.build import report_steps
    from ..report.traceability import traceability

    if (db is None) != (campaign_id is None):
        raise click.UsageError("--db and --campaign go together")
    if db is not None and data is not None:
        raise click.UsageError("give DATA or --db with --campaign, not both")
    steps = ("reading the campaign", *(("calibrating",) if with_calibration else ()),
             *report_steps(pdf=pdf, observations_csv=observations_csv))
    bar = command_bar("verify", "steps")

    def step(name: str) -> None:
        bar.step(f"verify: {name}", steps.index(name), len(steps))

    step("reading the campaign")
    record: Any = None     # a store's CampaignRecord
    sigma_from = "--instrument-sigma"
    if db is not None and campaign_id is not None:
        from ..campaign import store
        from ..device import device_from_text
        from ..device_file import mechanism_from_text

        with store.connect(db) as engine:
            info = store.campaign_info(engine, campaign_id)
            dev = (load_device(device_file) if device_file is not None else
                   device_from_text(info.device_text, f"campaign {campaign_id}'s device"))
            mech = dev.mechanism
            if mech.kind != info.device_kind:
                raise click.ClickException(f"--device {device_file} is a {mech.kind}, campaign "
                                           f"{campaign_id} measured a {info.device_kind}")
            m = store.measurement_set(engine, campaign_id)
            own = mechanism_from_text(info.device_text, f"campaign {campaign_id}'s device")
            record = store.campaign_record(engine, campaign_id,
                                           store.export_csv(engine, campaign_id, own)[0])
        data_label = (f"campaign {campaign_id} of {db}, {info.measured} of {info.planned} "
                      "planned observations measured")
        gauge_path = gauge_file
        if instrument_sigma is None and gauge_path is None and record.instrument_sigma:
            instrument_sigma = record.instrument_sigma
            sigma_from = "the store's instrument record"
    else:
        dev = load_device(device_file)
        mech = dev.mechanism
        data_path = data or example_path(COORDINATES_FILE)
        gauge_path = gauge_file or (example_path(GAUGE_FILE) if data is None else None)
        m = load_measurements(data_path, inputs=mech.inputs)
        data_label = (str(data) if data else
                      f"embedded example: {COORDINATES_FILE} (paper Table 3)")
    gauge = load_gauge_study(gauge_path) if gauge_path else None
    acceptance = _acceptance(dev, tolerance, device_file)
    if fail_on_reject and acceptance is None:
        raise click.UsageError("--fail-on-reject needs a tolerance (--tolerance MM or the "
                               "device file's [acceptance] table)")
    trace = traceability(data, gauge_path, device_file, date,
                         None if db is None or device_file is not None else info.device_sha256,
                         record)
    m = dataclasses.replace(m, source=shown_path(m.source))
    labels: dict[str, Any] = {
        "data_label": shown_path(data_label),
        "gauge_label": (shown_path(str(gauge_file)) if gauge_file else
                        f"embedded example: {GAUGE_FILE} (paper Table 1)" if gauge_path else None),
        "device_label": f"{mech.name}" + (f" ({shown_path(str(device_file))})" if device_file else
                                          " (the campaign's version)" if db else " (built-in)"),
    }
    cal = None
    if with_calibration:
        from ..calibration import calibrate

        step("calibrating")
        cal = calibrate(mech, m, gauge=gauge, instrument_sigma=instrument_sigma,
                        fix=split_names(fix), free=split_names(free))
    elif fix or free:
        raise click.UsageError("--fix and --free need --calibrate")
    report = build_report(m, dev, out, gauge=gauge, alpha=alpha, coverage=coverage,
                          confidence=confidence, lock=split_locks(lock), scale=fit_scale,
                          progress=step, calibration=cal, acceptance=acceptance,
                          traceability=trace, instrument_sigma=instrument_sigma,
                          instrument_sigma_from=sigma_from,
                          record=None if record is None else record.as_dict(),
                          pdf=pdf, paper="A4" if paper.lower() == "a4" else "letter",
                          observations_csv=observations_csv,
                          **labels)
    bar.close()   # before the result is printed
    pdf_path = report.pdf
    s = report.document["summary"]
    notes = report.document["data_notes"] + report.document["device_notes"]
    verdict = report.document["verdict"]
    rejected = fail_on_reject and verdict is not None and verdict["outcome"] == "FAIL"
    if as_json:
        emit_json({"out": str(out), "report": str(report.html), "results": str(report.results),
                    "pdf": str(pdf_path) if pdf_path else None,
                    "figures": {k: str(v) for k, v in report.figures.items()}, "summary": s,
                    "device_notes": notes,
                    "uncertainty": (report.document["uncertainty"]["conclusion"]
                                    if report.document["uncertainty"] else None),
                    "calibration": ({"verdict": cal.verdict, "gain": cal.gain,
                                     "estimated": list(cal.estimated)} if cal else None),
                    "instrument": report.document["instrument"], "verdict": verdict})
        if rejected:
            raise result_failure(_REJECTED)
        return
    from ..formatting import plus_minus

    le = s["largest_error"]
    console.print(styled(("kinverify verify", "bold"),
                         f": {len(m)} observations of {len(m.points)} points "
                         f"({labels['data_label']}); device: {labels['device_label']}"))
    if verdict is not None:
        colour = {"PASS": "green", "FAIL": "red"}.get(verdict["outcome"], "yellow")
        console.print(styled("  verdict: ", (verdict["outcome"], f"bold {colour}"),
                             verdict["sentence"][len(verdict["outcome"]):]))

    mu = s["mean_error_U"]
    console.print(f"  largest error {plus_minus(le['error'], le['U'])} mm at point "
                  f"{le['point']} (replicate {le['replicate']}); mean "
                  f"{plus_minus(s['mean_error'], mu['U'] if mu else None)} mm"
                  + (" (± U, 95.45 %)" if le["U"] is not None else " (U unknown)"))
    _print_calibrated_frame(s["calibrated_frame"])
    console.print(f"  significant at alpha = {alpha:g}: "
               f"{', '.join(s['significant']) if s['significant'] else 'none'}")
    if s["frame_share"] is not None:
        console.print(f"  frame misalignment explains {s['frame_share']:.1%} of the mean-square "
                   f"error (rms after a best-fit frame {s['residual_rms_after_frame_fit']:.3f} mm)")
    tb = report.analysis.tolerance
    if tb is not None:
        console.print(f"  tolerance bound: {tb.coverage:.0%} of errors below {tb.bound:.3f} mm "
                      f"({tb.confidence:.0%} confidence)")
    console.print(f"  {report.document['analysis']['nominal_from']['note']}")
    instrument = report.document["instrument"]
    if instrument is not None:
        console.print(f"  instrument: {'; '.join(instrument['sentences'])}")
    unc = report.document["uncertainty"]
    if unc is not None:
        console.print(f"  uncertainty: {unc['conclusion']}")
    if cal is not None:
        console.print(f"  calibration: {cal.verdict}; estimated: "
                      f"{', '.join(cal.estimated) or 'none'}")
    for note in notes:
        console.print(f"  note: {note}")
    console.print(f"  wrote {report.html}, {report.results}, {len(report.figures)} figures in "
               f"{out / 'figures'}" + (f", {pdf_path}" if pdf_path else ""))
    if rejected:
        raise result_failure(_REJECTED)


#: --fail-on-reject's line when the verdict is FAIL (exit 1: a result, not a bad input).
_REJECTED = "verdict FAIL (--fail-on-reject); the report is written"


def _print_calibrated_frame(cf: dict[str, Any] | None, indent: str = "  ") -> None:
    """The errors in the device's calibrated frame, beside those as measured (one line)."""
    if cf is None:
        return
    if not cf["applied"]:
        console.print(f"{indent}{cf['note']}")
        return
    le = cf["largest_error"]
    console.print(f"{indent}in the {cf['name']} frame (the measuring frame the calibration "
                  f"estimated{' on this campaign' if cf['same_campaign'] else ''}): largest "
                  f"error {le['error']:.3f} mm at point {le['point']} (replicate "
                  f"{le['replicate']}); mean {cf['mean_error']:.3f} mm")
    if cf["same_campaign"] is False:
        console.print(f"{indent}  (estimated on {cf['estimated_on']}: it holds while the "
                      "instrument and the work object stay where they were)")


def _acceptance(dev: Any, tolerance: float | None, device_file: Path | None) -> Any:
    """The limits to judge by: --tolerance, else the device file's [acceptance] (None)."""
    from ..verification.acceptance import acceptance_for

    return acceptance_for(dev.acceptance, tolerance)
