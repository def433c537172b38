"""The main job: `kinverify verify` writes a self-contained report whose numbers are those of
`kinverify analyze --json`, reproducibly; a headless browser renders every figure offline."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from markupsafe import escape

from clitools import run
from kinverify.campaign.records import MeasurementSet
from kinverify.cli import main
from pdfpages import page_problems

EXPECTED_FIGURES = {"workspace", "error_order", "normal_probability", "residual_plots",
                    "error_vectors", "point_spread", "effects", "effects_pareto",
                    "effects_normal", "error_map", "uncertainty_map", "uncertainty_budget",
                    "uncertainty_ellipses"}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert main(["verify", "--out-dir", str(out)]) == 0
    return out


def test_verify_writes_the_report(report, capsys):
    assert (report / "report.html").stat().st_size > 100_000
    doc = json.loads((report / "results.json").read_text())
    assert set(doc["figures"]) == EXPECTED_FIGURES
    for name in EXPECTED_FIGURES:
        assert (report / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
        assert (report / "figures" / f"{name}.svg").stat().st_size < 2_000_000
    s = doc["summary"]
    assert s["largest_error"] == {"error": pytest.approx(2.31477, abs=1e-5), "point": "8",
                                  "replicate": 4, "index": 17, "U": pytest.approx(0.381, abs=5e-4)}
    assert s["significant"] == ["A (x)", "B (z)", "curvature"]
    assert doc["gauge"]["P1_P2"]["mean"] == pytest.approx(-0.8398, abs=1e-9)
    first = doc["commands"]["points"][0]  # point 6, the spec's example
    assert first["point"] == "6" and first["inputs"] == {"e1": 8620, "e2": 5413}
    assert round(first["theta1_deg"], 3) == 10.341


def test_report_numbers_are_analyze_json(report, capsys):
    code, out, _ = run(capsys, "analyze", "--json")
    assert code == 0
    analyzed = json.loads(out)
    doc = json.loads((report / "results.json").read_text())
    assert doc["analysis"] == analyzed
    html = (report / "report.html").read_text()
    # the page shows those numbers, as formatted by the report
    reg = analyzed["regression"]
    for value in (f"{reg['terms']['x']['coef']:.5f}", f"{reg['s']:.6f}",
                  f"{analyzed['tolerance_bound']:.3f} mm",
                  f"{analyzed['factorial']['rows']['curvature']['ss']:.4f}",
                  f"{analyzed['iso9283']['8']['ap']:.3f}",
                  f"{analyzed['registration']['residual']['rms']:.3f}"):
        assert value in html, value
    from kinverify.formatting import typeset

    for c in analyzed["conclusions"]:
        assert escape(typeset(c)) in html      # the page typesets (α, A², "99 %")


def test_results_are_byte_identical(report, tmp_path):
    assert main(["verify", "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "results.json").read_bytes() == (report / "results.json").read_bytes()
    for name in EXPECTED_FIGURES:
        assert (tmp_path / "figures" / f"{name}.png").read_bytes() == \
            (report / "figures" / f"{name}.png").read_bytes()


def test_report_is_self_contained(report):
    html = (report / "report.html").read_text()
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:|#)""", html)
    assert "<script" not in html and "@import" not in html and "url(" not in html
    assert html.count('<img alt=') == len(EXPECTED_FIGURES)


def test_a_campaign_without_design_still_gets_a_report(tmp_path, capsys):
    rng = np.random.default_rng(8)
    nom = np.column_stack([rng.uniform(-30, 20, 15), np.zeros(15), rng.uniform(-40, 20, 15)])
    m = MeasurementSet.from_arrays(range(15), ["other"] * 15, nom,
                                   nom + rng.normal(0, 0.3, (15, 3)))
    rows = ["point,role,replicate,nominal_x,nominal_y,nominal_z,measured_x,measured_y,measured_z"]
    for i in range(len(m)):
        rows.append(",".join([m.point[i], "other", "1", *map(str, m.nominal[i]),
                              *map(str, m.measured[i])]))
    data = tmp_path / "random.csv"
    data.write_text("\n".join(rows) + "\n")
    out = tmp_path / "rep"
    code, stdout, err = run(capsys, "verify", data, "--out-dir", out)
    assert code == 0, err
    html = (out / "report.html").read_text()
    assert "Not a factorial campaign: " in html and "a 2² design needs 4 corner points" in html
    assert "No gauge study was given" in html
    assert "not computed: not computed" not in html.lower()
    assert "ISO 9283 repeatability needs at least 2" in html  # the section says why it is missing
    doc = json.loads((out / "results.json").read_text())
    assert "effects" not in doc["figures"] and doc["analysis"]["factorial"] is None
    assert "largest error" in stdout


def test_verify_errors(capsys, tmp_path):
    code, _, err = run(capsys, "verify", tmp_path / "missing.csv")
    assert code == 2 and "cannot read" in err


