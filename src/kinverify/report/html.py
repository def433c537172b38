"""The report's page: ``report.html`` rendered from the document with Jinja2.

One self-contained page: figures inlined as PNG data URIs, no script, nothing fetched. Numbers
are formatted by :mod:`kinverify.formatting`, as on the terminal: a table's column with the
same decimals throughout, a result with its U rounded by it (GUM 7.2.6), every text typeset
(→, ±, α, A², "99 %"), and no number broken across two lines: one a browser could break inside
(an exponent after its hyphen, a date, a time) is kept whole in a
``<span class="nb">`` (``white-space: nowrap``).
"""

from __future__ import annotations

import functools
import math
import re
from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined, Template
from markupsafe import Markup, escape

from .. import formatting
from .._listing import WORST_NAMED, each_point, worst
from ..verification.analysis import OBSERVATIONS_LISTED

__all__ = ["OBSERVATIONS_IN_PAGE", "PAPER_SIZES", "UNBREAKABLE_NUMBER", "environment",
           "page_template", "render_html", "unbreakable_numbers"]


#: A number with a place a browser may break a line at: an exponent (``7.22e-07``, after its
#: hyphen), a date, a time or both (``2026-12-20T10:15:00+00:00``). Not a name's digits
#: (``SHA-256``, ``e1``, ``D-K-15070``), nor a character reference (``&#39;``).
UNBREAKABLE_NUMBER = re.compile(
    "(?<![\\w.&#-])(?:"
    "\\d{4}-\\d{2}-\\d{2}(?:[T ]\\d{2}:\\d{2}(?::\\d{2}(?:\\.\\d+)?)?(?:Z|[-+]\\d{2}:\\d{2})?)?"
    "|[-+\N{MINUS SIGN}]?\\d+(?:\\.\\d+)?[eE][-+\N{MINUS SIGN}]?\\d+"
    "|\\d{1,2}:\\d{2}(?::\\d{2}(?:\\.\\d+)?)?)(?!\\w|\\.\\d)")


def unbreakable_numbers(text: str) -> Markup:
    """``text`` escaped, each :data:`UNBREAKABLE_NUMBER` in it inside ``<span class="nb">``."""
    return Markup(UNBREAKABLE_NUMBER.sub(lambda m: f'<span class="nb">{m.group(0)}</span>',
                                         str(escape(text))))


def _finalize(value: Any) -> Any:
    """Every text the page shows, typeset (:func:`kinverify.formatting.typeset`), its numbers
    kept whole (:func:`unbreakable_numbers`)."""
    if isinstance(value, Markup):       # a macro's output: typeset where it was rendered
        return value
    return unbreakable_numbers(formatting.typeset(value)) if isinstance(value, str) else value


def _fixed(v: Any, digits: int = 3) -> str:
    if isinstance(v, float) and math.isfinite(v):
        return formatting.fixed(v, digits)
    return formatting.number(v, digits)


def _bounded(rows: Any, key: str | None = None,
             lookup: dict[str, Any] | None = None) -> tuple[list[Any], int]:
    """A table's rows as the page shows them, and how many it leaves to results.json: every
    row up to :data:`~kinverify._listing.EACH_POINT_UP_TO`, else the
    :data:`~kinverify._listing.WORST_NAMED` of largest ``key`` (``lookup[row["point"]]``
    when a ``lookup`` is given; the first ones when ``key`` is None), largest first. A row is
    a dict, or a (name, dict) pair (``mapping.items()``)."""
    rows = list(rows)
    if each_point(len(rows)):
        return rows, 0
    if key is None and lookup is None:
        return rows[:WORST_NAMED], len(rows) - WORST_NAMED

    def value(row: Any) -> float:
        name, fields = row if isinstance(row, tuple) else (row.get("point"), row)
        v = lookup.get(name) if lookup is not None else fields.get(key)
        return float("nan") if v is None else float(v)
    pick = worst([value(r) for r in rows])
    return [rows[k] for k in pick], len(rows) - len(pick)


def environment() -> Environment:
    """The pages' Jinja2 environment: kinverify's templates, every text typeset and its
    numbers kept whole (:func:`_finalize`), the number filters (``f``, ``g``, ``p``, ``pm``,
    ``pct``, ...)."""
    env = Environment(loader=PackageLoader("kinverify.report", "templates"), autoescape=True,
                      undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                      finalize=_finalize)
    # a table's column: always the same decimals (a tiny value is 0.000, not 0.000591)
    env.filters["f"] = _fixed
    env.filters["udec"] = formatting.column_decimals
    env.filters["p"] = formatting.p_value
    env.filters["sentence"] = lambda t: t[:1].upper() + t[1:]
    env.filters["pct"] = formatting.percent
    env.filters["g"] = formatting.significant
    env.filters["pm"] = lambda v, U=None: formatting.plus_minus(v, U)
    env.filters["ru"] = lambda U: formatting.with_uncertainty(1.0, U)[1] or "-"
    # a budget's rows, largest share of the variance (on either coordinate) first
    env.filters["by_share"] = lambda rows: sorted(rows, key=lambda r: -max(r["share"]))
    # a table of a campaign's points: bounded (the worst ones), and what it leaves out
    env.filters["bounded"] = _bounded
    env.filters["by_point"] = lambda rows, field: {r["point"]: r[field] for r in rows}
    env.filters["count"] = lambda v: f"{int(v):,}"
    return env


@functools.cache
def page_template() -> Template:
    """The page's template, compiled once per process (compiling its 42 kB takes 0.1 to
    0.2 s: :func:`kinverify.report.build.build_report` has it compiled while the figures are
    encoded on the other core)."""
    return environment().get_template("report.html.j2")


#: Paper sizes of the printed report (CSS ``@page`` sizes).
PAPER_SIZES = ("A4", "letter")
#: The page lists each observation for campaigns up to this size, else each point's summary.
OBSERVATIONS_IN_PAGE = 500


def render_html(doc: dict[str, Any], images: dict[str, dict[str, str]], *,
                paper: str = "A4") -> str:
    """The page for a results document; ``images`` maps a figure's name to its caption and
    ``data:`` URI; ``paper`` is the printed page's size (one of :data:`PAPER_SIZES`: the page
    numbers, the table of contents and the numbered figures and tables are the same on
    both)."""
    if paper not in PAPER_SIZES:
        raise ValueError(f"paper must be one of {', '.join(PAPER_SIZES)}, got {paper!r}")
    # a data: URI is an attribute, never text: not typeset, no number kept whole in it
    shown = {name: {**image, "src": Markup(escape(image["src"]))}
             for name, image in images.items()}
    return page_template().render(doc=doc, a=doc["analysis"], images=shown, paper=paper,
                           observations_in_page=OBSERVATIONS_IN_PAGE,
                           observations_listed_limit=OBSERVATIONS_LISTED,
                           worst_named=WORST_NAMED)
