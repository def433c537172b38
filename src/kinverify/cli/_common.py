"""Shared parts of the command line: the group, common options, output and errors.

Every command prints human-readable tables (Rich) or, with ``--json``, one JSON document on
stdout. Bad input ends in one line on stderr (:func:`fail`) and exit code 2; under ``--json``
every error is one JSON object on stdout instead (:func:`fail`, :data:`RUN`). A job that runs
for more than a second draws a progress bar on a terminal's stderr (:func:`progress_bar`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import importlib
import json
import math
import os
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
from rich.console import Console
from rich.text import Text

from .._io import not_a_regular_file
from ..csvfile import MAX_COORDINATE, collector_paused
from ..errors import ResultFailedError
from ..formatting import name_parameters, shown_path, typeset

if TYPE_CHECKING:
    from ..mechanism import MechanismBase, PlanarMechanism

__all__ = [
    "INSTRUMENT_SIGMA",
    "PROGRESS_DELAY",
    "RUN",
    "FloatRange",
    "InputFile",
    "OutputFile",
    "OutputFolder",
    "Pair",
    "ProgressBar",
    "Triple",
    "TypesetConsole",
    "analysis_options",
    "cli_message",
    "command_bar",
    "console",
    "device_note",
    "device_option",
    "emit_json",
    "fail",
    "force_option",
    "import_libraries",
    "json_option",
    "names_option",
    "print_document",
    "progress_bar",
    "refuse_existing",
    "result_failure",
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
        return super().render_str(typeset(cli_message(text)), **kwargs)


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


def _flag(param: click.Parameter | None) -> str:
    """An option's flag as the user types it (``--out``)."""
    return param.opts[0] if param is not None and param.opts else "the path"


class OutputFile(click.Path):
    """A file the command writes, checked as the command line is parsed, before any work
    (:func:`kinverify._io.check_output_file`): an empty path, a folder (click's words), a
    device (``/dev/null``), a FIFO or a socket, a parent that is a file, a folder where no
    file can be made (read-only, ``/proc``) are refused at once, in one line naming the path
    and why. ``suffixes``: the endings the file may have (``.png``, ``.svg``), checked first.
    With ``allow_dash``, ``-`` is standard output. Whether an existing file may be replaced
    (``--force``) is the command's to say, before its work too."""

    def __init__(self, *, allow_dash: bool = False, suffixes: tuple[str, ...] = ()) -> None:
        super().__init__(dir_okay=False, path_type=Path, allow_dash=allow_dash)
        self.suffixes = suffixes

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> Any:
        from .._io import check_output_file

        if not str(value).strip():   # pathlib would read "" as the working folder
            self.fail(f"{_flag(param)} is empty: name a file or folder", param, ctx)
        path = Path(os.fsdecode(super().convert(value, param, ctx)))
        if self.allow_dash and str(path) == "-":
            return path
        if self.suffixes and path.suffix.lower() not in self.suffixes:
            self.fail(f"'{value}' must end in {' or '.join(self.suffixes)}", param, ctx)
        check_output_file(path)   # a WriteError: "cannot write PATH: why", exit 2
        return path


class OutputFolder(click.Path):
    """A folder the command writes into, checked as the command line is parsed, before any
    work: an empty path, a file, a device or a place where no file can be made is refused in
    one line naming the path and why (:func:`kinverify._io.check_output_folder`). ``report``:
    a report folder, replaced whole at the end of the run, refused also when it holds files no
    report has, is read-only or is the working folder
    (:func:`kinverify.report.folder.check_report_folder`)."""

    def __init__(self, *, report: bool = False) -> None:
        super().__init__(file_okay=False, path_type=Path)
        self.report = report

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> Any:
        if not str(value).strip():
            self.fail(f"{_flag(param)} is empty: name a file or folder", param, ctx)
        path = Path(os.fsdecode(super().convert(value, param, ctx)))
        if self.report:
            from ..report.folder import check_report_folder

            check_report_folder(path)
        else:
            from .._io import check_output_folder

            check_output_folder(path)
        return path


device_option = click.option(
    "--device", "device_file", type=InputFile(), default=None,
    help="Device file (TOML) of any mechanism ([mechanism] kind = joint_cutter, five_bar, urdf). "
         "Default: the illustrative joint cutter that ships inside.")


@dataclasses.dataclass
class Run:
    """What one run of the command line has said it wants: ``json``, errors as one JSON object
    on stdout (from ``--json`` on the command line, then from the parsed option);
    ``deferred``, :func:`emit_json` keeps its document for the end of the run (set by the
    entry point, which prints it, or merges it with a result's failure: :func:`result_failure`);
    ``document``, the document kept, as its JSON text."""

    json: bool = False
    deferred: bool = False
    document: str | None = None


