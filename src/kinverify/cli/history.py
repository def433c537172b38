"""kinverify history: a device's campaigns in a store over time, their charts and their page."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import (
    FloatRange,
    OutputFolder,
    command_bar,
    console,
    emit_json,
    json_option,
)
from ._store_options import db_option


@click.command()
@db_option
@click.option("--device-name", "device_name", required=True, metavar="NAME",
              help="The device's name (its device file's name = ...); every version counts.")
@click.option("--out-dir", "out", type=OutputFolder(),
              default="kinverify-history", show_default=True,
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
