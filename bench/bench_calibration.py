"""Benchmark: the calibration's solve and the optimal pose design, on one core.

Run by hand (never in CI):  .venv/bin/python bench/bench_calibration.py

Goals (issue 10): 10 free mechanism parameters + 6 frame parameters on 1,000 observations in
<= 0.2 s; ``design --optimal 30`` from a 2,000-posture candidate grid in <= 2 s. Issue 21
(item 9): the whole ``kinverify calibrate`` of 1,000 observations (validation included) in
<= 1.5 s as a user runs it, with the BLAS threads the machine gives by default (the calibration
limits itself to one); its floor in the same run is the CLI's start-up (``kinverify --help``)
plus the library call in a warm process.

Beside each time, what the same run measures as its floor: the solve against the cost of the
residual and Jacobian evaluations scipy asked for (nfev x residuals + njev x Jacobian, timed
alone), so that the ratio is the solver's own overhead; the design against one Jacobian over
all candidates.
"""

from __future__ import annotations

import os

# the user's thread settings, before this script pins its own process to one thread (the CLI
# case runs with theirs); "-" for unset
os.environ.setdefault("KINVERIFY_BENCH_USER_OMP_NUM_THREADS",
                      os.environ.get("OMP_NUM_THREADS", "-"))
os.environ.setdefault("KINVERIFY_BENCH_USER_OPENBLAS_NUM_THREADS",
                      os.environ.get("OPENBLAS_NUM_THREADS", "-"))
os.environ.setdefault("KINVERIFY_BENCH_USER_MKL_NUM_THREADS",
                      os.environ.get("MKL_NUM_THREADS", "-"))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import math
import platform
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import scipy

import kinverify as kv
from kinverify.calibration import Problem, calibrate, observations
from kinverify.calibration.design import design_calibration
from kinverify.calibration.solver import fit
from kinverify.campaign.files import load_measurements, write_plan
from kinverify.campaign.simulate import simulate_measurements

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from calsim import ROTATION_DEG, TRANSLATION, campaign, plan_of, random_inputs

ROOT = Path(__file__).resolve().parent.parent
N_OBS = 1000
REPEAT = 7


def best(fn, repeat: int = REPEAT) -> float:
    fn()
    return min(timeit.repeat(fn, repeat=repeat, number=1))


def solve_case(mech: kv.PlanarMechanism, delta: np.ndarray, label: str) -> None:
    true = mech.with_parameters(mech.parameters.to_vector() + delta)
    m = campaign(mech, true, random_inputs(mech, N_OBS, seed=1), noise=0.01, seed=2,
                 frame="device")
    obs = observations(m, mech)
    free = list(range(len(mech.parameters)))
    problem = Problem(mech, obs, free)
    x0 = np.concatenate([np.zeros(6), mech.parameters.to_vector()])
    result = fit(problem, x0, loss="soft_l1", f_scale=0.01)
    t_fit = best(lambda: fit(problem, x0, loss="soft_l1", f_scale=0.01))
    t_res = best(lambda: problem.residuals(result.x), repeat=50)
    t_jac = best(lambda: problem.jacobian(result.x), repeat=50)
    # scipy's TRF evaluates the Jacobian once per accepted step: at most nfev times
    floor = result.nfev * (t_res + t_jac)
    t_cal = best(lambda: calibrate(mech, m, instrument_sigma=0.01, validate=False), repeat=3)
    print(f"| {label}: `fit`, {len(free)} parameters + 6 frame, {N_OBS} obs "
          f"| {t_fit * 1e3:.1f} | {t_fit / 0.2:.0%} | {result.nfev} evaluations, "
          f"{floor * 1e3:.1f} ms of model time: overhead x{t_fit / floor:.2f} |")
    cal = calibrate(mech, m, instrument_sigma=0.01, validate=False)
    holds = sum(1 for r in cal.identifiability.held.values() if "noise alone" in r)
    print(f"| {label}: `calibrate` (identifiability, holds, covariance; no validation) "
          f"| {t_cal * 1e3:.1f} | - | {len(obs)} obs; {holds + 4} solves: the frame alone, a "
          f"least-squares and a robust one for the spread, one per statistical hold ({holds}), "
          f"the last; {t_cal / (holds + 4) * 1e3:.0f} ms each |")


