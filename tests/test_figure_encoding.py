"""Figures encoded on two cores give the bytes one core gives (issue 14, item 4)."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from matplotlib.figure import Figure

from kinverify.report.figures import _save


def _figures(n: int) -> dict[str, Figure]:
    out = {}
    for k in range(n):
        fig = Figure(figsize=(3, 2), layout="constrained")
        ax = fig.add_subplot()
        ax.plot(np.arange(10.0), np.arange(10.0) ** (1 + k / 5), label=f"figure {k}")
        ax.set_title(f"figure {k}")
        out[f"f{k}"] = fig
    return out


def _serial(figures: dict[str, Figure]) -> dict[str, tuple[bytes, bytes]]:
    return {name: _save._png_and_svg(fig) for name, fig in figures.items()}


def test_two_processes_write_the_bytes_of_one():
    parallel = _save.encode_figures(_figures(5))
    assert list(parallel) == [f"f{k}" for k in range(5)]
    assert parallel == _serial(_figures(5))
    assert all(png.startswith(b"\x89PNG") and b"<svg" in svg for png, svg in parallel.values())


def _wait_for(state, what: str) -> None:
    """Wait until ``state()`` holds (a state, not a delay: up to a minute on a busy machine)."""
    deadline = time.monotonic() + 60
    while not state():
        assert time.monotonic() < deadline, f"never came: {what}"
        time.sleep(0.01)


_TWO_CORES = pytest.mark.skipif(len(getattr(os, "sched_getaffinity", lambda _p: ())(0)) < 2,
                                reason="one core: every figure is encoded here")


@_TWO_CORES
def test_an_encoder_process_that_dies_leaves_what_it_took_to_this_one(monkeypatch, tmp_path):
    """The child takes a figure and dies (killed, out of memory): this process encodes that
    figure too, and every other."""
    parent, took = os.getpid(), tmp_path / "the child took a figure"
    encode = _save._png_and_svg

    def dies_in_the_child(fig):
        if os.getpid() != parent:
            took.write_text("")
            os._exit(1)
        _wait_for(took.exists, took.name)
        return encode(fig)

    monkeypatch.setattr(_save, "_png_and_svg", dies_in_the_child)
    assert _save.encode_figures(_figures(3)) == _serial(_figures(3))
    assert took.exists()


@_TWO_CORES
def test_each_process_takes_the_next_figure_left_and_draws_it(tmp_path):
    """Figures given as functions are drawn by the process that encodes them; while one
    process is held up by one figure, the other takes every other figure (a fixed split would
    leave it half of them)."""
    n = 6

    def maker(k):
        def draw():
            (tmp_path / f"{k}.{os.getpid()}").write_text("")
            if k == 0:   # held up until the other process has drawn all the others
                _wait_for(lambda: len([p for p in tmp_path.iterdir()
                                       if p.suffix != f".{os.getpid()}"]) == n - 1,
                          "the other process drawing the other figures")
            return _figures(n)[f"f{k}"]
        return draw

    assert _save.encode_figures({f"f{k}": maker(k) for k in range(n)}) == _serial(_figures(n))
    drawn_by = {int(p.stem): p.suffix for p in tmp_path.iterdir()}
    assert sorted(drawn_by) == list(range(n))   # each figure drawn once, by one process
    others = {drawn_by[k] for k in range(1, n)}
    assert len(others) == 1 and drawn_by[0] not in others


def test_one_figure_or_one_core_encodes_here(monkeypatch):
    monkeypatch.setattr(_save.os, "sched_getaffinity", lambda _pid: {0})
    assert _save.encode_figures(_figures(2)) == _serial(_figures(2))
    assert _save._PENDING == {}


@pytest.mark.parametrize("cores", [{0}, {0, 1}])
def test_other_work_is_done_here_once_while_the_figures_are_encoded(monkeypatch, cores):
    monkeypatch.setattr(_save.os, "sched_getaffinity", lambda _pid: cores)
    ran = []
    encoded = _save.encode_figures(_figures(3), meanwhile=lambda: ran.append(os.getpid()))
    assert ran == [os.getpid()]
    assert encoded == _serial(_figures(3))
