"""A checker of the printed report's pages (issue 22, item 12): no page holding a lone sentence,
no caption apart from its figure, the summary cards on one page.

The criteria, read from the PDF (pypdf: each page's text and images):

- every page holds a figure (an image) or at least ``MIN_LINES`` lines of text besides its
  footer ("Page k of N", "kinverify X · verification report"): one sentence is one to three
  lines;
- figures are numbered in the order they are printed, so the k-th image of the document is
  Figure k: the page that writes "Figure k." at the start of a line (its caption) is the page
  that holds the k-th image;
- each of the given card labels is first written on one and the same page.
"""

from __future__ import annotations

import re
from pathlib import Path

#: Fewer lines than this, and no figure: a page holding a lone sentence.
MIN_LINES = 4
_FOOTER = re.compile(r"Page \d+ of \d+|kinverify \S+ · verification report")
_LIGATURES = str.maketrans({"ﬁ": "fi", "ﬂ": "fl", "ﬀ": "ff", "ﬃ": "ffi", "ﬄ": "ffl"})
_CAPTION = re.compile(r"^Figure (\d+)\. ", re.MULTILINE)


def page_texts(pdf: Path) -> tuple[list[str], list[int]]:
    """Each page's text (ligatures spelt out, the footer removed) and its number of images."""
    import pypdf

    reader = pypdf.PdfReader(pdf)
    texts = [_FOOTER.sub("", (p.extract_text() or "").translate(_LIGATURES))
             for p in reader.pages]
    return texts, [len(p.images) for p in reader.pages]


def _flat(text: str) -> str:
    return " ".join(text.split())


def page_problems(pdf: Path, cards: tuple[str, ...] = ()) -> list[str]:
    """Each way the printed pages break the criteria above, as a sentence (none: well made)."""
    texts, images = page_texts(pdf)
    problems = []
    for k, (text, n) in enumerate(zip(texts, images, strict=True), 1):
        lines = [x for x in text.splitlines() if x.strip()]
        if n == 0 and len(lines) < MIN_LINES:
            problems.append(f"page {k} holds only {len(lines)} line(s) and no figure: "
                            f"{_flat(text)[:80]!r}")
    image_page = [k for k, n in enumerate(images, 1) for _ in range(n)]
    captions = {int(m.group(1)): k for k, text in enumerate(texts, 1)
                for m in _CAPTION.finditer(text)}
    if sorted(captions) != list(range(1, len(image_page) + 1)):
        problems.append(f"{len(image_page)} images but captions {sorted(captions)}")
    for fig, page in sorted(captions.items()):
        if fig <= len(image_page) and image_page[fig - 1] != page:
            problems.append(f"Figure {fig}'s caption is on page {page}, its image on page "
                            f"{image_page[fig - 1]}")
    flat = [_flat(t) for t in texts]
    where = {label: next((k for k, t in enumerate(flat, 1) if _flat(label) in t), None)
             for label in cards}
    if len(set(where.values())) > 1:
        problems.append(f"the summary cards are on pages {where}")
    return problems
