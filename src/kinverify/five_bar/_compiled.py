"""The five-bar's kernels compiled by numba: one loop over the points.

Imported by :func:`kinverify.backend.compiled` only when a batch takes the compiled backend.
The loop calls the very kernels of :mod:`~kinverify.five_bar.kinematics`
(``forward_checked``, ``inverse_checked``), made jitable, without fast-math; its sines,
cosines and arctangents are the C library's, which may differ from numpy's vectorised ones in
the last bit (a test holds the two backends to 1e-9 mm and 1e-9 rad). Machine code is cached
as the joint cutter's is (:mod:`kinverify.joint_cutter._compiled`), in a folder named for the
hash of this file and of ``kinematics.py``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba.extending import register_jitable
from numpy.typing import NDArray

from .. import backend
from . import kinematics as kin

__all__ = ["evaluate"]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

for _kernel in (kin._circle_point, kin._points, kin.forward_points, kin.inverse_angles,
                kin.in_stroke, kin.wrap, kin.forward_checked, kin.inverse_checked):
    register_jitable(_kernel)


def _source_hash() -> str:
    digest = hashlib.sha256(numba.__version__.encode())
    for name in ("kinematics.py", "_compiled.py"):
        digest.update((Path(__file__).parent / name).read_bytes())
    return digest.hexdigest()[:16]


_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy",
                            "fastmath": False}
_saved_cache_dir = numba.config.CACHE_DIR
numba.config.CACHE_DIR = str(backend.cache_folder() / _source_hash())
try:
    @numba.njit(**_OPTIONS)
    def _loop(forward: bool, values: Array, pairs: Array, working_mode: int,
              leg_modes: tuple[int, int], bounds: tuple[float, float, float, float],
              wrap_lo: tuple[float, float], out: Array,
              ok: Mask) -> None:  # pragma: no cover - compiled
        one = values.shape[0] == 1
        for i in range(pairs.shape[0]):
            r = values[0] if one else values[i]
            v = (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9])
            if forward:
                out[i, 0], out[i, 1], ok[i] = kin.forward_checked(
                    v, pairs[i, 0], pairs[i, 1], working_mode, leg_modes, bounds)
            else:
                out[i, 0], out[i, 1], ok[i] = kin.inverse_checked(
                    v, pairs[i, 0], pairs[i, 1], leg_modes, working_mode, bounds, wrap_lo)
finally:
    numba.config.CACHE_DIR = _saved_cache_dir


def evaluate(name: str, values: Array, pairs: Array, working_mode: int,
             leg_modes: tuple[int, int], bounds: tuple[float, float, float, float],
             wrap_lo: tuple[float, float], out: Array, ok: Mask) -> None:
    """``forward`` or ``inverse`` on C-contiguous ``pairs`` (n, 2) into ``out`` (n, 2) and
    ``ok`` (n,), with one parameter vector (``values`` (1, 10)) or one per point ((n, 10)),
    on every thread."""
    forward = name == "forward"
    one = values.shape[0] == 1
    wm, modes = int(working_mode), (int(leg_modes[0]), int(leg_modes[1]))
    bounds = tuple(float(b) for b in bounds)  # type: ignore[assignment]
    lo = (float(wrap_lo[0]), float(wrap_lo[1]))

    def chunk(p: Array, o: Array, g: Mask, v: Array) -> None:
        _loop(forward, v, p, wm, modes, bounds, lo, o, g)

    if one:
        backend.split_over_threads(lambda p, o, g: chunk(p, o, g, values), pairs.shape[0],
                                   pairs, out, ok)
    else:
        backend.split_over_threads(lambda p, o, g, v: chunk(p, o, g, v), pairs.shape[0],
                                   pairs, out, ok, values)