def test_verify_pdf(tmp_path, capsys):
    if shutil.which("chromium") is None:
        code, _, err = run(capsys, "verify", "--out-dir", tmp_path, "--pdf")
        assert code == 2 and "--pdf needs Chromium" in err
        return
    pypdf = pytest.importorskip("pypdf")
    sizes = {"A4": (595.0, 842.0), "letter": (612.0, 792.0)}
    for paper, (w, h) in sizes.items():
        out = tmp_path / paper
        code, _out, err = run(capsys, "verify", "--out-dir", out, "--pdf", "--json",
                              "--paper", paper)
        assert code == 0, err
        pages = pypdf.PdfReader(out / "report.pdf").pages
        assert len(pages) > 5
        for k, page in enumerate(pages, 1):   # every page numbered, on the paper asked for
            assert (float(page.mediabox.width), float(page.mediabox.height)) == pytest.approx(
                (w, h), abs=1.0)
            assert f"Page {k} of {len(pages)}" in page.extract_text()
        # no page holding a lone sentence, no caption apart from its figure, the summary
        # cards on one page (tests/pdfpages.py says how each is read)
        labels = re.findall(r'<div class="l">(.*?)</div>', (out / "report.html").read_text())
        cards = tuple(" ".join(re.sub(r"<[^>]+>", "", c).split()[:4]) for c in labels)
        assert len(cards) >= 5 and page_problems(out / "report.pdf", cards) == [], paper
    # the same numbers whatever the paper: only the page differs
    assert ((tmp_path / "A4" / "results.json").read_bytes()
            == (tmp_path / "letter" / "results.json").read_bytes())


def test_the_page_has_contents_and_numbered_figures_and_tables(report):
    page = (report / "report.html").read_text()
    doc = json.loads((report / "results.json").read_text())
    contents = page.split('<nav id="contents"')[1].split("</nav>")[0]
    links = re.findall(r'href="#([a-z0-9]+)"', contents)
    assert links[:3] == ["summary", "record", "device"] and "tolerance" in links
    for section in links:                       # every entry leads to its section
        assert f'<section id="{section}"' in page
    for section in re.findall(r'<section id="([a-z0-9]+)"', page):
        assert section in links or section == "verdict"
    figures = [int(n) for n in re.findall(r"<b>Figure (\d+)\.</b>", page)]
    assert figures == list(range(1, len(doc["figures"]) + 1))
    tables = [int(n) for n in re.findall(r"<b>Table (\d+)\.</b>", page)]
    assert tables == list(range(1, page.count("<table") + 1))
    assert "@page { size: A4;" in page and "counter(pages)" in page
    assert page.count("<thead>") == page.count("<table")   # header rows repeat on each page
    assert page.count('<div class="scroll"><table') == page.count("<table")   # narrow screens


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="headless Chromium is not installed (Debian: apt-get install "
                           "chromium); .ci/run installs it")
def test_report_in_a_browser(report, tmp_path):
    """Chromium loads the page offline: every figure rendered, no network request; it leaves a
    full-page screenshot beside the report for a person to look at."""
    from cdp import Browser

    browser = Browser(shutil.which("chromium"), tmp_path / "profile")
    try:
        browser.open_page()
        browser.send("Network.enable")
        browser.send("Page.enable")
        browser.send("Page.navigate", {"url": (report / "report.html").resolve().as_uri()})
        browser.wait_for("Page.loadEventFired")
        figures = browser.evaluate("""JSON.stringify(Array.from(document.querySelectorAll(
            'figure img')).map(i => ({id: i.closest('figure').id, complete: i.complete,
            w: i.naturalWidth, h: i.naturalHeight, shown: i.getBoundingClientRect().width})))""")
        title = browser.evaluate("document.title")
        browser.screenshot(report / "report-screenshot.png")
    finally:
        browser.close()
    figs = json.loads(figures)
    assert {f["id"] for f in figs} == {f"fig-{n}" for n in EXPECTED_FIGURES}
    assert all(f["complete"] and f["w"] > 100 and f["h"] > 100 and f["shown"] > 100 for f in figs)
    urls = [e["params"]["request"]["url"] for e in browser.events
            if e.get("method") == "Network.requestWillBeSent"]
    assert urls and all(u.startswith(("file:", "data:")) for u in urls), urls
    assert "Kinematics verification report" in title
    shot = (report / "report-screenshot.png").read_bytes()
    assert shot[:4] == b"\x89PNG" and len(shot) > 200_000
    keep = Path(__file__).resolve().parents[1] / "out" / "report-screenshot"
    keep.mkdir(parents=True, exist_ok=True)  # for a person to look at after the run
    for name in ("report.html", "report-screenshot.png"):
        shutil.copy(report / name, keep / name)
