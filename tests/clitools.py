"""Running the CLI in-process in tests: exit code, stdout, stderr."""

from __future__ import annotations

import json
from typing import Any

from kinverify.cli import main


def run(capsys: Any, *args: object) -> tuple[int, str, str]:
    """Run ``kinverify ARGS``; return (exit code, stdout, stderr)."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys: Any, *args: object) -> Any:
    """Run ``kinverify ARGS --json``, insist on exit code 0, return the parsed document."""
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    return json.loads(out)
