"""The report as read on paper and on a phone (issue 22, item 12): the checker of the printed
pages finds each fault it looks for; at 420 px no number is broken across two lines; every
figure opens full size. (The printed report itself is checked in test_report.py's
test_verify_pdf.)"""

from __future__ import annotations

import base64
import json
import re
import shutil
from html.parser import HTMLParser

import pytest

from kinverify.cli import main
from kinverify.report.html import unbreakable_numbers

CHROMIUM = shutil.which("chromium")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get install "
                             "chromium); .ci/run installs it")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert main(["verify", "--out-dir", str(out)]) == 0
    return out


def _png(width: int, height: int) -> str:
    """A data: URI of a white PNG of that size."""
    import io

    from matplotlib.figure import Figure

    fig = Figure(figsize=(width / 100, height / 100), dpi=100)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


@needs_chromium
def test_the_page_checker_finds_each_fault(tmp_path):
    """A document made to hold each fault once: a page with one sentence, a caption printed a
    page after its figure, two cards a page apart; the checker names each, and only those."""
    pytest.importorskip("pypdf")
    from kinverify.report.pdf import print_pdf
    from pdfpages import page_problems

    text = "<p>" + " ".join(["A line of text that fills the page's width well."] * 40) + "</p>"
    img = _png(400, 300)
    html = f"""<!DOCTYPE html><html><head><meta charset="utf-8"><style>
      @page {{ size: A4; margin: 15mm; }} .pb {{ break-before: page; }}</style></head><body>
      {text}
      <p class="pb">One sentence alone on its page.</p>
      <div class="pb"><figure style="margin: 0">
      <img src="{img}" style="width: 100mm; height: 250mm; display: block">
      <figcaption style="padding-top: 15mm">Figure 1. A caption a page after its figure.
      </figcaption></figure>{text}</div>
      <div class="pb"><figure><img src="{img}" style="width: 60mm"><figcaption>Figure 2.
      A figure with its caption.</figcaption></figure>
      <div>first card label</div><div class="pb">second card label</div>{text}</div>
      </body></html>"""
    page = tmp_path / "faults.html"
    page.write_text(html)
    pdf = print_pdf(page, tmp_path / "faults.pdf")
    problems = page_problems(pdf, cards=("first card label", "second card label"))
    assert len(problems) == 3, problems
    assert problems[0].startswith("page 2 holds only 1 line(s) and no figure")
    assert problems[1].startswith("Figure 1's caption is on page 4, its image on page 3")
    assert problems[2].startswith("the summary cards are on pages")


class _Figures(HTMLParser):
    """Each figure's id, the href of the links around its image, the id of its zoom link and
    where its close link leads; every attribute value (none may hold markup)."""

    def __init__(self) -> None:
        super().__init__()
        self.figures: list[dict] = []
        self.links: list[str] = []
        self.attributes: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.attributes += [v or "" for _, v in attrs if _ != "src"]
        if tag == "figure":
            self.figures.append({"id": a.get("id"), "img": None, "zoom": None,
                                 "close": None})
        elif tag == "a":
            self.links.append(a.get("href") or "")
            if self.figures and "close" in (a.get("class") or ""):
                self.figures[-1]["close"] = a.get("href")
            elif self.figures and "zoom" in (a.get("class") or ""):
                self.figures[-1]["zoom"] = a.get("id")
        elif tag == "img" and self.figures:
            self.figures[-1]["img"] = list(self.links)

    def handle_endtag(self, tag):
        if tag == "a":
            self.links.pop()


def test_every_figure_opens_full_size(report):
    """Each figure's image is a link to the figure itself, which the page's style then shows at
    its natural size over the page (:target), with a link back to where it was."""
    page = (report / "report.html").read_text()
    p = _Figures()
    p.feed(page)
    doc = json.loads((report / "results.json").read_text())
    assert len(p.figures) == len(doc["figures"]) > 10
    for f in p.figures:
        assert f["img"] == [f"#{f['id']}"], f           # the image: a link to its figure
        assert f["close"] == f"#{f['zoom']}" and f["zoom"] == "zoom-" + f["id"][4:]
    style = page.split("<style>")[1].split("</style>")[0]
    assert re.search(r"figure:target img \{[^}]*max-width: none", style)
    assert re.search(r"figure:target \{[^}]*position: fixed", style)
    assert not any("<" in v for v in p.attributes)      # no markup inside an attribute


def test_numbers_a_browser_could_break_are_kept_whole(report):
    cases = {"7.22e-07": True, "-4.06e+03": True, "2026-12-20T10:15:00.5+00:00": True,
             "2026-12-20": True, "1e-7": True, "10:15": True, "0.184": False,
             "SHA-256": False, "e1": False, "D-K-15070": False, "2026-03": False,
             "0.1.0": False, "3p/n": False, "2-3": False}
    for text, kept in cases.items():
        shown = str(unbreakable_numbers(f"x {text}, y"))
        assert (f'<span class="nb">{text}</span>' in shown) is kept, (text, shown)
    assert str(unbreakable_numbers("it's 1e-3 < 2")) == \
        'it&#39;s <span class="nb">1e-3</span> &lt; 2'
    page = (report / "report.html").read_text()
    assert ".nb { white-space: nowrap; }" in page
    # every exponent the page writes (the budget's 7.22e-07 mm/count) is kept whole
    shown = re.sub(r'<span class="nb">[^<]*</span>', "", page.split("</style>")[1])
    text = re.sub(r'src="data:[^"]*"', "", shown)
    assert "7.22e-07" in page and not re.search(r"\de[-+]\d", text)


