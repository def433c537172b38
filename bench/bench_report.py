"""Benchmark: a campaign of 10^6 observations through ``kinverify verify``.

Run by hand (never in CI):  .venv/bin/python bench/bench_report.py [OBSERVATIONS]

Budget (issue 13, item 11): <= 60 s and <= 2 GB of memory for 10^6 observations, and a
report that summarises (no 215 MB page, no 491 MB results.json). Beside the time, its floor
measured in the same run: numpy parsing the same CSV's numbers (``numpy.loadtxt``), the least
any reader of the file must do.
"""

from __future__ import annotations

import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CORNERS = [("6", "corner", 24.987, -0.0, 25.354), ("7", "corner", 22.617, 0.0, -45.517),
           ("8", "corner", -36.368, 0.0, -46.908), ("9", "corner", -33.941, 0.0, 25.797),
           ("10", "center", -2.927, 0.0, -9.005)]
BUDGET_S, BUDGET_GB = 60.0, 2.0


def write_campaign(path: Path, ids: list[str], roles: list[str], points: np.ndarray, reps: int,
                   rng: np.random.Generator) -> None:
    """A campaign of ``points`` (k, 3), mm, with ids and roles, ``reps`` replicates each (all
    points, then again), errors like the paper's."""
    k = len(points)
    idx = np.tile(np.arange(k), reps)
    nominal = points[idx]
    measured = nominal + np.array([0.2, 0.5, 0.6]) + 0.15 * rng.standard_normal(nominal.shape)
    replicate = np.repeat(np.arange(1, reps + 1), k)
    with path.open("w") as fh:
        fh.write("point,role,replicate,nominal_x,nominal_y,nominal_z,measured_x,measured_y,"
                 "measured_z\n")
        for i, r, a, b in zip(idx.tolist(), replicate.tolist(), nominal.tolist(),
                              measured.tolist(), strict=True):
            fh.write(f"{ids[i]},{roles[i]},{r},{a[0]:.3f},{a[1]:.3f},{a[2]:.3f},{b[0]:.3f},"
                     f"{b[1]:.3f},{b[2]:.3f}\n")


def write_paper_campaign(path: Path, n: int, rng: np.random.Generator) -> None:
    """The paper's five points, n // 5 replicates each."""
    write_campaign(path, [c[0] for c in CORNERS], [c[1] for c in CORNERS],
                   np.array([c[2:] for c in CORNERS]), n // 5, rng)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    folder = Path(tempfile.mkdtemp(prefix="kinverify-bench-", dir=os.environ.get("BENCH_DIR")))
    data = folder / "campaign.csv"
    write_paper_campaign(data, n, np.random.default_rng(0))
    print(f"# kinverify verify on {n:,} observations, {platform.machine()}, {os.cpu_count()} "
          f"CPUs, Python {platform.python_version()}, folder {folder}\n")
    t = time.perf_counter()
    np.loadtxt(data, delimiter=",", skiprows=1, usecols=range(2, 9))
    floor = time.perf_counter() - t
    out = folder / "report"
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "kinverify", "verify", str(data), "--out-dir",
                           str(out)], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        sys.exit(f"verify failed: {proc.stderr.strip()}")
    peak_gb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024**2
    size = {p.name: p.stat().st_size / 1e6 for p in (out / "report.html", out / "results.json")}
    figures = sum(p.stat().st_size for p in (out / "figures").iterdir()) / 1e6
    print("| measure | this run | budget | floor in the same run |")
    print("| --- | ---: | ---: | --- |")
    print(f"| wall time | {wall:.1f} s | {BUDGET_S:.0f} s ({wall / BUDGET_S:.2f} of it) | "
          f"numpy.loadtxt of the CSV {floor:.1f} s: x{wall / floor:.1f} |")
    print(f"| peak memory | {peak_gb:.2f} GB | {BUDGET_GB:.0f} GB ({peak_gb / BUDGET_GB:.2f} of "
          f"it) | the CSV {data.stat().st_size / 1e9:.2f} GB |")
    print(f"| report.html | {size['report.html']:.1f} MB | - | - |")
    print(f"| results.json | {size['results.json']:.2f} MB | - | - |")
    print(f"| figures/ | {figures:.1f} MB | - | - |")


if __name__ == "__main__":
    main()
