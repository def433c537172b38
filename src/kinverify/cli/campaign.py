"""kinverify campaign ...: a measuring campaign in a store (SQLite file or PostgreSQL), from
plan to export: the group, and its commands new, status, correct, list and export (measure and
resume, the guided session: :mod:`.campaign_session`)."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import (
    FloatRange,
    InputFile,
    OutputFile,
    command_bar,
    console,
    device_option,
    emit_json,
    json_option,
    styled,
)
from ._store_options import MAX_ID, _text, campaign_option, db_option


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
    from ..device import checked_device
    from ..device_file import device_document, device_source_text

    if (plan_file is None) == (design is None):
        raise click.UsageError("give --plan PLAN.csv or --design factorial|optimal (one)")
    notes = _text(notes, "--notes") or ""
    text = device_source_text(device_file)
    read = device_document(text, str(device_file or "<built-in device>"))
    checked_device(read)        # the whole device file, as every command reads one
    mech = read.mechanism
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
@click.option("--out", type=OutputFile(allow_dash=True), required=True,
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
        mech = info.mechanism()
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
