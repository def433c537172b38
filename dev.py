#!/usr/bin/env python3
"""Developer entry point; needs only Python 3.11+ on the machine.

    python3 dev.py verify [ARGS]   run `kinverify verify` (the main job) on the embedded example
    python3 dev.py test [ARGS]     run the test suite (pytest ARGS)
    python3 dev.py lint            run ruff and the type checker (mypy)
    python3 dev.py bench           print the score: every performance goal in one table
                                   (bench/score.py; by hand, never in CI)
    python3 dev.py bench --all     the score, then every other benchmark in bench/
    python3 dev.py bench --start   only the score's everyday commands (--help, a warm verify)
    python3 dev.py kinverify ARGS  run any kinverify command

Each creates `.venv` beside this file on first use and installs the package into it
(editable, with the test extras), again whenever pyproject.toml changes.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
STAMP = VENV / ".kinverify-installed"
#: pip's note that a configured package location (a folder of this machine) is missing.
_UNACTIONABLE = re.compile(r"WARNING: Location '.*' is ignored: it is neither a file nor a "
                           r"directory\.")


def _ensure_env() -> None:
    if sys.version_info < (3, 11):  # noqa: UP036 - dev.py runs under any python3 first
        sys.exit(f"dev.py: error: Python >= 3.11 needed, this is {sys.version.split()[0]}")
    wanted = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if STAMP.exists() and STAMP.read_text() == wanted and (BIN / "kinverify").exists():
        return
    if not (BIN / "python").exists():
        print("dev.py: creating .venv", file=sys.stderr)
        venv.EnvBuilder(with_pip=True, clear=False).create(VENV)
    print("dev.py: installing kinverify and its test tools into .venv (the first time takes "
          "2 to 4 minutes; later runs skip it)", file=sys.stderr, flush=True)
    # pip's progress on a terminal, its summary alone when piped (CI); its notes about this
    # machine's package index folders that do not exist are dropped: nobody can act on them
    quiet = [] if sys.stderr.isatty() else ["-q"]
    pip = [str(BIN / "python"), "-m", "pip", "--disable-pip-version-check", *quiet]
    proc = subprocess.Popen([*pip, "install", "-e", f"{ROOT}[test]"], stderr=subprocess.PIPE,
                            text=True, errors="replace")
    assert proc.stderr is not None
    for line in proc.stderr:
        if not _UNACTIONABLE.match(line):
            sys.stderr.write(line)
    if proc.wait():
        sys.exit(f"dev.py: error: pip could not install kinverify (exit {proc.returncode}: "
                 "its message is above)")
    STAMP.write_text(wanted)


def _run(cmd: list[str]) -> int:
    return subprocess.call(cmd, cwd=ROOT)


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    what, rest = argv[0], argv[1:]
    _ensure_env()
    if what == "verify":
        return _run([str(BIN / "kinverify"), "verify", *rest])
    if what == "kinverify":
        return _run([str(BIN / "kinverify"), *rest])
    if what == "test":
        return _run([str(BIN / "python"), "-m", "pytest", *rest])
    if what == "lint":
        return (_run([str(BIN / "ruff"), "check", ".", *rest])
                or _run([str(BIN / "python"), "-m", "mypy"]))
    if what == "bench":
        start = ["--start"] if rest == ["--start"] else []
        code = _run([str(BIN / "python"), str(ROOT / "bench" / "score.py"), *start])
        if code or rest != ["--all"]:
            return code
        for script in sorted((ROOT / "bench").glob("bench_*.py")):
            print(f"== {script.name}", flush=True)
            code = _run([str(BIN / "python"), str(script)])
            if code:
                return code
        return 0
    print(f"dev.py: error: unknown command '{what}' (verify, test, lint, bench, kinverify)",
          file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
