"""The statistical hold's coverage study (issue 21, item 1), over many seeds; by hand.

Run:  .venv/bin/python bench/bench_calibration_coverage.py [SEEDS]   (default 110 per case)

For each case (postures, noise), simulated joint cutters off by up to 10 tolerances in every
parameter the campaign can identify, calibrated with the default options: the held-out rms on
2,000 fresh postures against the noise floor (the true device with a frame fitted to the same
campaign), and how often estimate +/- 2 standard errors covers the truth. Goals: every seed's
ratio <= 1.10, coverage >= 90 %. The suite runs the same study on a few seeds
(tests/test_calibration_holds.py); this is the study itself.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_calibration_holds import NAMES, study

CASES = [(1000, 0.02), (1000, 0.005), (200, 0.02), (60, 0.05), (30, 0.1)]


def main(seeds: int) -> int:
    print(f"{'postures':>8} {'noise mm':>8} {'seeds':>5} {'ratio median':>12} "
          f"{'ratio max':>9} {'coverage':>8} {'pairs':>6} {'s':>6}  deviated")
    worst = True
    for n, noise in CASES:
        t0 = time.perf_counter()
        ratios, covered, deviate = study(n, noise, seeds)
        r = np.array(ratios)
        ok = r.max() <= 1.10 and np.mean(covered) >= 0.90
        worst &= bool(ok)
        print(f"{n:>8} {noise:>8g} {seeds:>5} {np.median(r):>12.3f} {r.max():>9.3f} "
              f"{np.mean(covered):>8.1%} {len(covered):>6} {time.perf_counter() - t0:>6.0f}  "
              f"{', '.join(NAMES[i] for i in deviate) or '-'}{'' if ok else '  MISSED'}")
    return 0 if worst else 1


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 110))
