"""The README's Python blocks run as written and print what they say (issue 22, item 8).

Every ```python block of README.md runs in a fresh namespace, in a temporary folder holding a
copy of ``examples/``, statement by statement. Where a statement's comment states its value,
the value is checked:

- a comment that starts with a value (``# [[50, 261.4214], [50, 205.9034]] mm, [True, True]``,
  ``# C (224.9853, 175.3556) mm``, ``# ('L2', 'R1', 'e2_offset')``): its numbers, texts and
  booleans, in order, up to the first word that is not a unit, are those of the value
  flattened in order (each number to the digits written: 0.5 in the last one; ``9109.1...``
  cut off there; a lone ``...`` ends the comparison);
- comment lines after a statement that start with ``# <`` and end with ``>``: the value's
  ``repr``, line for line.

A comment that starts with words is prose, and only runs.
"""

from __future__ import annotations

import ast
import io
import math
import re
import shutil
import subprocess
import sys
import tokenize
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

_BLOCK = re.compile(r"^```python\n(.*?)^```$", re.S | re.M)
_TOKEN = re.compile(r"""
    (?P<space>[\s,\[\](){}]+)
  | (?P<text>'[^']*'|"[^"]*")
  | (?P<number>-?\d+(?:\.(?P<decimals>\d+))?(?:e(?P<exp>[-+]?\d+))?(?P<cut>\.\.\.)?)(?![\w.])
  | (?P<const>True|False|None)\b
  | (?P<more>\.\.\.)
  | (?P<unit>(?:mm/rad|mm/s|mm\^2|mm²|mm|deg|rad|counts?|%)(?![\w/]))
  | (?P<label>^[A-Z](?=\s+[\[(]))
""", re.X)


def readme_blocks() -> list[str]:
    """Every ```python block of the README, in order."""
    return _BLOCK.findall(README.read_text(encoding="utf-8"))


def expected_tokens(comment: str) -> list[Any] | None:
    """The value a comment states (its tokens), or None when the comment is prose."""
    out: list[Any] = []
    pos = 0
    text = comment.lstrip("#").strip()
    while pos < len(text):
        t = _TOKEN.match(text, pos)
        if t is None:
            break
        pos = t.end()
        if t["text"]:
            out.append(t["text"][1:-1])
        elif t["number"]:
            out.append(("number", t["number"].removesuffix("..."), t["decimals"] or "",
                        int(t["exp"] or 0), bool(t["cut"])))
        elif t["const"]:
            out.append({"True": True, "False": False, "None": None}[t["const"]])
        elif t["more"]:
            out.append(Ellipsis)
            break
    return out or None


def flattened(value: Any) -> list[Any]:
    """A value's numbers, texts and booleans in order (arrays and frames row by row)."""
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return [x for item in value for x in flattened(item)]
    if isinstance(value, bool | str | int | float) or value is None:
        return [value]
    raise TypeError(f"a value comment describes a {type(value).__name__}: not comparable")


def matches(expected: Any, got: Any) -> bool:
    if isinstance(expected, tuple):   # a number as written
        _, written, decimals, exp, cut = expected
        if isinstance(got, bool) or not isinstance(got, int | float):
            return False
        unit = 10.0 ** (exp - len(decimals))
        mantissa = float(written)
        if cut:   # digits cut off: the value starts with these
            return math.floor(abs(float(got)) / unit * (1 + 1e-12)) == round(
                abs(mantissa) / unit) and math.copysign(1, got) == math.copysign(1, mantissa)
        return abs(float(got) - mantissa) <= 0.5 * unit * (1 + 1e-9) + 1e-300
    return type(expected) is type(got) and expected == got


def check_value(expected: list[Any], value: Any, where: str) -> None:
    got = flattened(value)
    for k, e in enumerate(expected):
        if e is Ellipsis:
            return
        assert k < len(got), f"{where}: the comment states {len(expected)} values, got {got}"
        assert matches(e, got[k]), f"{where}: value {k + 1} is {got[k]!r}, the comment says " \
                                   f"{e[1] if isinstance(e, tuple) else e!r} (all: {got})"


def comments(source: str) -> dict[int, str]:
    """Line number (1-based) -> the comment on it."""
    return {tok.start[0]: tok.string
            for tok in tokenize.generate_tokens(io.StringIO(source).readline)
            if tok.type == tokenize.COMMENT}


def repr_after(lines: list[str], end: int) -> str | None:
    """The ``# <...>`` repr written on the comment lines after line ``end`` (1-based)."""
    if end >= len(lines) or not lines[end].startswith("# <"):
        return None
    shown = []
    for line in lines[end:]:
        assert line.startswith("#"), f"a repr's comment lines end with '>': {line!r}"
        shown.append(line[2:])
        if line.endswith(">"):
            return "\n".join(shown)
    raise AssertionError(f"a repr's comment lines end with '>' (after line {end})")


