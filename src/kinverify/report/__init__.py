"""The verification report: its document (``results.json``), page, figures and PDF.

- :mod:`.document`: every number of the report as JSON-ready data;
- :mod:`.html`: the self-contained page rendered from the document (``templates/``);
- :mod:`.figures`: every figure, reproducible PNG/SVG;
- :mod:`.pdf`: printing the page with headless Chromium;
- :mod:`.build`: :func:`build_report`, which runs it all into one folder.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Report", "build_report", "results_document"]

_WHERE = {"Report": ".build", "build_report": ".build", "results_document": ".document"}


def __dir__() -> list[str]:
    """What the package offers (its parts are imported when first asked for): for
    ``dir()`` and a notebook's tab completion."""
    return sorted(__all__)


def __getattr__(name: str) -> Any:
    """Import :mod:`.build` (matplotlib, Jinja2) only when a report is built, not when a
    command needs only the document (``analyze --json``)."""
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
