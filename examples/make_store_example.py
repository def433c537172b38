"""Write ``line3_readings.txt``: what a measuring instrument would send, one ``x y z`` line per
observation, for the plan ``kinverify design --seed 1`` makes for the default device (the
README's walk through a stored campaign).

    .venv/bin/python examples/make_store_example.py [--out DIR]   (default: examples/)

The readings are synthetic: the default joint cutter with L2 0.35 mm long and R1 0.30 mm
short, seen through a frame tilted by 0.2 deg about z and shifted by 0.3 mm in x, with 0.02 mm
of Gaussian noise (seed 2026). The same seed gives the same file, byte for byte.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

import kinverify as kv
from kinverify.campaign.design import design_campaign
from kinverify.campaign.simulate import simulate_measurements

SEED = 2026


def readings_text() -> str:
    mech = kv.load_mechanism(None)
    plan = dataclasses.replace(design_campaign(mech, replicates=5, center=5,
                                               rng=np.random.default_rng(1)), seed=1)
    theta = mech.parameters.to_vector().copy()
    names = list(mech.parameters.names)
    theta[names.index("L2")] += 0.35
    theta[names.index("R1")] -= 0.30
    measured = simulate_measurements(plan, mech.with_parameters(theta),
                                     np.random.default_rng(SEED), rotation_deg=(0, 0, 0.2),
                                     translation=(0.3, 0, 0), noise=0.02)
    lines = ["# synthetic readings for `kinverify design --seed 1` on the default device "
             "(examples/make_store_example.py)"]
    lines += [f"{x:.4f} {y:.4f} {z:.4f}" for x, y, z in measured]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent)
    out = ap.parse_args().out / "line3_readings.txt"
    out.write_text(readings_text())
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
