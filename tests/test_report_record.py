"""What a report states beside its numbers (issue 21): the whole record of a stored campaign
(who, with what, when, under what conditions, what was corrected), the date it defaults to,
the full hashes."""

from __future__ import annotations

import datetime as _dt
import hashlib
import html as _html
import json
import re
from pathlib import Path

import pytest

from clitools import run, run_json
from kinverify.campaign.store import connect, planned_observations


def _readings(db: Path, cid: int) -> str:
    with connect(db) as engine:
        plan = planned_observations(engine, cid)
    return "".join(f"{p.nominal[0] + 0.3!r} {p.nominal[1] + 1e-6 * p.run_order!r} "
                   f"{p.nominal[2] - 0.2!r}\n" for p in plan)


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """A factorial campaign measured by two operators with one certified instrument (its
    standard uncertainty recorded), one observation corrected, and its verify report."""
    import contextlib
    import io
    import sys

    from kinverify.cli import main

    tmp = tmp_path_factory.mktemp("stored")
    db = tmp / "line3.db"

    def cli(*args: object, stdin: str | None = None) -> str:
        out = io.StringIO()
        old = sys.stdin
        sys.stdin = io.StringIO(stdin or "")
        try:
            with contextlib.redirect_stdout(out):
                code = main([str(a) for a in args])
        finally:
            sys.stdin = old
        assert code == 0, out.getvalue()
        return out.getvalue()

    cid = json.loads(cli("campaign", "new", "--db", db, "--design", "factorial",
                         "--replicates", "2", "--center", "2", "--seed", "4",
                         "--temperature", "21.5", "--notes", "after the gearbox swap",
                         "--json"))["id"]
    lines = _readings(db, cid).splitlines(keepends=True)
    kit = ["--instrument", "Leica AT960", "--serial", "LT-4711", "--certificate",
           "DAkkS D-K-15070 2026-03", "--instrument-sigma", "0.02"]
    cli("campaign", "measure", "--db", db, "--campaign", cid, "--from", "-", "--operator",
        "ann", *kit, stdin="".join(lines[:6]))
    cli("campaign", "resume", "--db", db, "--campaign", cid, "--from", "-", "--operator",
        "bo", *kit, stdin="".join(lines[6:]))
    cli("campaign", "correct", "--db", db, "--campaign", cid, "--run", "3", "--measured",
        lines[2].strip().replace(" ", ","), "--reason", "probe touched the fixture",
        "--operator", "bo", "--instrument", "Leica AT960", "--serial", "LT-4711")
    cli("campaign", "export", "--db", db, "--campaign", cid, "--out", tmp / "export.csv")
    out = tmp / "report"
    cli("verify", "--db", db, "--campaign", cid, "--tolerance", "1", "--out-dir", out)
    return {"db": db, "cid": cid, "out": out, "export": tmp / "export.csv", "tmp": tmp}


def test_a_stored_campaigns_whole_record_is_in_the_report(stored, monkeypatch):
    """Operator, instrument, serial, certificate, temperature, notes, every measurement's
    time and the correction, in results.json and on the page; the data's SHA-256 is the
    export's, in full; the date is the last measurement's day."""
    doc = json.loads((stored["out"] / "results.json").read_text())
    rec = doc["record"]
    assert rec["campaign"]["temperature_c"] == 21.5
    assert rec["campaign"]["notes"] == "after the gearbox swap"
    assert rec["operators"] == {"ann": 5, "bo": 5}  # run 3 corrected by bo
    assert rec["instruments"] == [{"name": "Leica AT960", "serial": "LT-4711",
                                   "certificate": "DAkkS D-K-15070 2026-03",
                                   "standard_uncertainty_mm": 0.02, "observations": 10}]
    times = [o["measured_at"] for o in rec["observations"]]
    assert len(times) == 10 and all(_dt.datetime.fromisoformat(t).tzinfo for t in times)
    assert [o["run_order"] for o in rec["observations"]] == list(range(1, 11))
    (fix,) = rec["corrections"]
    first = [o["measured_at"] for o in rec["observations"] if o["reason"] is None]
    assert rec["measured_from"] == min(times + [o["measured_at"] for o in rec["superseded"]])
    # the measurements end before the correction, which is said apart
    assert rec["measured_to"] == max(first) < fix["measured_at"] == rec["corrected_to"]
    assert fix["run_order"] == 3 and fix["reason"] == "probe touched the fixture"
    assert fix["operator"] == "bo" and fix["current"]
    assert [o["run_order"] for o in rec["superseded"]] == [3]
    t = doc["traceability"]
    want = hashlib.sha256(stored["export"].read_bytes()).hexdigest()
    assert t["sha256"]["data"] == want and len(t["sha256"]["device"]) == 64
    assert t["date"] == max(times)[:10] and t["date_from"].startswith("the last measurement")
    # the stated standard uncertainty is the verdict's: no gauge, no --instrument-sigma
    assert doc["uncertainty"]["instrument_sigma"] == 0.02 and doc["verdict"]["with_uncertainty"]
    assert "store's instrument record" in doc["uncertainty"]["instrument_from"]
    page = (stored["out"] / "report.html").read_text()
    page = re.sub(r'<span class="nb">([^<]*)</span>', r"\1", page)   # a number kept whole
    page = _html.unescape(re.sub(r"<[^>]+>", " ", page))
    (old,) = rec["superseded"]
    superseded = "(" + ", ".join(f"{v:.4f}" for v in old["measured"]) + ") mm measured at"
    for text in ("ann (5 observations)", "bo (5 observations)", "Leica AT960", "LT-4711",
                 "DAkkS D-K-15070 2026-03", "21.5 °C", "after the gearbox swap",
                 "probe touched the fixture", want, t["sha256"]["device"], *times,
                 superseded, "superseded by (", f"corrected until {fix['measured_at']}"):
        assert text in page, text


