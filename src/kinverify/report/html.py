"""The report's page: ``report.html`` rendered from the document with Jinja2.

One self-contained page: figures inlined as PNG data URIs, no script, nothing fetched. Numbers
are formatted by :mod:`kinverify.formatting`, as on the terminal.
"""

from __future__ import annotations

from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined

from .. import formatting

__all__ = ["render_html"]


def _environment() -> Environment:
    env = Environment(loader=PackageLoader("kinverify.report", "templates"), autoescape=True,
                      undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.filters["f"] = formatting.number
    env.filters["p"] = formatting.p_value
    env.filters["sentence"] = lambda t: t[:1].upper() + t[1:]
    env.filters["pct"] = formatting.percent
    env.filters["g"] = formatting.significant
    # a budget's rows, largest share of the variance (on either coordinate) first
    env.filters["by_share"] = lambda rows: sorted(rows, key=lambda r: -max(r["share"]))
    return env


def render_html(doc: dict[str, Any], images: dict[str, dict[str, str]]) -> str:
    """The page for a results document; ``images`` maps a figure's name to its caption and
    ``data:`` URI."""
    return _environment().get_template("report.html.j2").render(doc=doc, a=doc["analysis"],
                                                                 images=images)
