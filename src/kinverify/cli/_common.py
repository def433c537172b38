"""Shared parts of the command line: the group, common options, output and errors.

Every command prints human-readable tables (Rich) or, with ``--json``, one JSON document on
stdout. Bad input ends in one line on stderr (:func:`fail`) and exit code 2.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.text import Text

from .._io import not_a_regular_file
from ..csvfile import MAX_COORDINATE
from ..formatting import typeset
from ..mechanism import PlanarMechanism

__all__ = [
    "INSTRUMENT_SIGMA",
    "FloatRange",
    "InputFile",
    "Pair",
    "Triple",
    "TypesetConsole",
    "analysis_options",
    "console",
    "device_note",
    "device_option",
    "emit_json",
    "fail",
    "force_option",
    "json_option",
    "names_option",
    "nonempty_path",
    "refuse_existing",
    "shown_path",
    "split_locks",
    "split_names",
    "styled",
]

# Tables keep their shape when piped: 120 columns unless a terminal says otherwise; lines of
# text are never hard-wrapped (a long path stays whole: the terminal or the pager wraps).
# User text (file names, point ids) is never read as markup or emoji codes: styles are given
# explicitly (:func:`styled`).
class TypesetConsole(Console):
    """A console that writes every text it is given in the one typography of what kinverify
    shows people (:func:`kinverify.formatting.typeset`: →, ±, α, A², "99 %"): plain strings,
    table cells, titles and captions alike, measured as shown (so tables keep their shape)."""

    def render_str(self, text: str, **kwargs: Any) -> Text:
        return super().render_str(typeset(text), **kwargs)


console = TypesetConsole(highlight=False, width=None if sys.stdout.isatty() else 120,
                         soft_wrap=True, markup=False, emoji=False)


def styled(*parts: str | tuple[str, str]) -> Text:
    """One line of plain text with styled pieces, ``"text"`` or ``("text", "bold red")``:
    nothing in it is read as Rich markup."""
    return Text.assemble(*(typeset(p) if isinstance(p, str) else (typeset(p[0]), p[1])
                           for p in parts))

class InputFile(click.Path):
    """A file the command reads: a FIFO, a device or a socket is refused as the command line
    is parsed, by ``os.stat`` alone (:func:`kinverify._io.not_a_regular_file`), before anything
    opens or hashes it (opening a FIFO with no writer would block); a folder is refused by
    click, an empty path here. A missing file is left to the reader, which names it. With
    ``allow_dash``, ``-`` is standard input."""

    def __init__(self, *, allow_dash: bool = False) -> None:
        super().__init__(dir_okay=False, path_type=Path, allow_dash=allow_dash)

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> Any:
        if not str(value).strip():   # pathlib would read "" as the working folder
            self.fail("is empty: name a file", param, ctx)
        path = Path(os.fsdecode(super().convert(value, param, ctx)))
        if self.allow_dash and str(path) == "-":
            return path
        problem = not_a_regular_file(path)
        if problem is not None:
            dash = " (give a file, or - for standard input)" if self.allow_dash else ""
            self.fail(f"{click.format_filename(path)}: {problem.strerror}{dash}", param, ctx)
        return path


device_option = click.option(
    "--device", "device_file", type=InputFile(), default=None,
    help="Device file (TOML) of any mechanism ([mechanism] kind = joint_cutter or five_bar). "
         "Default: the illustrative joint cutter that ships inside.")
json_option = click.option("--json", "as_json", is_flag=True,
                           help="Print one JSON document instead of tables.")


class FloatRange(click.FloatRange):
    """click's FloatRange that also refuses NaN (which compares false with every bound)."""

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> Any:
        v = super().convert(value, param, ctx)
        if v != v:   # NaN
            self.fail(f"{value!r} is not a number", param, ctx)
        return v


#: The instrument's standard uncertainty per coordinate, mm, as every command takes it.
INSTRUMENT_SIGMA = FloatRange(0, 1e3, min_open=True)


def shown_path(label: str) -> str:
    """A path as results.json may show it: relative to the working folder when inside it,
    else its name (never an absolute path)."""
    p = Path(label)
    if not p.is_absolute():
        return label
    try:
        return str(p.relative_to(Path.cwd()))
    except ValueError:
        return p.name


