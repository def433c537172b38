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
    assert rec["measured_from"] == min(times) and rec["measured_to"] == max(times)
    (fix,) = rec["corrections"]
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
    page = _html.unescape(re.sub(r"<[^>]+>", " ", (stored["out"] / "report.html").read_text()))
    for text in ("ann (5 observations)", "bo (5 observations)", "Leica AT960", "LT-4711",
                 "DAkkS D-K-15070 2026-03", "21.5 °C", "after the gearbox swap",
                 "probe touched the fixture", want, t["sha256"]["device"], *times):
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
