"""kinverify campaign ...: a measuring campaign in a store (SQLite file or PostgreSQL), from
plan to export; kinverify history: a device's campaigns over time."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, TextIO

import click

from ._common import (
    INSTRUMENT_SIGMA,
    FloatRange,
    InputFile,
    TypesetConsole,
    command_bar,
    console,
    device_option,
    emit_json,
    json_option,
    nonempty_path,
    styled,
)

db_option = click.option(
    "--db", required=True, metavar="FILE|URL",
    help="The campaign store: a SQLite file, or postgresql://user@host/dbname.")
MAX_ID = 2**31 - 1
campaign_option = click.option("--campaign", "campaign_id", type=click.IntRange(1, MAX_ID),
                               required=True, metavar="ID", help="The campaign's id.")
who_options = [
    click.option("--operator", default=None, help="Who measures (recorded with each "
                                                  "observation)."),
    click.option("--instrument", default=None, help="The measuring instrument's name."),
    click.option("--serial", default="", help="With --instrument: its serial number."),
    click.option("--certificate", default="", help="With --instrument: its calibration "
                                                   "certificate."),
    click.option("--instrument-sigma", "instrument_u", type=INSTRUMENT_SIGMA,
                 default=None, metavar="MM",
                 help="With --instrument: its standard uncertainty per coordinate, mm."),
]


def _text(value: str | None, flag: str) -> str | None:
    """A text option, refused when it is not UTF-8 (a shell passes bytes through)."""
    if value is None:
        return None
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise click.BadParameter(f"{flag} is not UTF-8 text") from None
    if len(value) > 10_000:
        raise click.BadParameter(f"{flag} is {len(value):,} characters long (at most 10,000)")
    return value


session_options = [
    click.option("--from", "source", type=InputFile(allow_dash=True), default=None,
                 help="Readings, one 'x y z' line each, from a file or - (stdin), for an "
                      "automated instrument (default: typed at a prompt)."),
    click.option("--gross", type=FloatRange(0, 1e4, min_open=True), default=5.0,
                 show_default=True, metavar="MM",
                 help="A reading farther than this from the prediction asks for a repeat."),
    click.option("--repeat", type=FloatRange(0, 1e4, min_open=True), default=0.5,
                 show_default=True, metavar="MM",
                 help="A repeat within this of a gross reading confirms it."),
]


def _with(options: list[Any]) -> Any:
    def wrap(f: Any) -> Any:
        for option in reversed(options):
            f = option(f)
        return f
    return wrap


@click.group()
def campaign() -> None:
    """A measuring campaign in a store: plan it, measure it (resumable), correct, export.

    Example: kinverify campaign new --db line3.db --design factorial --seed 1
    """


@campaign.command("new")
@db_option
@device_option
@click.option("--plan", "plan_file", type=InputFile(),
              default=None, help="A plan CSV (kinverify design writes one).")
@click.option("--design", type=click.Choice(["factorial", "optimal"]), default=None,
              help="Or design it now: the randomized 2^2 factorial with centre points, or "
                   "the optimal calibration postures (--postures N).")
@click.option("--replicates", type=click.IntRange(2, 10_000), default=5, show_default=True,
              help="--design factorial: runs per corner.")
@click.option("--center", type=click.IntRange(0, 10_000), default=None,
              help="--design factorial: runs at the centre (default: as many as --replicates).")
@click.option("--postures", type=click.IntRange(1, 10_000), default=30, show_default=True,
              help="--design optimal: how many postures.")
@click.option("--seed", type=click.IntRange(0, MAX_ID), default=0, show_default=True,
              help="Seed of the design's randomized run order.")
@click.option("--temperature", type=FloatRange(-50, 150), default=None, metavar="DEGC",
              help="The temperature at the device, degC (recorded).")
@click.option("--notes", default="", help="Free text recorded with the campaign.")
@json_option
def new(db: str, device_file: Path | None, plan_file: Path | None, design: str | None,
        replicates: int, center: int | None, postures: int, seed: int,
        temperature: float | None, notes: str, as_json: bool) -> None:
    """Start a campaign in the store (created if missing): its device version, its plan.

    Example: kinverify campaign new --db line3.db --plan plan.csv --temperature 21.5
    """
    import dataclasses

    import numpy as np

    from ..campaign import store
    from ..device import device_from_text
    from ..device_file import device_source_text

    if (plan_file is None) == (design is None):
        raise click.UsageError("give --plan PLAN.csv or --design factorial|optimal (one)")
    notes = _text(notes, "--notes") or ""
    text = device_source_text(device_file)
    mech = device_from_text(text, str(device_file or "<built-in device>")).mechanism
    bar = command_bar("campaign new", "steps")
    bar.step("campaign new: " + ("reading the plan" if plan_file else "the design"), 0, 2)
    if plan_file is not None:
        plan = store.load_plan(plan_file, mech)
        source = str(plan_file)
    elif design == "factorial":
        from ..campaign.design import design_campaign

        plan = dataclasses.replace(design_campaign(
            mech, replicates=replicates, center=center, rng=np.random.default_rng(seed)),
            seed=seed)
        source = f"kinverify campaign new --design factorial --replicates {replicates}"
    else:
        from ..calibration.design import design_calibration

        bar.restart(f"campaign new: {postures} optimal postures", "candidate scans")
        plan = dataclasses.replace(design_calibration(
            mech, postures, rng=np.random.default_rng(seed), progress=bar).plan, seed=seed)
        source = f"kinverify campaign new --design optimal --postures {postures}"
    bar.step("campaign new: writing the store", 1, 2)
    # a new SQLite store appears whole, with this campaign, or not at all (store.connect)
    with store.connect(db, create=True) as engine:
        cid = store.new_campaign(engine, plan, device_name=mech.name, device_kind=mech.kind,
                                 device_text=text, plan_source=source,
                                 temperature_c=temperature, notes=notes)
        info = store.campaign_info(engine, cid)
    bar.close()
    if as_json:
        emit_json({"db": str(db)} | info.as_dict())
        return
    console.print(styled((f"campaign {cid}", "bold"), f": {info.planned} planned observations "
                         f"({info.design}); device {mech.name} (version "
                         f"{info.device_sha256[:12]})"))
    console.print(f"  measure it: kinverify campaign measure --db {db} --campaign {cid}")


def _lines(source: Path | None) -> tuple[TextIO | None, bool]:
    """Where readings come from, and whether a person types them at a prompt."""
    if source is None:
        return (None, True) if sys.stdin.isatty() else (sys.stdin, False)
    if str(source) == "-":
        return sys.stdin, False
    try:
        return source.open(encoding="utf-8"), False
    except OSError as e:
        raise click.ClickException(f"cannot read {source}: {e.strerror or e}") from None


def _measure(db: str, campaign_id: int, device_file: Path | None, source: Path | None,
             gross: float, repeat: float, who: dict[str, Any], resuming: bool,
             as_json: bool) -> None:
    """Check the session's options, open its feed, run it, close the feed."""
    for key, flag in (("operator", "--operator"), ("instrument", "--instrument"),
                      ("serial", "--serial"), ("certificate", "--certificate")):
        who[key] = _text(who[key], flag)
    if who["instrument"] is None and (who["serial"] or who["certificate"] or
                                      who["instrument_u"] is not None):
        raise click.UsageError("--serial, --certificate and --instrument-sigma describe an "
                               "--instrument: name it")
    stream, interactive = _lines(source)
    try:
        doc = _session(db, campaign_id, device_file, stream, interactive, gross, repeat, who,
                       resuming, _session_console(as_json, interactive))
    finally:
        if stream is not None and stream is not sys.stdin:
            stream.close()
    if as_json:
        emit_json({"db": str(db)} | doc)


