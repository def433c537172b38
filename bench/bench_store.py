"""Benchmark: the campaign store on SQLite.

Run by hand (never in CI):  .venv/bin/python bench/bench_store.py

Goals (issue 12): commit 10,000 observations one transaction each (the guided session's way:
WAL, synchronous=FULL); read a 100,000-observation campaign into ``verify`` (its
MeasurementSet) in <= 2 s. Beside each, its floor measured in the same run on the same disk:
for the commits, ``fsync`` of a small file 10,000 times (a durable commit needs at least one);
for the read, the same rows fetched by the bare ``sqlite3`` module with no conversion.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import sqlite3
import tempfile
import time
from pathlib import Path

import numpy as np
from sqlalchemy import insert

import kinverify as kv
from kinverify.campaign.records import Plan
from kinverify.campaign.store import (
    connect,
    measurement_set,
    new_campaign,
    planned_observations,
    record,
)
from kinverify.campaign.store.ledger import utc_now
from kinverify.campaign.store.schema import observations
from kinverify.device_file import device_source_text

COMMITS = 10_000
READ = 100_000


def plan_of(n: int) -> Plan:
    mech = kv.load_mechanism(None)
    q = np.tile(np.array([[8620.0, 5413.0], [-708.0, -246.0]]), (n // 2 + 1, 1))[:n]
    y, _ = mech.forward(q)
    nominal = mech.embed(y - mech.frame_origin("home"))
    points = [str(k % 50) for k in range(n)]
    return Plan(run_order=np.arange(1, n + 1), point=tuple(points), role=("other",) * n,
                description=("",) * n, replicate=np.arange(n) // 50 + 1, nominal=nominal,
                inputs=q, input_columns=tuple(mech.inputs), levels={}, frame="home")


def fsync_floor(folder: Path, n: int) -> float:
    path = folder / "fsync.bin"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT)
    try:
        t = time.perf_counter()
        for k in range(n):
            os.pwrite(fd, k.to_bytes(8, "little"), 0)
            os.fsync(fd)
        return time.perf_counter() - t
    finally:
        os.close(fd)


def main() -> None:
    folder = Path(tempfile.mkdtemp(prefix="kinverify-bench-", dir=os.environ.get("BENCH_DIR")))
    mech = kv.load_mechanism(None)
    text = device_source_text(None)
    print(f"# kinverify store benchmark, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, Python {platform.python_version()}, SQLite "
          f"{sqlite3.sqlite_version}, folder {folder}\n")
    print("| operation | time | goal | floor in the same run |")
    print("| --- | ---: | ---: | --- |")
    db = folder / "commits.db"
    with connect(db, create=True) as engine:
        cid = new_campaign(engine, dataclasses.replace(plan_of(COMMITS)), device_name=mech.name,
                           device_kind=mech.kind, device_text=text, plan_source="bench")
        rows = planned_observations(engine, cid)
        t = time.perf_counter()
        for r in rows:
            record(engine, r.id, r.nominal, operator="bench")
        t_commit = time.perf_counter() - t
    t_fsync = fsync_floor(folder, COMMITS)
    print(f"| {COMMITS:,} observations committed, one transaction each | {t_commit:.2f} s "
          f"({COMMITS / t_commit:,.0f}/s) | - | {COMMITS:,} fsyncs {t_fsync:.2f} s: "
          f"x{t_commit / t_fsync:.1f} |")
    db = folder / "read.db"
    with connect(db, create=True) as engine:
        cid = new_campaign(engine, plan_of(READ), device_name=mech.name, device_kind=mech.kind,
                           device_text=text, plan_source="bench")
        now = utc_now()
        rows = planned_observations(engine, cid)
        with engine.begin() as conn:
            conn.execute(insert(observations), [
                {"planned_id": r.id, "measured_x": r.nominal[0] + 0.1,
                 "measured_y": r.nominal[1], "measured_z": r.nominal[2], "measured_at": now}
                for r in rows])
        best = min(_timed(lambda e=engine: measurement_set(e, cid)) for _ in range(3))
    con = sqlite3.connect(db)
    t = time.perf_counter()
    con.execute("SELECT p.run_order, p.point, p.nominal_x, p.nominal_y, p.nominal_z, "
                "o.measured_x, o.measured_y, o.measured_z FROM planned_observations p JOIN "
                "observations o ON o.planned_id = p.id").fetchall()
    t_raw = time.perf_counter() - t
    con.close()
    print(f"| a {READ:,}-observation campaign read into verify (MeasurementSet) | {best:.2f} s "
          f"| 2 s: {best / 2:.0%} | bare sqlite3 fetch {t_raw:.2f} s: x{best / t_raw:.1f} |")


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    main()