#: The page's script for a browser: each number in the page's text (an exponent, a date and a
#: time included: the kinds kinverify.report.html keeps whole, and every plain number) whose
#: characters lie on more than one line.
_BROKEN_NUMBERS = r"""JSON.stringify((() => {
  const re = new RegExp("(?<![\\w.-])(?:\\d{4}-\\d{2}-\\d{2}(?:[T ]\\d{2}:\\d{2}(?::\\d{2}" +
    "(?:\\.\\d+)?)?(?:Z|[-+]\\d{2}:\\d{2})?)?|\\d{1,2}:\\d{2}(?::\\d{2})?|" +
    "[-+\u2212]?\\d+(?:\\.\\d+)?(?:[eE][-+\u2212]?\\d+)?)", "g");
  const broken = [], walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  let count = 0;
  for (let n = walker.nextNode(); n; n = walker.nextNode()) {
    for (const m of n.nodeValue.matchAll(re)) {
      const r = document.createRange();
      r.setStart(n, m.index);
      r.setEnd(n, m.index + m[0].length);
      const lines = new Set(Array.from(r.getClientRects()).filter(q => q.width > 0)
                            .map(q => Math.round(q.top)));
      count += 1;
      if (lines.size > 1) broken.push(m[0]);
    }
  }
  return {count, broken};
})())"""

_FIGURE_SIZES = """JSON.stringify(Array.from(document.querySelectorAll('figure')).map(f => {
  const i = f.querySelector("img"), b = f.getBoundingClientRect();
  return {id: f.id, natural: i.naturalWidth, shown: i.clientWidth,
          fixed: getComputedStyle(f).position, top: b.top, width: b.width};
}))"""


@needs_chromium
def test_the_page_at_420_px(report, tmp_path):
    """On a 420 px wide screen: no number broken across two lines (the budget's 7.22e-07 was
    broken after its "e-"); tapping a figure shows it at its natural size over the page, the
    close link brings the page back."""
    from cdp import Browser

    browser = Browser(CHROMIUM, tmp_path / "profile")
    try:
        browser.open_page()
        browser.send("Page.enable")
        browser.send("Emulation.setDeviceMetricsOverride",
                     {"width": 420, "height": 900, "deviceScaleFactor": 2, "mobile": True})
        browser.send("Page.navigate", {"url": (report / "report.html").resolve().as_uri()})
        browser.wait_for("Page.loadEventFired")
        width = browser.evaluate("document.documentElement.clientWidth")
        numbers = json.loads(browser.evaluate(_BROKEN_NUMBERS))
        before = json.loads(browser.evaluate(_FIGURE_SIZES))
        opened = []
        for f in before:
            browser.evaluate(f"document.querySelector('#{f['id']} a.zoom').click()")
            sizes = {s["id"]: s for s in json.loads(browser.evaluate(_FIGURE_SIZES))}
            opened.append(sizes[f["id"]])
            browser.evaluate(f"document.querySelector('#{f['id']} a.close').click()")
        after = json.loads(browser.evaluate(_FIGURE_SIZES))
    finally:
        browser.close()
    assert width == 420
    assert numbers["count"] > 1000 and numbers["broken"] == [], numbers["broken"]
    assert before and all(f["shown"] <= 420 and f["fixed"] == "static" for f in before)
    assert all(f["natural"] > 420 for f in before)      # shrunk on the page: worth opening
    for f in opened:            # over the page, at its natural size
        assert f["fixed"] == "fixed" and f["top"] == 0 and f["width"] == 420, f
        assert f["shown"] == f["natural"], f     # the image inside its border
    def page_sizes(sizes):
        return [(f["id"], f["shown"], f["fixed"]) for f in sizes]

    assert page_sizes(after) == page_sizes(before)      # closed again: the page as it was


@needs_chromium
def test_nothing_printed_is_wider_than_the_page(tmp_path):
    """Printed on A4 (186 mm between the margins, 703 px), no table is wider than the page:
    Chromium would otherwise shrink every page to fit the widest one (the observations table
    with a verdict, 954 px wide, printed the whole report at 72 %)."""
    from cdp import Browser

    out = tmp_path / "report"
    assert main(["verify", "--tolerance", "2.5", "--out-dir", str(out)]) == 0
    browser = Browser(CHROMIUM, tmp_path / "profile")
    try:
        browser.open_page()
        browser.send("Page.enable")
        browser.send("Emulation.setDeviceMetricsOverride",
                     {"width": 703, "height": 1000, "deviceScaleFactor": 1, "mobile": False})
        browser.send("Emulation.setEmulatedMedia", {"media": "print"})
        browser.send("Page.navigate", {"url": (out / "report.html").resolve().as_uri()})
        browser.wait_for("Page.loadEventFired")
        sizes = json.loads(browser.evaluate("""JSON.stringify({
            main: document.querySelector('main').getBoundingClientRect().width,
            tables: Array.from(document.querySelectorAll('table')).map(
                t => Math.ceil(t.getBoundingClientRect().width))})"""))
    finally:
        browser.close()
    assert sizes["main"] > 650 and len(sizes["tables"]) > 10
    assert max(sizes["tables"]) <= sizes["main"], sizes
