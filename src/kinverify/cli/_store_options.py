"""The options the commands over a campaign store share: the store (``--db``), the campaign
(``--campaign``), who and what measures (``--operator``, ``--instrument`` ...), how a session
reads (``--from``, ``--gross``, ``--repeat``), and the check of a free-text option."""

from __future__ import annotations

from typing import Any

import click

from ._common import INSTRUMENT_SIGMA, FloatRange, InputFile

__all__ = ["MAX_ID", "campaign_option", "db_option", "session_options", "who_options"]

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

