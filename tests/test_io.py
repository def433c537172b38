"""Atomic writes replace regular files only: a device, a FIFO or a folder at the path is
refused, and left as it was. Inputs are regular files: what else a path names is found by
``os.stat`` alone, never by opening it."""

from __future__ import annotations

import errno
import os
import re
import socket
import stat

import pytest

from clitools import run
from kinverify._io import atomic_write_text, not_a_regular_file, read_input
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


def test_what_is_not_a_regular_file_is_named_without_opening_it(tmp_path):
    fifo, sock, plain = tmp_path / "pipe", tmp_path / "sock", tmp_path / "a.csv"
    os.mkfifo(fifo)   # no writer: opening it for reading would block this test
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(sock))
    plain.write_text("x\n")
    for path, kind in ((fifo, "it is a FIFO (a named pipe: opening it waits for a writer)"),
                       (sock, "it is a socket"), ("/dev/zero", "it is a character device")):
        problem = not_a_regular_file(path)
        assert isinstance(problem, OSError) and problem.errno == errno.EINVAL
        assert problem.strerror == f"not a regular file: {kind}"
        assert problem.filename == str(path)
        with pytest.raises(OSError, match=re.escape(f"not a regular file: {kind}")):
            read_input(path)   # refused before it opens anything
    assert isinstance(not_a_regular_file(tmp_path), IsADirectoryError)
    # a regular file, and what stat cannot see (the reader's open says why), pass
    assert not_a_regular_file(plain) is None and read_input(plain) == b"x\n"
    assert not_a_regular_file(tmp_path / "missing") is None
    with pytest.raises(FileNotFoundError):
        read_input(tmp_path / "missing")