def _session_console(as_json: bool, interactive: bool) -> Any:
    """Where a session speaks: stdout; under --json stderr when a person types the readings
    (the prompts), nowhere when they are fed (the document says it all)."""
    if not as_json:
        return console
    return TypesetConsole(stderr=True, highlight=False, soft_wrap=True, markup=False,
                          emoji=False, quiet=not interactive)


def _session(db: str, campaign_id: int, device_file: Path | None, stream: TextIO | None,
             interactive: bool, gross: float, repeat: float, who: dict[str, Any],
             resuming: bool, say: Any) -> dict[str, Any]:
    """Run the session, telling ``say`` (a console) what happens; return its document (the
    JSON of ``campaign measure --json``)."""
    from rich.progress_bar import ProgressBar
    from rich.table import Table

    from ..campaign import store
    from ..device_file import device_source_text, mechanism_from_text
    from ..errors import StoreError
    from .campaign_io import readings

    log: list[dict[str, Any]] = []
    # the campaign's lock first, before the session reads or writes anything: of two
    # sessions started at once, one runs and the other is refused having changed nothing
    with store.connect(db) as engine, store.campaign_lock(engine, campaign_id,
                                                          operator=who["operator"]):
        info = store.campaign_info(engine, campaign_id)
        if device_file is not None:
            given = store.ledger.device_sha256(device_source_text(device_file))
            if given != info.device_sha256:
                raise StoreError(f"{device_file} is not the device version campaign "
                                 f"{campaign_id} started with (sha256 {given[:12]} against "
                                 f"{info.device_sha256[:12]}): a changed device is a new "
                                 "campaign (kinverify campaign new); never mixed")
        mech = mechanism_from_text(info.device_text, f"campaign {campaign_id}'s device")
        with engine.begin() as conn:   # the instrument's record, once, before the first reading
            store.ledger.instrument_id(conn, who["instrument"], serial=who["serial"],
                                       certificate=who["certificate"], u=who["instrument_u"])
        session = store.MeasuringSession(engine, campaign_id, operator=who["operator"],
                                         instrument=who["instrument"], gross_mm=gross,
                                         repeat_mm=repeat, serial=who["serial"] or "")
        done = info.measured
        first = None if session.current is None else session.current.run_order

        def document(ended: str, committed: int) -> dict[str, Any]:
            nxt = session.current
            return {"campaign": campaign_id, "started_at": first, "ended": ended,
                    "committed": committed, "measured": done, "planned": info.planned,
                    "left": info.planned - done, "complete": nxt is None,
                    "next_run_order": None if nxt is None else nxt.run_order,
                    "readings": log}

        if session.current is None:
            say.print(f"campaign {campaign_id}: all {info.planned} planned "
                      "observations are measured; nothing to do")
            return document("nothing to do", 0)
        if resuming or done:
            say.print(f"campaign {campaign_id}: resuming at observation "
                      f"{session.current.run_order} ({done} of {info.planned} "
                      "measured)")
        committed = 0
        ended = "end of the readings"
        try:
            for text in readings(stream, interactive,
                                 lambda: _prompt(session, mech, info.planned, info.frame),
                                 say):
                p = session.current
                assert p is not None   # the loop ends when the last one is committed
                out = session.offer(text)
                log.append({"run_order": p.run_order, "point": p.point,
                            "replicate": p.replicate, "outcome": out.kind,
                            "message": out.message, "observation_id": out.observation_id,
                            "deviation_mm": out.deviation})
                if out.kind == "committed":
                    committed += 1
                    done += 1
                    grid = Table.grid(padding=(0, 1))
                    grid.add_row(f"  {out.message}", ProgressBar(
                        total=info.planned, completed=done, width=20),
                        f"{done}/{info.planned}")
                    say.print(grid)
                    if session.current is None:
                        break
                elif out.kind == "gross":
                    say.print(styled("  ", ("not committed", "yellow"), f": {out.message}"))
                else:
                    if not interactive:
                        raise StoreError(f"{out.message}; the session stops here "
                                         f"({committed} committed)")
                    say.print(styled("  ", ("not a reading", "red"), f": {out.message}"))
        except KeyboardInterrupt:
            # the store, not the loop's counter, says what is committed: Ctrl-C may land
            # between a commit and the counter's increment
            now = store.campaign_info(engine, campaign_id).measured
            committed = now - info.measured
            done = now
            ended = "interrupted"
            session.current = store.next_unmeasured(engine, campaign_id)
            say.print(f"\nsession ended: {committed} observation(s) committed this "
                      "session, nothing half-written")
        if session.current is None:
            ended = "complete"
            say.print(f"campaign {campaign_id}: complete ({info.planned} observations)."
                      f" Verify it: kinverify verify --db {db} --campaign "
                      f"{campaign_id}", markup=False)
        else:
            left = info.planned - done
            say.print(f"campaign {campaign_id}: {left} observation(s) left; go on with "
                      f"kinverify campaign resume --db {db} --campaign {campaign_id}",
                      markup=False)
        return document(ended, committed)


