"""How a result shows itself in a notebook: a short ``repr``, an HTML table, a pandas frame.

One helper for every result: a result describes its main table once, as a :class:`Table`
(:meth:`Tabular._table`), and the :class:`Tabular` mixin gives it

- ``_repr_html_()``: the table as HTML, every cell escaped, as statsmodels' summary shows in
  Jupyter (a caption, a few key numbers, then the main table: at most :data:`HTML_ROWS` of
  its rows, the rest counted);
- ``to_frame()``: the main table as a :class:`pandas.DataFrame`, every row, its columns the
  result's own arrays (pandas is imported when a frame is asked for, never before).

The numbers are in the library's units (mm, rad, counts, as the column or the caption
says); the HTML writes a float to six significant digits, the frame keeps every digit. Text
is typeset as the terminal writes it (:func:`kinverify.formatting.typeset`).
"""

from __future__ import annotations

import dataclasses
import html
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .formatting import typeset

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["HTML_ROWS", "Table", "Tabular", "cell_text", "result_repr"]

#: The HTML shows at most this many rows of a main table (``to_frame()`` has them all).
HTML_ROWS = 20


def cell_text(value: Any) -> str:
    """A cell as the HTML writes it: a float to six significant digits, ``-`` for None or
    NaN, ``yes``/``no`` for a boolean, anything else as text."""
    if value is None:
        return "-"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        v = float(value)
        return "-" if math.isnan(v) else f"{v:.6g}"
    return str(value)


def result_repr(kind: str, lines: Sequence[str]) -> str:
    """A result's short ``repr``: ``<Kind: first line`` and the others indented, typeset
    as the terminal writes (a few lines of its key numbers, never its arrays)."""
    return typeset(f"<{kind}: " + "\n  ".join(lines) + ">")


@dataclasses.dataclass(frozen=True)
class Table:
    """A result's main table, and what its HTML says around it.

    Attributes
    ----------
    title : str
        The caption: what the table is, its frame and unit.
    columns : mapping of str to array-like
        Column name -> values, every column of the same length (numpy arrays, tuples, lists).
    summary : sequence of (str, str)
        Key numbers shown above the table (label, value as text, its unit included).
    index : str or None
        The column that indexes the frame (a parameter's or an input's name).
    notes : sequence of str
        Sentences shown under the table.
    """

    title: str
    columns: Mapping[str, Any]
    summary: Sequence[tuple[str, str]] = ()
    index: str | None = None
    notes: Sequence[str] = ()

    @property
    def rows(self) -> int:
        """The number of rows."""
        lengths = {len(v) for v in self.columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"the columns of {self.title!r} differ in length: {lengths}")
        return lengths.pop() if lengths else 0

    def frame(self) -> pd.DataFrame:
        """Every row, as a pandas DataFrame (indexed by :attr:`index` when given)."""
        import pandas as pd

        df = pd.DataFrame({k: np.asarray(v) if isinstance(v, np.ndarray) else list(v)
                           for k, v in self.columns.items()})
        return df.set_index(self.index) if self.index is not None else df

    def html(self) -> str:
        """The summary and the first :data:`HTML_ROWS` rows as HTML (well-formed XML: every
        cell escaped, no entity but the five of XML)."""
        def esc(text: str) -> str:
            return html.escape(typeset(text), quote=True)

        out = ['<div class="kinverify-result">']
        if self.summary:
            out.append('<table class="kinverify-summary">')
            out.append(f"<caption>{esc(self.title)}</caption>")
            out.append("<tbody>")
            out.extend(f'<tr><th scope="row">{esc(k)}</th><td>{esc(v)}</td></tr>'
                       for k, v in self.summary)
            out.append("</tbody></table>")
        n = self.rows
        shown = min(n, HTML_ROWS)
        out.append('<table class="kinverify-table">')
        if not self.summary:
            out.append(f"<caption>{esc(self.title)}</caption>")
        out.append("<thead><tr>" + "".join(f'<th scope="col">{esc(c)}</th>'
                                           for c in self.columns) + "</tr></thead>")
        out.append("<tbody>")
        for i in range(shown):
            cells = []
            for name, values in self.columns.items():
                text = esc(cell_text(values[i]))
                cells.append(f'<th scope="row">{text}</th>' if name == self.index
                             else f"<td>{text}</td>")
            out.append("<tr>" + "".join(cells) + "</tr>")
        out.append("</tbody></table>")
        if n > shown:
            out.append(f"<p>{esc(f'… {n - shown:,} more rows: to_frame() has every row')}</p>")
        out.extend(f"<p>{esc(note)}</p>" for note in self.notes)
        out.append("</div>")
        return "\n".join(out)


class Tabular:
    """A result that shows itself as a table: ``_repr_html_`` and ``to_frame`` from its
    :meth:`_table` (a mixin of the frozen result dataclasses; it holds no state)."""

    __slots__ = ()

    def _table(self) -> Table:
        raise NotImplementedError

    def _repr_html_(self) -> str:
        """The result as an HTML table (Jupyter shows it in place of the ``repr``)."""
        return self._table().html()

    def to_frame(self) -> pd.DataFrame:
        """The result's main table as a pandas DataFrame, every row (pandas imported now)."""
        return self._table().frame()
