"""Atomic writes replace regular files only: a device, a FIFO or a folder at the path is
refused, and left as it was."""

from __future__ import annotations

import os
import stat

import pytest

from clitools import run
from kinverify._io import atomic_write_text
from kinverify.errors import WriteError


def test_a_regular_file_is_replaced_whole(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    atomic_write_text(path, "new")
    assert path.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_dev_null_a_fifo_and_a_folder_are_refused_and_kept(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for path, why in (("/dev/null", "not a regular file"), (fifo, "not a regular file"),
                      (tmp_path, "a folder"), ("", "empty path")):
        with pytest.raises(WriteError, match=why):
            atomic_write_text(path, "x")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)      # still the device
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_the_cli_refuses_dev_null_in_one_line(capsys, tmp_path):
    db = tmp_path / "s.db"
    run(capsys, "campaign", "new", "--db", db, "--design", "factorial", "--replicates", "2")
    code, _, err = run(capsys, "campaign", "export", "--db", db, "--campaign", "1", "--out",
                       "/dev/null", "--force")
    assert code == 2 and "not a regular file" in err and err.count("\n") == 1
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