def _prompt(session: Any, mech: Any, planned: int, frame: str) -> str:
    """What the operator sees before each reading: the next planned observation and the
    inputs to command."""
    from ..campaign.files import input_cell

    p = session.current
    cmd = ", ".join(f"{c.name} = {input_cell(c, p.inputs[i])}"
                    + ("" if c.unit == "count" else f" {c.display_unit}")
                    for i, c in enumerate(mech.inputs))
    n = p.nominal
    again = ", the repeat" if session.awaiting_repeat else ""
    return (f"[{p.run_order}/{planned}] point {p.point}, replicate {p.replicate}{again}: "
            f"command {cmd}; expect ({n[0]:.3f}, {n[1]:.3f}, {n[2]:.3f}) mm, {frame} frame")


@campaign.command("measure")
@db_option
@campaign_option
@_with(who_options)
@device_option
@_with(session_options)
@json_option
def measure(db: str, campaign_id: int, operator: str | None, instrument: str | None,
            serial: str, certificate: str, instrument_u: float | None,
            device_file: Path | None, source: Path | None, gross: float,
            repeat: float, as_json: bool) -> None:
    """The guided session: the next planned observation, its commanded inputs, the reading;
    each checked and committed at once. Ctrl-C ends it; resume goes on.

    Example: kinverify campaign measure --db line3.db --campaign 1 --operator ann
    """
    _measure(db, campaign_id, device_file, source, gross, repeat,
             {"operator": operator, "instrument": instrument, "serial": serial,
              "certificate": certificate, "instrument_u": instrument_u}, resuming=False,
             as_json=as_json)