def run_block(source: str, number: int) -> int:
    """Run one block statement by statement; return how many values it checked."""
    namespace: dict[str, Any] = {"__name__": f"readme_block_{number}"}
    notes = comments(source)
    lines = source.splitlines()
    checked = 0
    for stmt in ast.parse(source).body:
        end = stmt.end_lineno or stmt.lineno
        where = f"block {number}, line {end}: {lines[end - 1].strip()}"
        stated = expected_tokens(notes[end]) if end in notes else None
        shown = repr_after(lines, end)
        if isinstance(stmt, ast.Expr):
            value = eval(compile(ast.Expression(stmt.value), where, "eval"), namespace)
        else:
            exec(compile(ast.Module([stmt], []), where, "exec"), namespace)
            if stated is None and shown is None:
                continue
            assert isinstance(stmt, ast.Assign) and len(stmt.targets) == 1, \
                f"{where}: a value comment on a statement without a value"
            value = eval(ast.unparse(stmt.targets[0]), namespace)   # what it assigned
        if stated is not None:
            check_value(stated, value, where)
            checked += 1
        if shown is not None:
            assert repr(value) == shown, f"{where}: the repr is\n{value!r}\nnot\n{shown}"
            checked += 1
    return checked


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A temporary folder with a copy of examples/, as the current directory; the backend's
    settings as they were afterwards (a block changes them)."""
    from kinverify import backend

    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    before = backend.settings()
    yield tmp_path
    backend.use(before.backend, threads=before.threads)


def test_the_readme_has_its_library_blocks():
    blocks = readme_blocks()
    text = README.read_text(encoding="utf-8")
    library = text[text.index("\n## Library\n"):]
    library = library[:library.index("\n## ", 1)]
    assert len(blocks) >= 4 and len(_BLOCK.findall(library)) >= 4
    assert "kv.verify(" in library and ".to_frame()" in library


@pytest.mark.parametrize("number", range(len(readme_blocks())))
def test_a_readme_block_runs_and_prints_what_it_says(workdir, number):
    checked = run_block(readme_blocks()[number], number + 1)
    assert checked >= 2, f"block {number + 1} states fewer than two values it is checked by"


# ------------------------------------------------------------------ the checker itself
def test_the_checker_reads_what_a_comment_states():
    assert expected_tokens("# [[50, 261.4214], [50, 205.9034]] mm, [True, True]") == [
        ("number", "50", "", 0, False), ("number", "261.4214", "4214", 0, False),
        ("number", "50", "", 0, False), ("number", "205.9034", "9034", 0, False), True, True]
    assert expected_tokens("# C (224.9853, 175.3556) mm, device frame")[1][1] == "175.3556"
    assert expected_tokens("# (2, 2, 10): d(x, y)/d(a1x ... q2_offset)") == [
        ("number", "2", "", 0, False), ("number", "2", "", 0, False),
        ("number", "10", "", 0, False)]
    assert expected_tokens("# ('R', 'L', 'L2', ...)") == ["R", "L", "L2", Ellipsis]
    assert expected_tokens("# (9109.1..., 2.2...) mm^2: the polygon's")[0][4] is True
    for prose in ("# the inputs again", "# d(x, z)/d(E1, E2), shape (..., 2, 2)",
                  "# in blocks of 10^6", "# Settings(backend='auto', threads=2)"):
        assert expected_tokens(prose) is None, prose


def test_the_checker_fails_a_wrong_value():
    check_value(expected_tokens("# [1.23, 4.5] mm"), np.array([1.2349, 4.46]), "ok")
    check_value(expected_tokens("# (9109.1..., 2.2...)"), (9109.19, 2.29), "ok")
    check_value(expected_tokens("# [-0.01647, 3.7e-12]"), [-0.016474, 3.74e-12], "ok")
    for comment, value in (("# [1.23, 4.5] mm", [1.236, 4.5]), ("# [1.23]", [True]),
                           ("# (9109.1...)", (9109.2,)), ("# ('a', 'b')", ("a", "c")),
                           ("# [3.7e-12]", [3.8e-12]), ("# [1, 2, 3]", [1, 2]),
                           ("# 'not decided'", "conforms"), ("# [True]", [1])):
        with pytest.raises(AssertionError):
            check_value(expected_tokens(comment), value, comment)


def test_a_wrong_repr_in_a_block_fails():
    with pytest.raises(AssertionError, match="the repr is"):
        run_block("x = [1, 2]\nx\n# <list>\n", 0)
    assert run_block("x = [1, 2]\nx    # [1, 2]\n", 0) == 1


def test_import_kinverify_imports_no_heavy_library_and_no_job():
    """The jobs and the loaders are at the top, and `import kinverify` imports none of them,
    nor what they use."""
    code = ("import sys, kinverify as kv\n"
            "heavy = ('scipy', 'statsmodels', 'matplotlib', 'pandas', 'kinverify.jobs', "
            "'kinverify.loaders', 'kinverify.uncertainty', 'kinverify.verification')\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n"
            "print(all(n in dir(kv) for n in ('analyze', 'verify', 'calibrate', 'uncertainty', "
            "'load_measurements', 'load_gauge_study', 'example_path')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout.split("\n")
    assert out[:2] == ["[]", "True"]