#: The current run's (reset by :func:`kinverify.cli.app.main` at each start).
RUN = Run()


def _json_seen(_ctx: click.Context, _param: click.Parameter, value: bool) -> bool:
    RUN.json = bool(value)
    return bool(value)


# eager: known before any other option is converted, so that its error is JSON too
json_option = click.option("--json", "as_json", is_flag=True, is_eager=True,
                           callback=_json_seen,
                           help="Print one JSON document instead of tables (an error too: "
                                '{"error": ..., "exit_code": ...}).')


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


def import_libraries(*modules: str) -> None:
    """Import the library modules a command is about to use (by absolute name) with Python's
    cyclic garbage collector paused, then freeze every object alive (:func:`gc.freeze`).

    Importing scipy.stats, statsmodels, pandas and matplotlib makes about a million objects
    that live as long as the process; each 700 new ones start a collection, and the oldest
    generation's walks over all of them took 0.4 to 0.6 s of a verify's CPU. Frozen, they are
    never walked again (nor copied by a forked figure encoder's collections); what the command
    makes afterwards is collected as usual.
    """
    with collector_paused():
        for name in modules:
            importlib.import_module(name)
    gc.freeze()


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


#: The instruments' formats a command reads DATA in directly (kinverify import's, figaroh
#: aside: a robot's postures need kinverify import).
DATA_FORMATS = ("sa", "table", "stream", "qif")


def format_option(f: Any) -> Any:
    """``--format FORMAT``: DATA is an instrument's file, imported as kinverify import would."""
    return click.option(
        "--format", "data_format", type=click.Choice(DATA_FORMATS), default=None,
        help="Read DATA as an instrument's file (sa, table, stream, qif), imported as "
             "kinverify import FORMAT would, what was read said in the notes (a table "
             "needing a column mapping, a stream needing its setpoints: kinverify import "
             "them first).")(f)


def read_campaign(path: Path, data_format: str | None, mech: Any) -> Any:
    """The campaign of ``path``: a measurement CSV, or an instrument's file in
    ``data_format``."""
    if data_format is None:
        from ..campaign.files import load_measurements

        return load_measurements(path, mechanism=mech)
    from ..instruments.reading import read_imported

    return read_imported(path, data_format, mechanism=mech)


def names_option(flag: str, text: str) -> Any:
    return click.option(flag, multiple=True, metavar="NAMES", help=text)


def emit_json(doc: dict[str, Any]) -> None:
    """The command's one JSON document: printed at the end of the run (:data:`RUN`), or at
    once when the command runs outside the entry point."""
    # the library's texts name its parameters; the command line's document names its options
    # (on the encoded text, one pass: a backquote stands only inside a string, and no option
    # holds a character JSON would escape)
    text = cli_message(json.dumps(doc, indent=2, allow_nan=False))
    if RUN.deferred:
        RUN.document = text
    else:
        click.echo(text)


def print_document() -> None:
    """Print the document :func:`emit_json` kept, if any (the end of a run)."""
    if RUN.document is not None:
        text, RUN.document = RUN.document, None
        click.echo(text)


def result_failure(message: str) -> ResultFailedError:
    """A :class:`~kinverify.errors.ResultFailedError` of the command running now."""
    ctx = click.get_current_context(silent=True)
    return ResultFailedError(message, command=ctx.command_path if ctx is not None else "kinverify")


def device_model(device_file: Path | None) -> MechanismBase:
    """The mechanism of ``--device`` (the built-in joint cutter without it), of any kind,
    planar or not: its whole file read and each of its tables checked by its owner
    (:func:`kinverify.load_device`).

    Raises
    ------
    DeviceFileError
        A device file that cannot be read (its file, key and value).
    """
    from ..device import load_device

    return load_device(device_file).mechanism


def device_mechanism(device_file: Path | None) -> PlanarMechanism:
    """The mechanism of ``--device`` (the built-in joint cutter without it): its whole file
    read and each of its tables checked by its owner (:func:`kinverify.load_device`), as every
    command reads a device file, for a command that draws or commands a planar mechanism.

    Raises
    ------
    DeviceFileError
        A device file that cannot be read (its file, key and value).
    click.UsageError
        A mechanism that is not planar.
    """
    from ..device import load_device
    from ..mechanism import PlanarMechanism

    mech = load_device(device_file).mechanism
    if not isinstance(mech, PlanarMechanism):
        raise click.UsageError(f"--device {device_file} is a {mech.kind_label or mech.kind}, "
                               "not a planar mechanism: this command needs one")
    return mech


def device_note(mech: MechanismBase, device_file: Path | None) -> str:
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


