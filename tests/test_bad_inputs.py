"""The catalogue of bad inputs (tests/bad_inputs.toml): every case ends as it says, and no
case ever ends in a traceback, a warning, a half-written output or more than one error line
(issue 13, item 10).

Each case names the command line (``args``), the files it needs (``[case.files.NAME]``, made in
a fresh folder: see :func:`make_file`), the exit code (``exit``) and a fragment of the message
(``message``, in stderr for a refusal, in stdout for a run that completes). ``before`` is a
command line run first (to make an input, e.g. setpoints to simulate). ``absent`` lists
outputs that must not exist afterwards (nothing half-written); ``skip_root`` marks a case that
file permissions decide, which the superuser bypasses.
"""

from __future__ import annotations

import os
import shutil
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from clitools import run
from kinverify import backend
from kinverify.examples import example_path

CATALOGUE = Path(__file__).with_name("bad_inputs.toml")
REPO = Path(__file__).resolve().parents[1]
CASES: list[dict[str, Any]] = tomllib.loads(CATALOGUE.read_text("utf-8"))["case"]


def _source(spec: str) -> str:
    if spec.startswith("data:"):
        return example_path(spec[5:]).read_text("utf-8")
    return (REPO / spec).read_text("utf-8")


def make_file(folder: Path, name: str, spec: dict[str, Any]) -> Path:
    """One input file (or folder, FIFO) as the catalogue describes it.

    Keys: ``path`` (its name, default NAME), and one of ``text`` (literal), ``copy``
    (``data:FILE`` of the package, or a repository path) with ``replace`` ([[old, new], ...],
    every occurrence), ``append``, ``prefix`` and ``repeat`` (``[text, times]`` inserted
    between prefix and append); ``encoding`` (default utf-8); ``random_bytes`` (N, seeded);
    ``fifo``, ``folder``, ``readonly_folder`` (true); ``missing`` (true: never created).
    """
    path = folder / spec.get("path", name)
    path.parent.mkdir(parents=True, exist_ok=True)
    if spec.get("missing"):
        return path
    if spec.get("fifo"):
        os.mkfifo(path)
        return path
    if spec.get("folder") or spec.get("readonly_folder"):
        path.mkdir(exist_ok=True)
        if spec.get("readonly_folder"):
            path.chmod(0o555)
        return path
    if "random_bytes" in spec:
        path.write_bytes(np.random.default_rng(0).integers(0, 256, spec["random_bytes"],
                                                         dtype=np.uint8).tobytes())
        return path
    text = spec["text"] if "text" in spec else _source(spec["copy"]) if "copy" in spec else ""
    for old, new in spec.get("replace", []):
        assert old in text, f"{name}: {old!r} is not in the source"
        text = text.replace(old, new)
    if "repeat" in spec:
        piece, times = spec["repeat"]
        text = spec.get("prefix", "") + piece * times + text
    else:
        text = spec.get("prefix", "") + text
    text += spec.get("append", "")
    path.write_bytes(text.encode(spec.get("encoding", "utf-8")))
    return path


def test_the_catalogue_is_large_and_unambiguous():
    ids = [c["id"] for c in CASES]
    assert len(ids) >= 100 and len(set(ids)) == len(ids)
    assert all(isinstance(c["exit"], int) and c["message"] for c in CASES)


@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_bad_input(case, tmp_path, monkeypatch, capsys):
    if case.get("skip_root") and os.geteuid() == 0:
        pytest.skip("file permissions do not bind the superuser")
    monkeypatch.chdir(tmp_path)
    for key, value in case.get("env", {}).items():   # read again: the settings are per process
        monkeypatch.setenv(key, value)
        monkeypatch.setattr(backend, "_settings", None)
    paths = {name: make_file(tmp_path, name, spec)
             for name, spec in case.get("files", {}).items()}
    subst = {"tmp": str(tmp_path), "repo": str(REPO)} | {k: str(v) for k, v in paths.items()}
    if "before" in case:   # a command that makes an input (its output checked elsewhere)
        assert run(capsys, *[a.format(**subst) for a in case["before"]])[0] == 0
    args = [a.format(**subst) for a in case["args"]]
    try:
        code, out, err = run(capsys, *args)
    finally:
        for p in paths.values():
            if p.is_dir():
                p.chmod(0o755)
    assert "Traceback" not in out + err and "Warning" not in err, err
    assert code == case["exit"], f"exit {code}: {err or out}"
    if code == 2:
        assert err.startswith("kinverify: error: ") and err.count("\n") == 1, err
        assert case["message"] in err, err
    else:
        assert case["message"] in out, out
    for absent in case.get("absent", []):
        gone = Path(absent.format(**subst))
        assert not gone.exists() or (gone.is_dir() and not any(gone.iterdir())), gone
    leftovers = [p.name for p in tmp_path.iterdir()
                 if ".tmp" in p.name or "kinverify-new" in p.name]
    assert not leftovers, leftovers
    shutil.rmtree(tmp_path / "kinverify-report", ignore_errors=True)
