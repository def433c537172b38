"""Which backend evaluates large batches of kinematics: compiled loops or numpy.

Two backends evaluate the same closed-form kernels (:mod:`kinverify.joint_cutter._kernels`):

- ``numpy``: array expressions in cache-sized blocks; always there, and the reference.
- ``numba``: the kernels compiled to one loop over the points, split over the machine's
  cores (threads that release the GIL). Same operations in the same order, no fast-math:
  the results are the numpy backend's to the last bit.

``auto`` (the default) takes the compiled loops for batches of :data:`COMPILED_FROM` points
or more when numba imports, and numpy otherwise, so that a command on a few points never
pays numba's start-up (importing it and loading the cached machine code: about 0.3-0.6 s
once per process; compiling, the very first time on a machine, about 1-2 s, then cached on
disk under :func:`cache_folder`). ``numba`` uses the compiled loops for every batch.

The choice is made by :func:`use`, or before the first call by the environment variables
``KINVERIFY_BACKEND`` (``auto``, ``numpy``, ``numba``) and ``KINVERIFY_THREADS`` (a positive
integer; default: the cores this process may run on).
"""

from __future__ import annotations

import dataclasses
import importlib
import itertools
import os
import re
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from types import ModuleType
from typing import Any, Literal

from .errors import InvalidInputError

__all__ = ["BACKENDS", "COMPILED_FROM", "Settings", "cache_folder", "compiled", "settings",
           "split_over_threads", "use"]

Backend = Literal["auto", "numpy", "numba"]
BACKENDS: tuple[Backend, ...] = ("auto", "numpy", "numba")

#: Batches of this many points or more take the compiled loops under ``auto``.
COMPILED_FROM = 32_768

#: Batches smaller than this many points per thread run on one thread (a hand-off costs
#: tens of microseconds; a compiled point a few nanoseconds).
_PER_THREAD = 131_072

_MAX_THREADS = 1024


@dataclasses.dataclass(frozen=True)
class Settings:
    """The backend in use: its name and the number of threads of the compiled loops."""

    backend: Backend
    threads: int


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _checked(backend: object, threads: object, names: tuple[str, str]) -> Settings:
    """The settings, checked; ``names``: how the two are called in messages."""
    if backend not in BACKENDS:
        raise InvalidInputError(f"{names[0]} must be one of {', '.join(BACKENDS)}, got "
                                f"{backend!r}", name="backend")
    if isinstance(threads, str):   # from the environment: ASCII digits only
        if not re.fullmatch(r"\+?[0-9]{1,5}", threads):
            shown = threads if len(threads) <= 20 else threads[:20] + "..."
            raise InvalidInputError(f"{names[1]} must be a whole number from 1 to "
                                    f"{_MAX_THREADS}, got {shown!r}", name="threads")
        threads = int(threads)
    if isinstance(threads, bool) or not isinstance(threads, int) or not \
            1 <= threads <= _MAX_THREADS:
        raise InvalidInputError(f"{names[1]} must be a whole number from 1 to {_MAX_THREADS}, "
                                f"got {threads!r}", name="threads")
    return Settings(backend, threads)


_settings: Settings | None = None
_pool: ThreadPoolExecutor | None = None
_compiled: dict[str, ModuleType | None] = {}


def settings() -> Settings:
    """The backend in use (read from the environment on first use).

    Raises
    ------
    InvalidInputError
        ``KINVERIFY_BACKEND`` or ``KINVERIFY_THREADS`` holds something else than allowed.
    """
    global _settings
    if _settings is None:
        given = os.environ.get("KINVERIFY_BACKEND", "auto")
        if given.strip().lower() not in BACKENDS:   # said as it was set
            shown = given if len(given) <= 20 else given[:20] + "..."
            raise InvalidInputError("the environment variable KINVERIFY_BACKEND must be one of "
                                    f"{', '.join(BACKENDS)}, got {shown!r}", name="backend")
        _settings = _checked(given.strip().lower(),
                             os.environ.get("KINVERIFY_THREADS", str(_cores())).strip(),
                             ("the environment variable KINVERIFY_BACKEND",
                              "the environment variable KINVERIFY_THREADS"))
    return _settings


def use(backend: Backend = "auto", *, threads: int | None = None) -> Settings:
    """Choose the backend for the rest of this process (whatever the environment says);
    returns the new settings.

    Parameters
    ----------
    backend : {"auto", "numpy", "numba"}
        See the module's description. ``numba`` without numba installed raises on the first
        batch that needs it.
    threads : int, optional
        Threads of the compiled loops (1 to 1024); default: the cores this process may use.

    Raises
    ------
    InvalidInputError
        An unknown backend or a thread count out of range.
    """
    global _settings, _pool
    chosen = _checked(backend, _cores() if threads is None else threads, ("backend", "threads"))
    if _pool is not None and (_settings is None or chosen.threads != _settings.threads):
        _pool.shutdown()
        _pool = None
    _settings = chosen
    return chosen


def cache_folder() -> Path:
    """Where the compiled loops' machine code is cached between processes.

    ``$XDG_CACHE_HOME/kinverify/numba`` (``~/.cache`` without it), in a subfolder named for
    the kernels' source, so that an edited kernel is never run from a stale cache. Where it
    cannot be written, numba's own places are used (the package's ``__pycache__``, then
    numba's user-wide folder).
    """
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "kinverify" / "numba"


def compiled(module: str, n: int) -> ModuleType | None:
    """The compiled kernels' module (e.g. ``kinverify.joint_cutter._compiled``) for a batch of
    ``n`` points, or None when the settings or the batch size choose numpy.

    Raises
    ------
    InvalidInputError
        The backend ``numba`` was chosen and numba cannot be imported.
    """
    chosen = settings().backend
    if chosen == "numpy" or (chosen == "auto" and n < COMPILED_FROM):
        return None
    if module not in _compiled:
        try:
            _compiled[module] = importlib.import_module(module)
        except ImportError as exc:
            _compiled[module] = None
            missing = str(exc)
        else:
            missing = ""
        if missing and chosen == "numba":
            del _compiled[module]
            raise InvalidInputError(f"the backend 'numba' needs numba, which does not import "
                                    f"here ({missing}); install it (pip install numba) or "
                                    f"choose the backend 'numpy'", name="backend")
    return _compiled[module]


def split_over_threads(loop: Callable[..., Any], n: int, *arrays: Any) -> None:
    """Run ``loop(*chunks)`` over the first axis of ``arrays`` (each of length ``n``), in as
    many contiguous chunks as threads are set and the size is worth, one chunk per thread.

    ``loop`` must release the GIL (numba's ``nogil``) and write only its own chunk.
    """
    global _pool
    parts = max(1, min(settings().threads, n // _PER_THREAD))
    if parts == 1:
        loop(*arrays)
        return
    if _pool is None:
        _pool = ThreadPoolExecutor(max_workers=settings().threads,
                                   thread_name_prefix="kinverify-kernel")
    bounds = [n * i // parts for i in range(parts + 1)]
    futures = [_pool.submit(loop, *(a[lo:hi] for a in arrays))
               for lo, hi in itertools.pairwise(bounds[1:])]
    loop(*(a[:bounds[1]] for a in arrays))
    for future in futures:
        future.result()