def _user_env() -> dict[str, str]:
    """The environment with the user's thread settings (as before this script set its own)."""
    env = dict(os.environ)
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        user = env.pop(f"KINVERIFY_BENCH_USER_{name}", "-")
        if user == "-":
            env.pop(name, None)
        else:
            env[name] = user
    return env


def _wall(args: list[str], env: dict[str, str]) -> float:
    """Wall time (s) of a command in a fresh process."""
    t = time.perf_counter()
    subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                   check=True)
    return time.perf_counter() - t


def cli_case(cutter: kv.PlanarMechanism, delta: np.ndarray) -> None:
    """``kinverify calibrate`` on a 1000-observation campaign file, as a user runs it (their
    BLAS threads), against its floor measured here: the CLI's start-up and the library call."""
    true = cutter.with_parameters(cutter.parameters.to_vector() + delta)
    plan = plan_of(cutter, random_inputs(cutter, N_OBS, seed=1), frame="home")
    measured = simulate_measurements(plan, true, np.random.default_rng(2),
                                     rotation_deg=ROTATION_DEG, translation=TRANSLATION,
                                     noise=0.01)
    exe = str(Path(sys.executable).with_name("kinverify"))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "calibration_1000.csv"
        write_plan(plan, path, measured=measured)
        m = load_measurements(path)
        t_lib = best(lambda: calibrate(cutter, m, instrument_sigma=0.01), repeat=3)
        args = [exe, "calibrate", str(path), "--instrument-sigma", "0.01"]
        env = _user_env()
        t_cli = min(_wall(args, env) for _ in range(3))
        t_start = min(_wall([exe, "--help"], env) for _ in range(3))
    threads = env.get("OPENBLAS_NUM_THREADS", "the default")
    floor = t_start + t_lib
    print(f"| joint cutter: `kinverify calibrate`, {N_OBS} obs (validation included; BLAS "
          f"threads: {threads}) | {t_cli * 1e3:.0f} | {t_cli / 1.5:.0%} of 1.5 s | floor "
          f"{floor * 1e3:.0f} ms: start-up (`--help`) {t_start * 1e3:.0f} ms + the library "
          f"call {t_lib * 1e3:.0f} ms; x{t_cli / floor:.2f} of it |")


def design_case(mech: kv.PlanarMechanism, label: str) -> None:
    for criterion in ("D", "A", "E"):
        t = best(lambda c=criterion: design_calibration(mech, 30, criterion=c,
                                                        instrument_sigma=0.01), repeat=3)
        d = design_calibration(mech, 30, criterion=criterion, instrument_sigma=0.01)
        print(f"| {label}: `design --optimal 30 --criterion {criterion}` | {t * 1e3:.0f} | "
              f"{t / 2.0:.0%} | {d.candidates} candidates, {len(d.base) - 6} parameters |")


def main() -> None:
    print(f"kinverify {kv.__version__}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"Python {platform.python_version()}, {platform.machine()}; one BLAS thread; best "
          f"of {REPEAT}\n")
    print("| case | ms | of the budget | notes |")
    print("| --- | ---: | ---: | --- |")
    five_bar = kv.load_mechanism(ROOT / "examples" / "five_bar.toml")
    solve_case(five_bar, np.array([0.15, -0.1, 0.2, 0.05, -0.3, 0.25, 0.4, -0.35,
                                   math.radians(0.08), math.radians(-0.05)]), "five-bar")
    cutter = kv.load_mechanism(None)
    solve_case(cutter, np.array([0.02, -0.02, 0.35, -0.3, 0.01, 0.0, 0.0, 2e-7, 3.0, -60.0]),
               "joint cutter")
    cli_case(cutter, np.array([0.02, -0.02, 0.35, -0.3, 0.01, 0.0, 0.0, 2e-7, 3.0, -60.0]))
    design_case(five_bar, "five-bar")
    design_case(cutter, "joint cutter")


if __name__ == "__main__":
    main()
