"""Shared parts of the command line: the group, common options, output and errors.

Every command prints human-readable tables (Rich) or, with ``--json``, one JSON document on
stdout. Bad input of any kind ends in one line on stderr, ``kinverify: error: ...``, and exit
code 2, never a traceback.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import click
from rich.console import Console

from .. import __version__
from ..errors import KinverifyError
from ..geometry import DeviceGeometry

__all__ = [
    "Pair",
    "Triple",
    "cli",
    "console",
    "device_note",
    "device_option",
    "emit_json",
    "json_option",
    "main",
]

# Tables keep their shape when piped: 120 columns unless a terminal says otherwise.
console = Console(highlight=False, width=None if sys.stdout.isatty() else 120)

device_option = click.option(
    "--device", "device_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="Device file (TOML). Default: the illustrative geometry that ships inside.")
json_option = click.option("--json", "as_json", is_flag=True,
                           help="Print one JSON document instead of tables.")


def emit_json(doc: dict[str, Any]) -> None:
    click.echo(json.dumps(doc, indent=2, allow_nan=False))


def device_note(g: DeviceGeometry, device_file: Path | None) -> str:
    return f"device: {g.name}" + (f" ({device_file})" if device_file else " (built-in)")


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
        return nums  # type: ignore[return-value]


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
        return nums  # type: ignore[return-value]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="kinverify")
def cli() -> None:
    """Kinematics and kinematics verification of the joint-cutting device.

    Millimetres and degrees at this interface; frames: device (O-XZ) and home
    (origin at C in the home posture). See docs/conventions.md.
    """



def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; map every bad input to one line on stderr and exit code 2."""
    from . import kinematics, metrology, motion, statistics, verify  # noqa: F401 - registers

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        cli.main(args=args, prog_name="kinverify", standalone_mode=False)
    except click.exceptions.Exit as e:
        return int(e.exit_code)
    except click.exceptions.Abort:
        return _fail("aborted")
    except click.UsageError as e:
        hint = f" (try 'kinverify {e.ctx.info_name} --help')" if e.ctx and e.ctx.parent else ""
        return _fail(f"{e.format_message()}{hint}")
    except click.ClickException as e:
        return _fail(e.format_message())
    except KinverifyError as e:
        return _fail(str(e))
    return 0


def _fail(message: str) -> int:
    click.echo(f"kinverify: error: {' '.join(message.split())}", err=True)
    return 2