def test_an_explicit_date_wins_and_a_file_report_says_what_it_lacks(stored, capsys,
                                                                    monkeypatch):
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    run_json(capsys, "verify", "--db", stored["db"], "--campaign", stored["cid"], "--date",
             "2031-01-02", "--out-dir", stored["tmp"] / "dated")
    t = json.loads((stored["tmp"] / "dated" / "results.json").read_text())["traceability"]
    assert (t["date"], t["date_from"]) == ("2031-01-02", "--date")
    out = stored["tmp"] / "file"
    code, _, err = run(capsys, "verify", stored["export"], "--out-dir", out)
    assert code == 0, err
    doc = json.loads((out / "results.json").read_text())
    assert doc["record"] is None and doc["traceability"]["date"] is None
    page = (out / "report.html").read_text()
    assert 'id="record"' in page and "not in a data file" in page
    assert doc["traceability"]["sha256"]["data"] in page


def test_the_mean_errors_u_is_its_spread_over_repeated_measurements():
    """mean_error_U's first-order u against the spread of the mean error over 4000 simulated
    re-measurements of the same campaign (repeatability sigma per coordinate, independent; a
    scale error u_s, the same on all): within 4 %; k = 2 for infinite degrees of freedom."""
    import numpy as np

    from kinverify.uncertainty.campaign import CampaignUncertainty, mean_error_U

    rng = np.random.default_rng(21)
    n, sigma, us = 30, 0.05, 2e-4
    nominal = rng.uniform(-300, 300, (n, 3))
    true = nominal + rng.normal(0, 0.6, (n, 3))          # errors well above the noise
    unc = CampaignUncertainty((), sigma, "test", us, None, {}, critical=8.0)  # type: ignore[arg-type]
    got = mean_error_U(unc, true, nominal)
    assert got is not None and got.k == 2.0 and got.U == pytest.approx(2 * got.u)
    reps = 4000
    s = rng.normal(0, us, reps)
    measured = true[None] * (1 + s[:, None, None]) + rng.normal(0, sigma, (reps, n, 3))
    means = np.linalg.norm(measured - nominal[None], axis=2).mean(axis=1)
    assert float(np.std(means, ddof=1)) == pytest.approx(got.u, rel=0.04)
    # the repeatability part alone is sigma / sqrt(n)
    alone = mean_error_U(CampaignUncertainty((), sigma, "t", None, None, {}, critical=8.0),  # type: ignore[arg-type]
                         true, nominal)
    assert alone is not None and alone.u == pytest.approx(sigma / np.sqrt(n), rel=1e-12)
    assert mean_error_U(CampaignUncertainty((), None, "", None, None, {}),  # type: ignore[arg-type]
                        true, nominal) is None