def comma_numbers(value: Any) -> tuple[float, ...]:
    """Comma-separated numbers as floats (none when one is not a number)."""
    try:
        return tuple(float(v) for v in str(value).split(","))
    except ValueError:
        return ()


class Numbers(click.ParamType):
    """Comma-separated finite numbers, as many as given (a robot's posture: its joints in
    degrees, mm if prismatic), e.g. ``--at-joints 0,0,0,0,30,0``."""

    name = "A,B,..."

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[float, ...]:
        if isinstance(value, tuple):
            return value
        nums = comma_numbers(value)
        if not nums or not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in nums):
            self.fail(f"'{value}' is not comma-separated finite numbers within +-1e6 "
                      "(degrees, mm)", param, ctx)
        return nums


def instrument_device_option(text: str) -> Any:
    """``--instrument-device FILE``: a measuring robot's device file (``instrument_file``)."""
    return click.option("--instrument-device", "instrument_file", type=InputFile(),
                        default=None, metavar="FILE",
                        help="The measuring robot's device file (a robot, one marker: its "
                             "probe's tip): its joints' repeatability and geometric "
                             "tolerances propagated to the point it reports (GUM), " + text)


class Pair(click.ParamType):
    """Two comma-separated numbers, e.g. ``--joint -2.5,-9`` (or, with ``upto=3``, two or
    three: a point in a plane or in space, e.g. ``--at 100,200,300``)."""

    name = "A,B"

    def __init__(self, upto: int = 2) -> None:
        self.upto = upto

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[float, ...]:
        if isinstance(value, tuple):
            return value
        nums = comma_numbers(value)
        if not 2 <= len(nums) <= self.upto or not all(math.isfinite(v) for v in nums):
            what = "two finite numbers a,b" if self.upto == 2 else \
                "two or three finite numbers a,b[,c]"
            self.fail(f"'{value}' is not {what}", param, ctx)
        if max(abs(v) for v in nums) > MAX_COORDINATE:
            self.fail(f"'{value}' has a value beyond +-1e6 (mm or deg)", param, ctx)
        return nums


#: The library's parameters as the command line names them. A library message names a
#: parameter between backquotes (`instrument_sigma`, as numpy and scipy do) and never a
#: command-line option; the command line's one line names the option instead
#: (:func:`cli_message`). The same table names the options where a report says whence a value
#: came (``tolerance from --tolerance``).
OPTIONS = {
    "at": "--at", "calibrate": "--calibrate", "campaign": "--campaign-csv",
    "campaign_id": "--campaign", "candidates": "--candidates", "dask": "--dask",
    "date": "--date", "db": "--db", "device": "--device", "fix": "--fix", "force": "--force",
    "frame": "--frame", "frame_fit": "--frame-fit", "free": "--free", "gauge": "--gauge",
    "gross_mm": "--gross", "inputs": "--input", "instrument": "--instrument",
    "instrument_sigma": "--instrument-sigma", "instrument_device": "--instrument-device",
    "instrument_postures": "--at-joints", "instrument_samples": "--instrument-samples",
    "monte_carlo": "--monte-carlo",
    "ndig": "--ndig", "operator": "--operator", "optimal": "--optimal", "out": "--out",
    "pdf": "--pdf", "reason": "--reason", "seed": "--seed", "temperature_c": "--temperature",
    "tolerance": "--tolerance", "trials": "--trials", "verdict_required": "--fail-on-reject",
    "band": "--band", "speed": "--speed", "planes": "--planes", "units": "--units",
    "allow_gaps": "--allow-gaps", "pairs": "--pairs", "drift_window": "--drift-window",
    "margin": "--margin", "axis_files": "--iso230-2", "columns": "--columns",
    "delimiter": "--delimiter", "decimal": "--decimal", "min_time": "--min-time",
    "setpoints": "--setpoints", "folds": "--folds", "validate": "--validate",
    "design_calibration": "kinverify design --optimal N",
}


def cli_message(text: str) -> str:
    """A library message as the command line says it: each backquoted parameter its option
    (:data:`OPTIONS`: `instrument_sigma` -> --instrument-sigma), any other backquoted name
    without its quotes."""
    return name_parameters(text, OPTIONS)


def fail(message: str, code: int = 2, prefix: str = "kinverify: error: ") -> int:
    """Say an error in one line and return its exit code: on stderr, ``PREFIX MESSAGE``
    (typeset as the terminal is), or under --json as one JSON object on stdout, ``{"error":
    MESSAGE, "exit_code": CODE}``, and nothing on stderr. A result's failure (exit code 1)
    keeps the command's document, the two keys added; any other error replaces it."""
    line = typeset(" ".join(message.split()))
    if RUN.json:
        kept = json.loads(RUN.document) if code == 1 and RUN.document is not None else {}
        RUN.document = None
        click.echo(json.dumps(kept | {"error": line, "exit_code": code}, indent=2))
    else:
        click.echo(f"{prefix}{line}", err=True)
    return code


