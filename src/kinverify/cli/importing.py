"""The import command: an instrument's or another tool's file made into a campaign (a robot's
static postures: a session of postures)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from ._common import (
    FloatRange,
    InputFile,
    OutputFile,
    console,
    device_option,
    emit_json,
    force_option,
    json_option,
    refuse_existing,
)

__all__ = ["import_file"]

#: The formats the command reads (kinverify.campaign.importing.FORMATS and
#: kinverify.instruments.importers.IMPORTERS, named here so that the command line's start
#: imports none of the library).
FORMATS = ("figaroh", "sa", "table", "stream", "qif")


def _columns(value: tuple[str, ...]) -> dict[str, str] | None:
    out: dict[str, str] = {}
    for item in (v.strip() for group in value for v in group.split(",") if v.strip()):
        ours, sep, theirs = item.partition("=")
        if not sep or not ours.strip() or not theirs.strip():
            raise click.BadParameter(f"must be KINVERIFY_COLUMN=FILE_COLUMN, comma-separated "
                                     f"(e.g. measured_x=X), got {item!r}",
                                     param_hint="'--columns'")
        if ours.strip() in out:
            raise click.BadParameter(f"{ours.strip()} is mapped twice", param_hint="'--columns'")
        out[ours.strip()] = theirs.strip()
    return out or None


def _marker(value: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
    out: dict[str, tuple[str, ...]] = {}
    for item in value:
        name, sep, cols = item.partition("=")
        columns = tuple(c.strip() for c in cols.split(","))
        if not sep or not name.strip() or len(columns) != 3 or not all(columns):
            raise click.BadParameter(f"must be NAME=XCOL,YCOL,ZCOL (e.g. BL=x1,y1,z1), got "
                                     f"{item!r}", param_hint="'--marker'")
        if name.strip() in out:
            raise click.BadParameter(f"marker {name.strip()} is given twice ({item!r}): one "
                                     "--marker per marker", param_hint="'--marker'")
        out[name.strip()] = columns
    return out


@click.command("import")
@click.argument("fmt", metavar="FORMAT", type=click.Choice(FORMATS))
@click.argument("source", metavar="FILE", type=InputFile())
@device_option
@click.option("--out", type=OutputFile(), required=True,
              help="The campaign CSV to write (the measured points in mm; for figaroh a "
                   "session of postures: the joints, the marker, the measured point).")
@click.option("--marker", "markers", multiple=True, metavar="NAME=X,Y,Z",
              help="figaroh: the columns of a marker's measured point (repeatable; default: "
                   "the device's first marker from x1,y1,z1, FIGAROH's).")
@click.option("--units", default=None, metavar="UNIT",
              help="The file's unit when it does not say it (mm, m, in; a stream's mm,s); "
                   "one the file says otherwise is refused.")
@click.option("--columns", "columns", multiple=True, metavar="OURS=THEIRS,...",
              help="table: which of the file's columns is each of kinverify's (e.g. "
                   "point=Name,measured_x=X,measured_y=Y,measured_z=Z).")
@click.option("--delimiter", default=None, metavar="CHAR",
              help="table: the delimiter (default: detected, and said).")
@click.option("--decimal", type=click.Choice([".", ","]), default=None,
              help="table: the decimal mark (default: detected, and said).")
@click.option("--frame", default=None, metavar="NAME",
              help="The frame the measured points are in, when the file does not name it.")
@click.option("--band", type=FloatRange(0, 1e3, min_open=True), default=None, metavar="MM",
              help="stream: a plateau's band: the points stay within it ...")
@click.option("--min-time", type=FloatRange(0, 1e6, min_open=True), default=None,
              metavar="S", help="stream: ... for at least this long.")
@click.option("--setpoints", type=InputFile(), default=None, metavar="FILE",
              help="stream: the controller's log of the same run; the clock lag between the "
                   "instrument and the controller is estimated against it and applied.")
@force_option
@json_option
def import_file(fmt: str, source: Path, device_file: Path | None, out: Path,
                markers: tuple[str, ...], units: str | None, columns: tuple[str, ...],
                delimiter: str | None, decimal: str | None, frame: str | None,
                band: float | None, min_time: float | None, setpoints: Path | None,
                force: bool, as_json: bool) -> None:
    """Make an instrument's or another tool's file a campaign kinverify reads.

    FORMAT sa: a SpatialAnalyzer text export (its header's frame and units read and said).
    table: a tracker's or a motion-capture system's table, its columns mapped (--columns),
    units said (--units), delimiter and decimal mark detected. stream: a time-stamped stream
    of a device that stops at each pose: the static plateaus found (--band, --min-time), each
    plateau's mean an observation, the clock lag against --setpoints estimated and applied.
    qif: the measured points of a QIF 3.0 results file. figaroh: FIGAROH's static-posture
    CSV, made into a session of postures of a robot (--device). Every import says the
    source's SHA-256, each column taken with its unit change and what was left out; the
    same file imported twice gives the same bytes.

    Example: kinverify import figaroh static_postures.csv --device tiago.toml --out
    session.csv

    Example: kinverify import sa tracker_export.txt --out campaign.csv
    """
    from .._io import atomic_write_text

    refuse_existing(out, force, "--out")
    if fmt == "figaroh":
        from ..campaign.importing import import_static_postures
        from ..device import load_device

        given = [f for f, v in (("--units", units), ("--columns", columns),
                                ("--delimiter", delimiter), ("--decimal", decimal),
                                ("--frame", frame), ("--band", band),
                                ("--min-time", min_time), ("--setpoints", setpoints)) if v]
        if given:
            raise click.UsageError(f"{given[0]} is not an option of the figaroh format")
        mech = load_device(device_file).mechanism
        done: Any = import_static_postures(source, mech, fmt=fmt,
                                           markers=_marker(markers) or None)
    else:
        from ..instruments.imported import ImportOptions
        from ..instruments.importers import run_import

        if markers:
            raise click.UsageError(f"--marker is figaroh's, not an option of the {fmt} "
                                   "format")
        mech = None
        if device_file is not None:
            from ..device import load_device

            mech = load_device(device_file).mechanism
        done = run_import(fmt, source, ImportOptions(
            units=units, columns=_columns(columns), delimiter=delimiter, decimal=decimal,
            frame=frame, band=band, min_time=min_time, setpoints=setpoints, device=mech))
    atomic_write_text(out, done.text)
    if as_json:
        emit_json(dict(done.as_dict()) | {"out": str(out)})
        return
    unit = "postures" if fmt == "figaroh" else "rows"
    console.print(f"imported {source} ({fmt}, sha256 {done.sha256[:16]}...): {done.rows} "
                  f"{unit}, {done.observations} observations", highlight=False, markup=False)
    for column, how in done.taken.items():
        console.print(f"  {column} <- {how}", highlight=False, markup=False)
    if done.left:
        console.print(f"  left out: {', '.join(done.left)}", highlight=False, markup=False)
    for note in done.notes:
        console.print(f"  note: {note}", highlight=False, markup=False)
    console.print(f"wrote {out}", highlight=False, markup=False)
