"""How a long job says how far it has got: a plain callable its caller passes in.

A job that may run for more than a second (a Monte Carlo of many trials, a streamed pass over
blocks, a calibration's validation folds, an optimal design's search, a servo simulation)
takes ``progress``, a :data:`Progress`: ``progress(done, total)``, called in the thread that
called the job, after each unit of work.

- ``done``: the units finished so far (trials, blocks, folds, scans, samples: the job's
  docstring says which), an int that never decreases;
- ``total``: the units the job expects to do, or None while it does not know (the adaptive
  Monte Carlo stops when it has converged); a job may revise it as it learns more (an
  exchange search that stops early), never below ``done``;
- the last call has ``done == total``: the job is done.

The library prints nothing about it: the command line draws a bar on a terminal
(:mod:`kinverify.cli._common`), a notebook or a service may do what it likes. A job that is
given no ``progress`` pays nothing for it.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["Progress", "Tally", "part"]

#: ``progress(done, total)``: see the module.
Progress = Callable[[int, int | None], None]


class Tally:
    """A count of units toward a total, told to a :data:`Progress` at every step.

    Parameters
    ----------
    progress : Progress or None
        Told ``(done, total)`` at each :meth:`add`; None: nothing is told.
    total : int or None
        The units expected (None: not known yet).
    """

    def __init__(self, progress: Progress | None, total: int | None) -> None:
        self.progress = progress
        self.total = total
        self.done = 0

    def add(self, units: int = 1) -> None:
        """``units`` more are done."""
        self.done += units
        if self.total is not None and self.done > self.total:
            self.total = self.done
        if self.progress is not None:
            self.progress(self.done, self.total)

    def expect(self, total: int | None) -> None:
        """Revise the total (never below what is done); told at the next step."""
        self.total = None if total is None else max(total, self.done)

    def finish(self) -> None:
        """The job is done: tell ``(done, done)`` (the total becomes what was done)."""
        self.total = self.done
        if self.progress is not None:
            self.progress(self.done, self.done)


def part(progress: Progress | None, offset: int, scale: int, total: int,
         cap: int | None = None) -> Progress | None:
    """The progress of one part of a job: the part's ``(done, _)`` is told as
    ``(offset + min(done * scale, cap), total)`` (``cap``: the part's own size in the job's
    units, default no cap), so that parts run one after another count toward one total.

    Examples
    --------
    Three passes over ``n`` blocks of ``m`` trials, told in trials: the second pass is
    ``part(progress, n * m, m, 3 * n * m)``.
    """
    if progress is None:
        return None

    def told(done: int, _total: int | None) -> None:
        units = done * scale
        progress(offset + (units if cap is None else min(units, cap)), total)

    return told
