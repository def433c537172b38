"""Benchmark: `kinverify verify` on campaigns of many points, figures included.

Run by hand (never in CI):  .venv/bin/python bench/bench_verify_scale.py

Goals (issue 22, item 6): 40,000 points x 5 replicates in <= 60 s and <= 2 GB; 10^6
observations of 10^5 points in <= 120 s. Each case is a fresh process (bench/_peak.py: its
peak memory is its own high-water mark, VmHWM; the forked figure encoder's pages are its
own); beside the time, its floor measured in the same run: numpy parsing the same CSV's
numbers (``numpy.loadtxt``), the least any reader of the file must do. The campaigns are
random points in the default device's workspace, errors like the paper's
(``bench_report.write_campaign``).
"""

from __future__ import annotations

import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from _peak import run
from bench_report import write_campaign

#: (points, replicates, seconds, GB or None): the goals.
CASES = ((40_000, 5, 60.0, 2.0), (100_000, 10, 120.0, None))


def campaign(path: Path, points: int, reps: int, rng: np.random.Generator) -> None:
    """``points`` random points of the default device's workspace (home frame, mm), ``reps``
    replicates each."""
    nominal = np.column_stack([rng.uniform(-36, 25, points), np.zeros(points),
                               rng.uniform(-47, 26, points)])
    write_campaign(path, [f"P{k}" for k in range(points)], ["other"] * points, nominal, reps,
                   rng)



def main() -> None:
    folder = Path(tempfile.mkdtemp(prefix="kinverify-scale-", dir=os.environ.get("BENCH_DIR")))
    print(f"# kinverify verify on many points, {platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}\n")
    print("| campaign | wall time | of the goal | peak memory | of the goal | floor: "
          "numpy.loadtxt of the CSV | report.html | results.json |")
    print("| --- | ---: | ---: | ---: | ---: | --- | ---: | ---: |", flush=True)
    rng = np.random.default_rng(0)
    missed = 0
    try:
        for points, reps, goal_s, goal_gb in CASES:
            data = folder / f"points_{points}_x{reps}.csv"
            campaign(data, points, reps, rng)
            t = time.perf_counter()
            np.loadtxt(data, delimiter=",", skiprows=1, usecols=range(2, 9))
            floor = time.perf_counter() - t
            out = folder / f"report_{points}"
            wall, peak = run(["verify", str(data), "--out-dir", str(out)])
            met = wall <= goal_s and (goal_gb is None or peak <= goal_gb)
            missed += not met
            print(f"| {points:,} points x {reps} ({points * reps:,} observations) | "
                  f"{wall:.1f} s | {wall / goal_s:.2f} of {goal_s:.0f} s | {peak:.2f} GB | "
                  + (f"{peak / goal_gb:.2f} of {goal_gb:.0f} GB" if goal_gb else "-")
                  + f" | {floor:.1f} s: x{wall / floor:.1f} | "
                  f"{(out / 'report.html').stat().st_size / 1e6:.1f} MB | "
                  f"{(out / 'results.json').stat().st_size / 1e6:.0f} MB |", flush=True)
            shutil.rmtree(out, ignore_errors=True)
            data.unlink()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"\ngoals met: {len(CASES) - missed} of {len(CASES)}")


if __name__ == "__main__":
    main()