def test_the_numbers_that_matter_carry_their_u_and_the_decision(capsys, tmp_path):
    """The paper's data at 2.5 mm: the largest error's U is the verdict's U of that very
    observation, the mean error's U is k u; the observations table gives each one's U, the
    tolerance, the per cent of it used and the decision, coloured; the terminal says ±."""
    from markupsafe import escape

    from kinverify.formatting import plus_minus

    code, out, err = run(capsys, "verify", "--tolerance", "2.5", "--out-dir", tmp_path / "r")
    assert code == 0, err
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    s, v = doc["summary"], doc["verdict"]
    le, po = s["largest_error"], v["per_observation"]
    obs = doc["analysis"]["observations"]
    assert obs[le["index"]]["error"] == le["error"] == max(o["error"] for o in obs)
    assert le["U"] == po["U"][le["index"]] and le["U"] > 0
    mu = s["mean_error_U"]
    assert mu["U"] == pytest.approx(mu["k"] * mu["u"]) and mu["k"] > 2   # finite dof: t > 2
    assert f"largest error {plus_minus(le['error'], le['U'])} mm" in out
    assert f"mean {plus_minus(s['mean_error'], mu['U'])} mm" in out
    assert po["decision"].count("not decided") == 2 and po["decision"].count("conforms") == 23
    for k, o in enumerate(obs):
        assert po["share_of_tolerance"][k] == pytest.approx(o["error"] / 2.5, rel=1e-12)
    page = (tmp_path / "r" / "report.html").read_text()
    table = page[page.index("Nominal and measured points, their difference"):]
    table = table[:table.index("</table>")]
    for h in ("<th>U</th>", "<th class=\"tol\">tolerance</th>", "<th>% of tolerance</th>",
              "<th>decision</th>"):
        assert h in table, h
    rows = re.findall(r"<tr><td>.*?</tr>", table)
    assert len(rows) == 25
    for k, row in enumerate(rows):
        cls = {"conforms": "conforms", "not decided": "undecided"}[po["decision"][k]]
        want = f'<td class="{cls}">{po["share_of_tolerance"][k] * 100:.1f}</td>'
        assert want in row and f'<td class="{cls}">{escape(po["decision"][k])}</td>' in row
    card = page[page.index('<div class="cards">'):]
    assert f"{plus_minus(le['error'], le['U'])} mm" in card[:2000]


def test_the_error_figure_draws_the_tolerance_and_colours_by_decision():
    import numpy as np

    from kinverify.campaign.files import load_measurements
    from kinverify.examples import COORDINATES_FILE, example_path
    from kinverify.report.figures.verification import DECISION_COLORS, error_order_figure
    from kinverify.verification.analysis import analyze

    a = analyze(load_measurements(example_path(COORDINATES_FILE)))
    n = len(a.error)
    decisions = tuple("does not conform" if e > 2.0 else "conforms" for e in a.error)
    fig = error_order_figure(a, tolerance=2.0, U=np.full(n, 0.1), decisions=decisions)
    (ax,) = fig.axes
    flat = [ln for ln in ax.lines if len(set(np.asarray(ln.get_ydata(), float))) == 1]
    assert any(np.allclose(ln.get_ydata(), 2.0) for ln in flat)          # the tolerance
    by = {ln.get_label(): ln for ln in ax.lines}
    bad = by[f"does not conform ({sum(d != 'conforms' for d in decisions)})"]
    assert bad.get_color() == DECISION_COLORS["does not conform"]
    assert set(np.asarray(bad.get_ydata())) == {e for e in a.error if e > 2.0}
    assert len(ax.collections) == 2                                      # U bars, each group


