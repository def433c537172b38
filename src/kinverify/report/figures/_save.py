"""Writing figures: atomic, and the same bytes for the same figure (no dates, fixed SVG ids);
many figures drawn and encoded on two cores.

:func:`encode_figures` gives every figure's PNG and SVG. Where the system can fork (Linux) and
there are two cores or more, a forked process draws and encodes figures while this one does
the others: each process takes the next figure not yet taken, so that neither waits while the
other has several left (a figure is taken once: its number is read from a pipe that holds
every figure's number once). A figure given as a function is drawn by the process that
encodes it; a figure given drawn is inherited by the child as it is. Either way the child's
bytes are the ones this process would write. If the child cannot be started or fails, this
process encodes what the child took too.
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing
import os
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import TypeAlias

import matplotlib as mpl
from matplotlib.figure import Figure

from ..._io import atomic_write_bytes

__all__ = ["encode_figures", "figure_bytes", "save_figure"]

#: A figure, or a function that draws it.
FigureOrMaker: TypeAlias = Figure | Callable[[], Figure]

#: The figures the forked encoder may take, in order (set just before it is forked).
_PENDING: dict[str, FigureOrMaker] = {}

#: At most this many figures are shared between the two processes (one byte names one).
_SHARED_MAX = 256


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


def _png_and_svg(fig: FigureOrMaker) -> tuple[bytes, bytes]:
    if not isinstance(fig, Figure):
        fig = fig()
    png = figure_bytes(fig, "png")
    fig.set_layout_engine("none")   # the layout the PNG found serves the SVG: found once
    return png, figure_bytes(fig, "svg")


def _encode_taken(tokens: int) -> dict[str, tuple[bytes, bytes]]:
    """Encode the pending figures whose numbers this process reads from ``tokens`` (a pipe
    whose every byte is one figure's number; drained, it reads empty), until none is left."""
    names = list(_PENDING)
    done = {}
    while token := os.read(tokens, 1):
        done[names[token[0]]] = _png_and_svg(_PENDING[names[token[0]]])
    return done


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


def encode_figures(figures: Mapping[str, FigureOrMaker], *,
                   meanwhile: Callable[[], object] | None = None
                   ) -> dict[str, tuple[bytes, bytes]]:
    """Each figure's (PNG, SVG) bytes, by name, in the order given.

    Parameters
    ----------
    figures : mapping of str to Figure or callable
        Each figure, drawn or as a function of no argument that draws it (then the process
        that encodes it draws it: the drawing is shared between the cores too). Give the
        costliest first: each process takes the next one left.
    meanwhile : callable, optional
        Other work of this process's (its result is dropped), done once the child has started
        on the figures: the child then takes more of them.
    """
    names = list(figures)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    if (len(names) < 2 or len(names) > _SHARED_MAX or cores < 2
            or "fork" not in multiprocessing.get_all_start_methods()):
        if meanwhile is not None:
            meanwhile()
        return {name: _png_and_svg(figures[name]) for name in names}
    _PENDING.clear()
    _PENDING.update(figures)
    done: dict[str, tuple[bytes, bytes]] = {}
    tokens, writer = os.pipe()
    try:
        os.write(writer, bytes(range(len(names))))   # 256 bytes at most: the pipe holds them
        os.close(writer)   # before the fork: drained, the pipe reads empty in both processes
        try:
            with ProcessPoolExecutor(max_workers=1,
                                     mp_context=multiprocessing.get_context("fork"),
                                     initializer=_die_with_parent,
                                     initargs=(os.getpid(),)) as pool:
                child = pool.submit(_encode_taken, tokens)
                try:
                    if meanwhile is not None:
                        meanwhile()
                    done.update(_encode_taken(tokens))
                finally:   # an error or Ctrl-C here: the child stops after its figure
                    while os.read(tokens, 256):
                        pass
                # the child died (killed, out of memory): what it took is encoded here
                with contextlib.suppress(Exception):
                    done.update(child.result())
        except OSError:             # no process could be started: everything here
            pass
        done.update({name: _png_and_svg(figures[name]) for name in names if name not in done})
    finally:
        os.close(tokens)
        _PENDING.clear()
    return {name: done[name] for name in names}