#: A long job's bar appears once it has run this long, s: a job that ends sooner shows none.
PROGRESS_DELAY = 1.0


def _stderr_is_a_terminal(err: Console) -> bool:
    """A bar is drawn on a terminal only: never into a pipe or a file (whatever FORCE_COLOR
    says), never on a dumb terminal."""
    try:
        tty = sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False
    return tty and err.is_terminal and not err.is_dumb_terminal


class ProgressBar:
    """A long job's progress on stderr: a :data:`kinverify.progress.Progress` callable.

    Rich's bar with the count, the percentage, the time taken and the time left, drawn on
    stderr when it is a terminal and the run is not under --json, from the moment the job has
    run :data:`PROGRESS_DELAY` seconds, and cleared when it ends (transient); otherwise it
    draws nothing. Use it through :func:`progress_bar`.
    """

    def __init__(self, description: str, unit: str, passes: int = 1,
                 show: bool = True) -> None:
        from rich.progress import (
            BarColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        err = TypesetConsole(stderr=True, highlight=False, markup=False, emoji=False)
        self.enabled = show and not RUN.json and _stderr_is_a_terminal(err)
        self.unit = unit
        self.passes = passes
        self._lock = threading.Lock()
        self._started = self._stopped = False
        self._bar = Progress(TextColumn("{task.description}", markup=False), BarColumn(),
                             TextColumn("{task.fields[count]}", markup=False),
                             TaskProgressColumn(), TimeElapsedColumn(),
                             TextColumn("ETA", markup=False), TimeRemainingColumn(),
                             console=err, transient=True, redirect_stdout=False,
                             redirect_stderr=False, disable=not self.enabled)
        self._task = self._bar.add_task(typeset(description), total=None,
                                        count=self._count(0, None))
        self._timer: threading.Timer | None = None
        if self.enabled:
            self._timer = threading.Timer(PROGRESS_DELAY, self._start)
            self._timer.daemon = True
            self._timer.start()

    def _count(self, done: int, total: int | None) -> str:
        """``done/total unit``; over passes, the pass's count and which pass it is."""
        if total is None:
            return f"{done:,} {self.unit}"
        if self.passes > 1 and total >= self.passes:
            per = total // self.passes
            k = min(done // per + 1, self.passes)
            return f"{done - (k - 1) * per:,}/{per:,} {self.unit}, pass {k} of {self.passes}"
        return f"{done:,}/{total:,} {self.unit}"

    def _start(self) -> None:
        with self._lock:
            if not self._stopped:
                self._bar.start()
                self._started = True

    def __call__(self, done: int, total: int | None) -> None:
        """The job's ``progress(done, total)``."""
        self._bar.update(self._task, completed=done, total=total,
                         count=self._count(done, total))

    def restart(self, description: str, unit: str | None = None,
                passes: int | None = None) -> None:
        """A new job on the same bar (its count and time from zero)."""
        self.unit = unit or self.unit
        self.passes = passes or self.passes
        self._bar.reset(self._task, total=None, description=typeset(description),
                        count=self._count(0, None))

    def step(self, description: str, done: int, total: int) -> None:
        """A job told in named steps: ``description`` is step ``done + 1`` of ``total``."""
        self.unit, self.passes = "steps", 1
        self._bar.update(self._task, description=typeset(description), completed=done,
                         total=total, count=self._count(done, total))

    def close(self) -> None:
        """The job has ended: no bar from now on, and the one drawn is cleared (again: a
        no-op)."""
        with self._lock:
            self._stopped = True
            if self._timer is not None:
                self._timer.cancel()
            if self._started:
                self._bar.stop()
                self._started = False


def command_bar(description: str, unit: str) -> ProgressBar:
    """A :class:`ProgressBar` for the rest of the running command: closed by the command's
    click context when the command ends, or earlier by :meth:`ProgressBar.close` (before the
    command prints its result)."""
    bar = ProgressBar(description, unit)
    click.get_current_context().call_on_close(bar.close)
    return bar


@contextlib.contextmanager
def progress_bar(description: str, unit: str, passes: int = 1,
                 show: bool = True) -> Iterator[ProgressBar]:
    """A :class:`ProgressBar` for the work inside the block, closed when it ends (its bar
    cleared, whether the work ended or raised). ``passes``: the job's count goes over its
    units that many times (a streamed Monte Carlo's three passes over its trials); ``show``
    False: no bar (the block has no long job this time)."""
    bar = ProgressBar(description, unit, passes, show)
    try:
        yield bar
    finally:
        bar.close()
