"""Figures encoded on two cores give the bytes one core gives (issue 14, item 4)."""

from __future__ import annotations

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


def test_a_failing_encoder_process_leaves_its_share_to_this_one(monkeypatch):
    def dies(names):
        raise MemoryError("the child ran out of memory")

    monkeypatch.setattr(_save, "_encode_pending", dies)
    assert _save.encode_figures(_figures(3)) == _serial(_figures(3))


def test_one_figure_or_one_core_encodes_here(monkeypatch):
    monkeypatch.setattr(_save.os, "sched_getaffinity", lambda _pid: {0})
    assert _save.encode_figures(_figures(2)) == _serial(_figures(2))
    with pytest.raises(KeyError):
        _save._encode_pending(["not pending"])
