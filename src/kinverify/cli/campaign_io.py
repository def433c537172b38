"""Where a measuring session's readings come from: a prompt, or lines of a file or stdin."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import TextIO

from rich.console import Console

__all__ = ["readings"]


def readings(stream: TextIO | None, interactive: bool, prompt: Callable[[], str],
             console: Console) -> Iterator[str]:
    """Each reading as text: typed at ``prompt()`` (an empty line or ``q`` ends), or the
    stream's non-empty, non-comment lines (its end ends); the prompts on ``console``."""
    if interactive:
        while True:
            console.print(prompt(), highlight=False, markup=False)
            try:
                text = console.input("measured x y z, mm (empty line: end) > ")
            except EOFError:
                return
            if text.strip().lower() in ("", "q", "quit"):
                return
            yield text
    assert stream is not None
    for line in stream:
        text = line.strip()
        if text and not text.startswith("#"):
            console.print(prompt(), highlight=False, markup=False)
            yield text