@campaign.command("resume")
@db_option
@campaign_option
@_with(who_options)
@device_option
@_with(session_options)
@json_option
def resume(db: str, campaign_id: int, operator: str | None, instrument: str | None,
           serial: str, certificate: str, instrument_u: float | None,
           device_file: Path | None, source: Path | None, gross: float,
           repeat: float, as_json: bool) -> None:
    """Go on measuring at the first unmeasured planned observation.

    Example: kinverify campaign resume --db line3.db --campaign 1 --operator ann
    """
    _measure(db, campaign_id, device_file, source, gross, repeat,
             {"operator": operator, "instrument": instrument, "serial": serial,
              "certificate": certificate, "instrument_u": instrument_u}, resuming=True,
             as_json=as_json)


@campaign.command("status")
@db_option
@campaign_option
@json_option
def status(db: str, campaign_id: int, as_json: bool) -> None:
    """What is measured and what is left, per point.

    Example: kinverify campaign status --db line3.db --campaign 1
    """
    from rich.table import Table

    from ..campaign import store

    bar = command_bar("campaign status", "steps")
    bar.step("campaign status: reading the store", 0, 1)
    with store.connect(db) as engine:
        info = store.campaign_info(engine, campaign_id)
        rows = store.planned_observations(engine, campaign_id)
        current = store.current_observations(engine, campaign_id)
        nxt = store.next_unmeasured(engine, campaign_id)
    bar.close()
    per: dict[str, list[int]] = {}
    corrected = 0
    for r in rows:
        per.setdefault(r.point, [0, 0])
        per[r.point][0] += 1
        if r.id in current:
            per[r.point][1] += 1
            corrected += current[r.id].supersedes_id is not None
    doc = info.as_dict() | {"corrected": corrected,
                            "next_run_order": None if nxt is None else nxt.run_order,
                            "points": [{"point": p, "planned": a, "measured": b}
                                       for p, (a, b) in per.items()]}
    if as_json:
        emit_json(doc)
        return
    console.print(styled((f"campaign {campaign_id}", "bold"),
                         f": {info.measured} of {info.planned} measured, "
                         f"{info.planned - info.measured} left"
                         + (f", next: observation {nxt.run_order}" if nxt else ", complete")
                         + f"; {corrected} corrected; device {info.device_name}"))
    t = Table(title="Per point", title_justify="left")
    for col in ("point", "planned", "measured", "left"):
        t.add_column(col, justify="right")
    for p, (a, b) in per.items():
        t.add_row(p, str(a), str(b), str(a - b))
    console.print(t)


@campaign.command("correct")
@db_option
@campaign_option
@click.option("--run", "run_order", type=click.IntRange(1, MAX_ID), required=True, metavar="N",
              help="The observation's run order.")
@click.option("--measured", required=True, metavar="X,Y,Z",
              help="The corrected reading, mm (the campaign's frame).")
@click.option("--reason", required=True, help="Why the earlier value is superseded.")
@click.option("--operator", default=None, help="Who corrects.")
@click.option("--instrument", default=None, help="With which instrument.")
@click.option("--serial", default="", help="With --instrument: its serial number (the "
                                           "instrument's record is its name and serial).")