def nonempty_path(value: str, flag: str) -> Path:
    """A path option's value, refused when empty (pathlib would read "" as the current
    folder)."""
    if not str(value).strip():
        raise click.BadParameter(f"{flag} is empty: name a file or folder")
    return Path(value)


def analysis_options(f: Any) -> Any:
    """The options of the analysis, shared by ``analyze`` and ``verify`` (one meaning each:
    ``--confidence`` elsewhere is an interval's level, ``--scale`` a bird's size)."""
    for option in reversed((
            click.option("--alpha", type=FloatRange(0, 1, min_open=True, max_open=True),
                         default=0.01, show_default=True,
                         help="Significance level of every test."),
            click.option("--bound-coverage", "coverage",
                         type=FloatRange(0, 1, min_open=True, max_open=True), default=0.99,
                         show_default=True,
                         help="Share of errors the tolerance bound covers."),
            click.option("--bound-confidence", "confidence",
                         type=FloatRange(0, 1, min_open=True, max_open=True), default=0.95,
                         show_default=True, help="Confidence of the tolerance bound."),
            click.option("--lock", default="", metavar="DOFS",
                         help="Registration DOFs held at zero, comma-separated "
                              "(rx,ry,rz,tx,ty,tz)."),
            click.option("--fit-scale", is_flag=True,
                         help="Let the registration fit a scale factor too."))):
        f = option(f)
    return f


def split_locks(value: str) -> tuple[str, ...]:
    """``--lock rx,ry`` -> ("rx", "ry")."""
    return tuple(x.strip() for x in value.split(",") if x.strip())


force_option = click.option("--force", is_flag=True,
                            help="Overwrite the output file if it exists.")


def refuse_existing(path: Path | None, force: bool, flag: str) -> None:
    """Refuse to replace an existing file without --force (it may be someone's work)."""
    if path is not None and path.is_file() and not force:
        raise click.ClickException(f"{path} exists (it may hold someone's work): choose another "
                                   f"{flag}, or pass --force to overwrite it")


def split_names(value: tuple[str, ...]) -> tuple[str, ...]:
    """``--fix a,b --fix c`` -> (a, b, c)."""
    return tuple(n.strip() for v in value for n in v.split(",") if n.strip())


def names_option(flag: str, text: str) -> Any:
    return click.option(flag, multiple=True, metavar="NAMES", help=text)


def emit_json(doc: dict[str, Any]) -> None:
    click.echo(json.dumps(doc, indent=2, allow_nan=False))


def device_note(mech: PlanarMechanism, device_file: Path | None) -> str:
    """``device: NAME (FILE)`` or ``device: NAME (built-in)``."""
    return f"device: {mech.name}" + (f" ({device_file})" if device_file else " (built-in)")


class Triple(click.ParamType):
    """Three comma-separated numbers, e.g. ``--x1 -12.5,300,4``."""

    name = "X,Y,Z"

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[float, float, float]:
        if isinstance(value, tuple):
            return value
        parts = str(value).split(",")
        try:
            nums = tuple(float(v) for v in parts)
        except ValueError:
            nums = ()
        if len(nums) != 3 or not all(math.isfinite(v) for v in nums):
            self.fail(f"'{value}' is not three finite numbers x,y,z (mm)", param, ctx)
        if max(abs(v) for v in nums) > MAX_COORDINATE:
            self.fail(f"'{value}' has a coordinate beyond +-1e6 mm (a kilometre)", param, ctx)
        return nums[0], nums[1], nums[2]


class Pair(click.ParamType):
    """Two comma-separated numbers, e.g. ``--joint -2.5,-9``."""

    name = "A,B"

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[float, float]:
        if isinstance(value, tuple):
            return value
        try:
            nums = tuple(float(v) for v in str(value).split(","))
        except ValueError:
            nums = ()
        if len(nums) != 2 or not all(math.isfinite(v) for v in nums):
            self.fail(f"'{value}' is not two finite numbers a,b", param, ctx)
        if max(abs(v) for v in nums) > MAX_COORDINATE:
            self.fail(f"'{value}' has a value beyond +-1e6 (mm or deg)", param, ctx)
        return nums[0], nums[1]


def fail(message: str) -> int:
    """Print one error line on stderr (typeset as the terminal is); return exit code 2."""
    click.echo(f"kinverify: error: {typeset(' '.join(message.split()))}", err=True)
    return 2
