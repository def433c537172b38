"""A checker of the typography a report and the terminal promise (issue 21, item 13): no ASCII
stand-ins (``->``, ``+/-``, ``alpha``, ``A^2``, a per cent sign glued to its number) and, in a
table whose columns are each one quantity, one number of decimals per column."""

from __future__ import annotations

import re
from html.parser import HTMLParser

#: ASCII forms and what the report writes instead.
ASCII_FORMS = {r"->": "→", r"\+/-": "±", r"(?<![-\w])alpha\b": "\N{GREEK SMALL LETTER ALPHA}",
               r"\^[23]\b": "² or ³", r"\s<=\s": "≤", r"\s>=\s": "≥", r"\s\+-\s": "±",
               r"\(\w+ x \w+\)": "\N{MULTIPLICATION SIGN}",
               r"\d%": "a space before %"}
_NUMBER = re.compile("^[-\N{MINUS SIGN}]?\\d+(?:\\.(\\d+))?$")


def ascii_forms(text: str) -> list[str]:
    """Each ASCII form found in ``text``, with a little of its context."""
    found = []
    for pattern in ASCII_FORMS:
        for m in re.finditer(pattern, text):
            found.append(text[max(0, m.start() - 30):m.end() + 30].replace("\n", " "))
    return found


class _Tables(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tables: list[dict] = []
        self.text: list[str] = []
        self._cell: list[str] | None = None
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("style", "code", "title"):
            self._skip += 1
        if tag == "table":
            self.tables.append({"classes": (a.get("class") or "").split(), "rows": []})
        elif tag == "tr" and self.tables:
            self.tables[-1]["rows"].append([])
        elif tag in ("td", "th") and self.tables:
            self._cell = []
            self._span = int(a.get("colspan") or 1)
            self._head = tag == "th"

    def handle_endtag(self, tag):
        if tag in ("style", "code", "title"):
            self._skip -= 1
        if tag in ("td", "th") and self._cell is not None and self.tables:
            self.tables[-1]["rows"][-1].append(("".join(self._cell).strip(), self._span,
                                                 self._head))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if not self._skip:
            self.text.append(data)


def page_text(html: str) -> str:
    """The page's text as read (no style, no code, no tags)."""
    p = _Tables()
    p.feed(html)
    return " ".join(p.text)


def mixed_columns(html: str) -> list[str]:
    """Each column of a table (not marked ``class="mixed"``: rows of different quantities)
    whose decimal numbers are written with different numbers of decimals."""
    p = _Tables()
    p.feed(html)
    bad = []
    for t in p.tables:
        if "mixed" in t["classes"]:
            continue
        columns: dict[int, dict[int, str]] = {}
        header = ""
        for row in t["rows"]:
            if row and all(head for _, _, head in row):
                header = " | ".join(c for c, _, _ in row)
                continue
            if any(span > 1 for _, span, _ in row):
                continue
            for k, (cell, _, head) in enumerate(row):
                m = _NUMBER.match(cell)
                if m and not head:
                    columns.setdefault(k, {})[len(m.group(1) or "")] = cell
        for k, seen in columns.items():
            if len(seen) > 1 and max(seen) > 0:
                bad.append(f"column {k} of [{header[:80]}]: {sorted(seen.values())}")
    return bad