@click.option("--gross", type=FloatRange(0, 1e4, min_open=True), default=5.0,
              show_default=True, metavar="MM",
              help="A corrected value farther than this from the prediction is refused (a "
                   "wrong run number?); raise it to accept a real large error.")
@json_option
def correct_cmd(db: str, campaign_id: int, run_order: int, measured: str, reason: str,
                operator: str | None, instrument: str | None, serial: str,
                gross: float, as_json: bool) -> None:
    """Supersede an observation's value with a new one, saying why (the old one stays).

    Example: kinverify campaign correct --db line3.db --campaign 1 --run 7 --measured
    25.01,0.2,25.3 --reason "typed 52.01 for 25.01"
    """
    from ..campaign import store

    xyz = store.parse_reading(measured)
    reason = _text(reason, "--reason") or ""
    operator = _text(operator, "--operator")
    instrument = _text(instrument, "--instrument")
    serial = _text(serial, "--serial") or ""
    if instrument is None and serial:
        raise click.UsageError("--serial describes an --instrument: name it")
    with store.connect(db) as engine:
        oid = store.correct(engine, campaign_id, run_order, xyz, reason=reason,
                            operator=operator, instrument=instrument, gross_mm=gross,
                            serial=serial)
        now = store.current_observations(engine, campaign_id)
    if as_json:
        new = next(o for o in now.values() if o.id == oid)
        emit_json({"db": str(db), "campaign": campaign_id, "run_order": run_order,
                   "record": oid, "supersedes": new.supersedes_id,
                   "measured": [float(v) for v in new.measured],
                   "measured_at": str(new.measured_at), "reason": new.reason,
                   "operator": new.operator, "instrument": new.instrument})
        return
    console.print(f"campaign {campaign_id}: observation {run_order} corrected (record {oid}); "
                  "the earlier value stays in the store", highlight=False)


@campaign.command("list")
@db_option
@json_option
def list_cmd(db: str, as_json: bool) -> None:
    """Every campaign in the store.

    Example: kinverify campaign list --db line3.db
    """
    from rich.table import Table

    from ..campaign import store

    bar = command_bar("campaign list", "steps")
    bar.step("campaign list: reading the store", 0, 1)
    with store.connect(db) as engine:
        infos = store.list_campaigns(engine)
    bar.close()
    if as_json:
        emit_json({"campaigns": [i.as_dict() for i in infos]})
        return
    t = Table(title=f"Campaigns in {db}", title_justify="left")
    for col in ("id", "device", "version", "design", "measured", "planned", "started"):
        t.add_column(col, justify="right" if col in ("id", "measured", "planned") else "left")
    for i in infos:
        t.add_row(str(i.id), i.device_name, i.device_sha256[:12], i.design, str(i.measured),
                  str(i.planned), i.created_at[:19])
    console.print(t)


@campaign.command("export")
@db_option
@campaign_option
@click.option("--out", type=click.Path(dir_okay=False, allow_dash=True), required=True,
              callback=lambda _c, _p, v: nonempty_path(v, "--out"),
              help="The CSV to write (refused if it exists, unless --force); - for stdout.")
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
@json_option
def export(db: str, campaign_id: int, out: Path, force: bool, as_json: bool) -> None:
    """The campaign as the measurement CSV (docs/measurements.md), corrections applied.

    Example: kinverify campaign export --db line3.db --campaign 1 --out campaign1.csv
    """
    import hashlib

    from .._io import atomic_write_text
    from ..campaign import store
    from ..device_file import mechanism_from_text

    to_stdout = str(out) == "-"
    if to_stdout and as_json:
        raise click.UsageError("--out - writes the CSV on stdout, where --json writes its "
                               "document: give --out FILE, or leave out --json")
    if not to_stdout and store.is_store_file(db, out):
        raise click.ClickException(f"--out {out} is the store itself (or its journal): the "
                                   "export would overwrite it")
    if not to_stdout and out.exists() and not force:
        raise click.ClickException(f"{out} exists: choose another --out, or pass --force")
    bar = command_bar("campaign export", "steps")
    bar.step("campaign export: reading the store", 0, 2)
    with store.connect(db) as engine:
        info = store.campaign_info(engine, campaign_id)
        mech = mechanism_from_text(info.device_text, f"campaign {campaign_id}'s device")
        text, n, left = store.export_csv(engine, campaign_id, mech)
    bar.step("campaign export: writing the CSV", 1, 2)
    if to_stdout:
        bar.close()
        click.echo(text, nl=False)
        return
    atomic_write_text(out, text)
    bar.close()
    if as_json:
        emit_json({"db": str(db), "campaign": campaign_id, "out": str(out), "exported": n,
                   "not_measured": left, "sha256": hashlib.sha256(text.encode()).hexdigest()})
        return
    console.print(f"wrote {out}: {n} observation(s) of campaign {campaign_id}"
                  + (f"; {left} not measured yet" if left else ""), highlight=False)