def test_one_frame_for_every_figure_of_a_report(capsys, tmp_path):
    """The paper's campaign is in the home frame, whose origin is not the device's: the
    workspace figure's squares, the uncertainty map's squares and the ellipses' centres are
    the campaign's nominal points in the home frame, where the error vectors start; every
    coordinate axis and framed caption says "home frame"."""
    import numpy as np
    from matplotlib.patches import Ellipse

    from kinverify.campaign.files import load_measurements
    from kinverify.campaign.prediction import predicted_campaign
    from kinverify.device_file import load_mechanism
    from kinverify.examples import COORDINATES_FILE, example_path
    from kinverify.report.build import FRAMED_FIGURES, _figures, _uncertainty_figures
    from kinverify.report.document import first_observations
    from kinverify.uncertainty.campaign import campaign_uncertainty
    from kinverify.verification.analysis import analyze

    mech = load_mechanism(None)
    m = predicted_campaign(load_measurements(example_path(COORDINATES_FILE)), mech).campaign
    assert m.frame == "home" and np.abs(mech.frame_origin("home")).max() > 10
    a = analyze(m)
    ws = mech.workspace()
    drawn = _figures(a, mech, ws) | _uncertainty_figures(
        campaign_uncertainty(m, mech), mech, ws, m)
    want = mech.project(m.nominal[first_observations(m)])           # home frame, (5, 2)

    def squares(fig):
        return [np.column_stack([ln.get_xdata(), ln.get_ydata()]) for ax in fig.axes
                for ln in ax.lines if ln.get_marker() == "s"]

    (ws_sq,) = squares(drawn["workspace"][1])
    (map_sq,) = squares(drawn["uncertainty_map"][1])
    centres = np.array([p.center for p in drawn["uncertainty_ellipses"][1].axes[0].patches
                        if isinstance(p, Ellipse)])
    for got in (ws_sq, map_sq, centres):
        assert np.allclose(got, want, atol=1e-9)
    vec_ax = drawn["error_vectors"][1].axes[0]
    tails = np.vstack([q.get_offsets() for q in vec_ax.collections if hasattr(q, "U")])
    assert all(np.min(np.linalg.norm(tails - w, axis=1)) < 1e-9 for w in want)
    for name in FRAMED_FIGURES:
        if name in drawn:
            for ax in drawn[name][1].axes:
                if ax.get_xlabel() and "condition" not in ax.get_ylabel():
                    assert "home frame" in ax.get_xlabel() + ax.get_ylabel(), (name, ax)
    code, _, err = run(capsys, "verify", "--out-dir", tmp_path / "r")
    assert code == 0, err
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    assert doc["frame"]["name"] == "home"
    page = (tmp_path / "r" / "report.html").read_text()
    assert "Every coordinate of this report, its tables and figures, is in the home frame" \
        in page
    captions = re.findall(r'<figure id="fig-([a-z_]+)">.*?<figcaption>(.*?)</figcaption>', page)
    framed = [c for name, c in captions if name in FRAMED_FIGURES]
    assert len(framed) >= 4 and all("(home frame, mm)" in c for c in framed)


def test_results_are_rounded_by_their_uncertainty():
    """GUM 7.2.6: U to two significant digits (rounded up), the value to the same decimal; a
    column at the decimals of its smallest U; typeset text."""
    from kinverify.formatting import column_decimals, plus_minus, typeset, with_uncertainty

    assert with_uncertainty(2.31477, 0.3810) == ("2.31", "0.39")
    assert with_uncertainty(1.3549, 0.00746) == ("1.3549", "0.0075")
    assert with_uncertainty(123.4, 36.2) == ("123", "37")
    assert with_uncertainty(1.34, 0.0996) == ("1.34", "0.10")         # not 0.100
    assert with_uncertainty(0.5, None) == ("0.500", None)
    assert plus_minus(0.5061, 0.0604) == "0.506 ± 0.061"
    assert column_decimals([0.38, 0.052, None]) == 3 and column_decimals([None]) == 3
    assert column_decimals([1.2, 3.4]) == 1
    assert typeset("alpha = 0.01 (--alpha), A^2 = 0.5, 0.19 mm -> 0.018 mm, +/- 0.1, 99%") \
        == ("\N{GREEK SMALL LETTER ALPHA} = 0.01 (--alpha), A² = 0.5, 0.19 mm → 0.018 mm, "
            "± 0.1, 99 %")


def test_the_checker_finds_what_it_looks_for():
    from typography import ascii_forms, mixed_columns, page_text

    bad = ("<table><thead><tr><th>a</th><th>b</th></tr></thead><tr><td>p</td><td>0.041</td>"
           "</tr><tr><td>q</td><td>0.0581</td></tr></table><p>A^2 at alpha, 99% -> +/-</p>")
    assert mixed_columns(bad) == ["column 1 of [a | b]: ['0.041', '0.0581']"]
    assert mixed_columns(bad.replace("<table>", '<table class="mixed">')) == []
    assert len(ascii_forms(page_text(bad))) == 5
    good = "<code>--alpha</code> \N{GREEK SMALL LETTER ALPHA} A² → ± 99 %"
    assert ascii_forms(page_text(good)) == []


@pytest.mark.parametrize("args", [
    ["--tolerance", "2.5"],
    ["examples/joint_cutter_calibration.csv", "--calibrate", "--instrument-sigma", "0.01",
     "--tolerance", "1"],
])
def test_one_typography_in_the_report_and_the_terminal(capsys, tmp_path, args):
    """No ASCII stand-in (->, +/-, alpha, A^2, 99%) in the page's text or the terminal, and no
    table column of one quantity written with different decimals."""
    from typography import ascii_forms, mixed_columns, page_text

    code, out, err = run(capsys, "verify", *args, "--out-dir", tmp_path / "r")
    assert code == 0, err
    page = (tmp_path / "r" / "report.html").read_text()
    assert ascii_forms(page_text(page)) == []
    assert mixed_columns(page) == []
    assert ascii_forms(out) == []
    assert "\N{GREEK SMALL LETTER ALPHA} = 0.01" in out and " %" in out
