"""The ``kinverify`` group: every command registered here, explicitly, and the entry point.

Bad input of any kind ends in one line on stderr, ``kinverify: error: ...``, and exit code 2,
never a traceback; a bug of kinverify's own ends in one ``kinverify: internal error: ...`` line
and exit code 3.
"""

from __future__ import annotations

import functools
import inspect
import re
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import click

from .. import backend
from .._version import __version__
from ..errors import KinverifyError
from . import (
    calibration,
    campaign,
    kinematics,
    metrology,
    motion,
    statistics,
    uncertainty,
    verify,
)
from ._common import fail

__all__ = ["cli", "main"]


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="kinverify")
def cli() -> None:
    """Kinematics and kinematics verification of the joint-cutting device, and of any
    mechanism behind the same interface (a planar five-bar ships too: --device FILE).

    Millimetres and degrees at this interface; frames: the device frame and, where a device
    has one, the home frame (the joint cutter's: origin at C in the home posture). See
    docs/conventions.md.
    """


for _command in (kinematics.device, kinematics.fk, kinematics.ik, kinematics.workspace_cmd,
                 verify.verify, statistics.gauge, statistics.analyze, metrology.tcp,
                 metrology.frame, metrology.frame_check_cmd, metrology.repeatability_cmd,
                 motion.plan, motion.simulate, motion.design, calibration.calibrate,
                 uncertainty.uncertainty, campaign.campaign, campaign.history):
    cli.add_command(_command)


def _tidy_help(command: click.Command) -> None:
    """Every command's help as written: its whole first paragraph in the command list (never
    cut at 45 characters), and its ``Example:`` lines kept whole (click would re-wrap them in
    the middle of a path)."""
    text = inspect.cleandoc(command.help or "")
    command.short_help = " ".join(text.split("\n\n")[0].split())
    command.help = re.sub(r"(^|\n\n)(Example: )", r"\1\b\n\2", text)
    if isinstance(command, click.Group):
        for sub in command.commands.values():
            _tidy_help(sub)


#: Warnings (numpy's RuntimeWarnings, a library's deprecation notes) never reach a user: the
#: command line silences them. The test suite sets this False, so that any warning a command
#: raises fails its test instead (pytest turns warnings into errors).
SILENCE_WARNINGS = True


def _numpy_errors_quiet(callback: Callable[..., Any]) -> Callable[..., Any]:
    """A command's body under numpy's error state of the command line (floating-point errors
    ignored, or warned of under the test suite), numpy imported only when a command runs: the
    start (``kinverify --help``, a command's ``--help``, a parsing error) loads no numpy."""
    @functools.wraps(callback)
    def run(*args: Any, **kwargs: Any) -> Any:
        import numpy as np

        with np.errstate(all="ignore" if SILENCE_WARNINGS else "warn"):
            return callback(*args, **kwargs)
    return run


def _quiet(command: click.Command) -> None:
    if isinstance(command, click.Group):
        for sub in command.commands.values():
            _quiet(sub)
    elif command.callback is not None:
        command.callback = _numpy_errors_quiet(command.callback)


for _command in cli.commands.values():
    _tidy_help(_command)
    _quiet(_command)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; map every bad input to one line on stderr and exit code 2."""
    with warnings.catch_warnings():
        if SILENCE_WARNINGS:
            warnings.simplefilter("ignore")
        return _run(list(sys.argv[1:] if argv is None else argv))


def _run(args: list[str]) -> int:
    try:
        if not args:   # bare kinverify: its help, not an error
            args = ["--help"]
        backend.settings()   # a bad KINVERIFY_BACKEND or _THREADS: said before any work
        code = cli.main(args=args, prog_name="kinverify", standalone_mode=False)
        if isinstance(code, int) and code:   # a command's own exit code (--fail-on-reject)
            return code
    except click.exceptions.Exit as e:
        return int(e.exit_code)
    except click.exceptions.NoArgsIsHelpError as e:   # a bare group: kinverify campaign
        click.echo(e.ctx.get_help() if e.ctx else e.format_message())
        return 0
    except click.exceptions.Abort:
        return fail("aborted")
    except click.UsageError as e:
        hint = f" (try '{e.ctx.command_path} --help')" if e.ctx and e.ctx.parent else ""
        return fail(f"{e.format_message()}{hint}")
    except click.ClickException as e:
        return fail(e.format_message())
    except KinverifyError as e:
        return fail(str(e))
    except OSError as e:  # an output kinverify did not write through its own checks
        where = f"{e.filename}: " if e.filename else ""
        return fail(f"{where}{e.strerror or e}")
    except UnicodeDecodeError as e:  # a file read without kinverify's own checks
        return fail(f"cannot read a file: not UTF-8 text (byte {e.start} is "
                    f"{e.object[e.start]:#04x})")
    except MemoryError:
        return fail("out of memory: the input asks for more than this machine has; ask for "
                    "fewer points, samples or figures")
    except RecursionError:
        return fail("the input is nested too deeply to read")
    except Exception as e:  # a bug of kinverify's, not the user's: still one line, no traceback
        click.echo(f"kinverify: internal error: {type(e).__name__}: {' '.join(str(e).split())} "
                   "(a bug: please report it with the command line)", err=True)
        return 3
    return 0