@click.command()
@db_option
@click.option("--device-name", "device_name", required=True, metavar="NAME",
              help="The device's name (its device file's name = ...); every version counts.")
@click.option("--out-dir", "out", type=click.Path(file_okay=False),
              default="kinverify-history", show_default=True,
              callback=lambda _c, _p, v: nonempty_path(v, "--out-dir"),
              help="Folder for the page and its charts (history.html, history_imr.png, "
                   "history_ewma.png).")
@click.option("--tolerance", type=FloatRange(0, 1e4, min_open=True), default=None,
              metavar="MM", help="The tolerance on the position error to draw (default: the "
                                 "newest device file's [acceptance]).")
@click.option("--lambda", "lam", type=FloatRange(0, 1, min_open=True), default=0.2,
              show_default=True, help="The EWMA's weight of the newest campaign.")
@click.option("--limit", "width", type=FloatRange(0, 10, min_open=True), default=3.0,
              show_default=True, metavar="L", help="The control limits' width, in sigmas.")
@click.option("--baseline", type=click.IntRange(min=2), default=3, show_default=True,
              help="Campaigns that set the EWMA's centre line and sigma (the first ones).")
@json_option
def history(db: str, device_name: str, out: Path, tolerance: float | None, lam: float,
            width: float, baseline: int, as_json: bool) -> None:
    """A device's campaigns over time: mean and largest error, AP/RP, calibrated parameters;
    an I-MR chart with the run rules and an EWMA chart that says when it drifted, on a page
    (history.html).

    Example: kinverify history --db line3.db --device-name "line 3 cutter"
    """
    from rich.table import Table

    from ..campaign import store
    from ..report.history_page import write_history
    from ..verification.history import device_history

    bar = command_bar("history", "steps")
    bar.step("history: reading the store", 0, 2)
    with store.connect(db) as engine:
        h = device_history(engine, device_name, lam=lam, width=width, baseline=baseline,
                           tolerance=tolerance, tolerance_from="--tolerance")
    bar.step("history: the page and its charts", 1, 2)
    files = write_history(h, out, store=db)
    written = [files.page, *files.figures.values()]
    bar.close()
    if as_json:
        emit_json(h.as_dict() | {"page": str(files.page),
                                 "figures": {k: str(v) for k, v in files.figures.items()}})
        return
    t = Table(title=f"{device_name}: campaigns", title_justify="left")
    for col in ("id", "date", "version", "obs.", "mean mm", "max mm", "AP mm", "RP mm",
                "EWMA mm", "limits mm", "rules", "calibrated"):
        t.add_column(col, justify="left" if col in ("date", "version", "rules", "calibrated")
                     else "right")
    z = dict(zip([c.campaign for c in h.charted], zip(h.ewma, h.lower, h.upper, strict=True),
                 strict=False))
    rules = {c.campaign: ", ".join(sorted({part.split(":")[0].removeprefix("rule ")
                                           if part.startswith("rule") else "MR"
                                           for part in text.split("; ")}))
             for c, text in h.flagged}

    def f(v: float | None) -> str:
        return "-" if v is None else f"{v:.3f}"

    for c in h.campaigns:
        e = z.get(c.campaign)
        t.add_row(str(c.campaign), c.date, c.device_sha256[:8],
                  f"{c.observations}/{c.planned}", f(c.mean_error), f(c.max_error), f(c.ap),
                  f(c.rp), f(e[0]) if e else "-", f"{e[1]:.3f}-{e[2]:.3f}" if e else "-",
                  rules.get(c.campaign, ""),
                  ", ".join(f"{k} {v:.6g}" for k, v in c.calibrated.items()))
    console.print(t)
    console.print(f"  {h.conclusion}", highlight=False, markup=False)
    console.print(f"  {h.imr_conclusion}", highlight=False, markup=False)
    console.print(f"  wrote {', '.join(map(str, written))}", markup=False, highlight=False)
