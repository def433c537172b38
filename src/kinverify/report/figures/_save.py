"""Writing figures: atomic, and the same bytes for the same figure (no dates, fixed SVG ids);
many figures encoded on two cores.

:func:`encode_figures` gives every figure's PNG and SVG. Where the system can fork (Linux) and
there are two cores or more, a forked process encodes every other figure while this one
encodes the rest: the child inherits the figures as they are drawn, so its bytes are the ones
this process would write. If the child cannot be started or fails, this process encodes its
share too.
"""

from __future__ import annotations

import io
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib as mpl
from matplotlib.figure import Figure

from ..._io import atomic_write_bytes

__all__ = ["encode_figures", "figure_bytes", "save_figure"]

#: The figures a forked encoder is to encode (set just before it is forked).
_PENDING: dict[str, Figure] = {}


def figure_bytes(fig: Figure, fmt: str, *, dpi: int = 110) -> bytes:
    """The figure encoded as ``png`` or ``svg``, reproducibly."""
    buf = io.BytesIO()
    metadata = {"Software": None} if fmt == "png" else {"Date": None, "Creator": None}
    with mpl.rc_context({"svg.hashsalt": "kinverify", "svg.fonttype": "none"}):
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
    return buf.getvalue()


def save_figure(fig: Figure, path: str | Path, *, dpi: int = 110) -> Path:
    """Write a figure as PNG or SVG (by the file's suffix), atomically."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    return atomic_write_bytes(path, figure_bytes(fig, fmt, dpi=dpi))


def _png_and_svg(fig: Figure) -> tuple[bytes, bytes]:
    png = figure_bytes(fig, "png")
    fig.set_layout_engine("none")   # the layout the PNG found serves the SVG: found once
    return png, figure_bytes(fig, "svg")


def _encode_pending(names: list[str]) -> dict[str, tuple[bytes, bytes]]:
    return {name: _png_and_svg(_PENDING[name]) for name in names}


def _die_with_parent(parent: int) -> None:
    """The encoding child's start: ignore Ctrl-C (the parent answers it), and ask Linux to kill
    it when its parent dies (a killed verify must not leave a process waiting forever for work
    that never comes); elsewhere, or if the parent is already gone, nothing more than a
    check."""
    import signal

    # Ctrl-C reaches the whole process group: the parent says the one line, the child is
    # quiet (no KeyboardInterrupt traceback of its own) and dies with the parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):   # not Linux: the pool's own shutdown stands
        pass
    if os.getppid() != parent:   # the parent died before the request took effect
        os._exit(1)


def encode_figures(figures: dict[str, Figure]) -> dict[str, tuple[bytes, bytes]]:
    """Each figure's (PNG, SVG) bytes, by name, in the order given."""
    names = list(figures)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    if len(names) < 2 or cores < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return {name: _png_and_svg(figures[name]) for name in names}
    theirs, mine = names[1::2], names[0::2]
    _PENDING.clear()
    _PENDING.update({name: figures[name] for name in theirs})
    done: dict[str, tuple[bytes, bytes]] = {}
    try:
        with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_die_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            child = pool.submit(_encode_pending, theirs)
            done.update({name: _png_and_svg(figures[name]) for name in mine})
            try:
                done.update(child.result())
            except Exception:   # the child died (killed, out of memory): its share here
                done.update({name: _png_and_svg(figures[name]) for name in theirs})
    except OSError:             # no process could be started: encode everything here
        done.update({name: _png_and_svg(figures[name]) for name in names if name not in done})
    finally:
        _PENDING.clear()
    return {name: done[name] for name in names}
