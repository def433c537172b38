"""Printing the report to PDF with headless Chromium (optional: needs Chromium on PATH)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from .._io import atomic_write_bytes
from ..errors import PdfError

__all__ = ["chromium", "print_pdf", "require_chromium"]


def chromium() -> str | None:
    """The path of a Chromium (or Chrome) executable on PATH, if any."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return None


def require_chromium() -> str:
    """The Chromium to print with.

    Raises
    ------
    PdfError
        None on PATH.
    """
    exe = chromium()
    if exe is None:
        raise PdfError("`pdf` needs Chromium (chromium or google-chrome on PATH); none found: "
                       "install it (Debian: apt-get install chromium)")
    return exe


def print_pdf(html: Path, pdf: Path) -> Path:
    """Print a page to PDF with headless Chromium, atomically.

    Raises
    ------
    PdfError
        Without Chromium, or when Chromium fails (its last line of output is quoted).
    """
    exe = require_chromium()
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp) / "report.pdf"
        cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
               "--disable-background-networking", "--disable-component-update",
               "--disable-sync", f"--user-data-dir={tmp}/profile", "--no-pdf-header-footer",
               f"--print-to-pdf={target}", html.resolve().as_uri()]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)
        if proc.returncode != 0 or not target.exists():
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            raise PdfError(f"Chromium could not print the PDF (exit {proc.returncode}): {last}")
        return atomic_write_bytes(pdf, target.read_bytes())
