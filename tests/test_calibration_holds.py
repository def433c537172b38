"""The statistical hold on devices far out of tolerance: a coverage study over seeds.

Simulated joint cutters off by up to 10 tolerances in every parameter the campaign can
identify (structurally in the base set, and a 10-tolerance change at least 3 noise standard
errors with every base-set parameter free), measured through a misaligned frame; with the
default options the calibrated device must predict fresh postures (2,000, never seen by the
fit) within 10 % of the noise floor, and estimate +/- 2 standard errors must cover the truth in
at least 90 % of the (seed, parameter) pairs. The noise floor is what the true device achieves
with a measuring frame fitted to the same campaign: no calibration can do better.

The same study over 110 seeds per case is ``bench/bench_calibration_coverage.py``.
"""

from __future__ import annotations

import numpy as np

import kinverify as kv
from calsim import campaign, random_inputs
from kinverify.calibration import Problem, analyse, calibrate, observations
from kinverify.calibration.problem import candidate_parameters
from kinverify.calibration.solver import fit, scales_of

CUTTER = kv.load_mechanism(None)
NAMES = CUTTER.parameters.names
TOL = np.array([p.tolerance for p in CUTTER.parameters])


def identifiable(q: np.ndarray, noise: float) -> list[int]:
    """The parameters whose 10-tolerance change postures ``q`` tell at >= 3 noise SEs."""
    obs = observations(campaign(CUTTER, CUTTER, q, noise=0.0, seed=0), CUTTER)
    cand, _ = candidate_parameters(CUTTER, (), ())
    nominal = CUTTER.parameters.to_vector()
    probe = Problem(CUTTER, obs, cand)
    ident = analyse(probe.jacobian(np.r_[np.zeros(6), nominal[cand]]), probe.names,
                    scales_of(probe), len(obs))
    base = [i for i in cand if NAMES[i] in ident.base]
    jac = Problem(CUTTER, obs, base).jacobian(np.r_[np.zeros(6), nominal[base]])
    se = noise * np.sqrt(np.diag(np.linalg.inv(jac.T @ jac)))[6:]
    return [i for k, i in enumerate(base) if 10 * TOL[i] >= 3 * se[k]]


def one_seed(n: int, noise: float, seed: int, deviate: list[int]) -> tuple[float, list[bool]]:
    """(held-out rms / noise floor, coverage of each estimated parameter) of one device."""
    rng = np.random.default_rng(seed)
    delta = np.zeros(len(NAMES))
    delta[deviate] = rng.uniform(-10.0, 10.0, len(deviate)) * TOL[deviate]
    true = CUTTER.with_parameters(CUTTER.parameters.to_vector() + delta)
    m = campaign(CUTTER, true, random_inputs(CUTTER, n, seed=seed + 1), noise=noise,
                 seed=seed + 1000)
    cal = calibrate(CUTTER, m, instrument_sigma=noise, validate=False)
    fresh = observations(campaign(CUTTER, true, random_inputs(CUTTER, 2000, seed=seed + 5),
                                  noise=noise, seed=seed + 7), CUTTER)
    frame = np.r_[np.radians(cal.frame["rotation_deg"]), cal.frame["translation"]]
    calibrated = fresh.measured - Problem(cal.calibrated, fresh, []).predict(frame)
    floor_frame = fit(Problem(true, observations(m, CUTTER), []), np.zeros(6), loss="linear",
                      f_scale=1.0).x
    floor = fresh.measured - Problem(true, fresh, []).predict(floor_frame)
    ratio = float(np.sqrt(np.mean(calibrated ** 2) / np.mean(floor ** 2)))
    covered = [abs(p.estimate - true.parameters[name].nominal) <= 2 * p.std_error
               for name, p in cal.parameters.items() if not p.held]
    return ratio, covered


def study(n: int, noise: float, seeds: int) -> tuple[list[float], list[bool], list[int]]:
    """One case over ``seeds`` devices: each seed's ratio, the coverage of every estimate,
    and the parameters deviated."""
    deviate = identifiable(random_inputs(CUTTER, n, seed=99), noise)
    ratios, covered = [], []
    for seed in range(seeds):
        ratio, cov = one_seed(n, noise, seed, deviate)
        ratios.append(ratio)
        covered += cov
    return ratios, covered, deviate


CASES = [(1000, 0.02, 16), (1000, 0.005, 12), (200, 0.02, 20), (30, 0.1, 40)]


def test_devices_far_out_of_tolerance_reach_the_noise_floor_and_are_covered():
    """Every seed's held-out rms within 10 % of its floor; estimate +/- 2 standard errors
    covering the truth in >= 90 % of the (seed, parameter) pairs of each case with 100 pairs
    or more, and of all cases together (a case of few estimates, 30 postures at 0.1 mm, is
    judged with the others: 40 pairs cannot tell 90 % from 95 %)."""
    pooled = []
    for n, noise, seeds in CASES:
        ratios, covered, _ = study(n, noise, seeds)
        assert max(ratios) <= 1.10, (n, noise, ratios)
        if len(covered) >= 100:
            assert np.mean(covered) >= 0.90, (n, noise, np.mean(covered), len(covered))
        pooled += covered
    assert np.mean(pooled) >= 0.90, (np.mean(pooled), len(pooled))


def test_the_issues_device_estimates_what_the_data_move_and_says_which_test_kept_it():
    """R and L off by 0.4 and -0.5 mm, 1000 postures, 0.02 mm noise: R's noise standard error
    exceeds its tolerance, but the data place it many standard errors from nominal: it is
    estimated (the old rule held it, and L2, R1 and e2_offset absorbed it)."""
    delta = np.zeros(len(NAMES))
    delta[NAMES.index("R")], delta[NAMES.index("L")] = 0.4, -0.5
    true = CUTTER.with_parameters(CUTTER.parameters.to_vector() + delta)
    m = campaign(CUTTER, true, random_inputs(CUTTER, 1000, seed=2), noise=0.02, seed=1001)
    cal = calibrate(CUTTER, m, instrument_sigma=0.02, validate=False)
    assert {"R", "L"} <= set(cal.estimated)
    r = cal.parameters["R"]
    assert r.std_error_noise > CUTTER.parameters["R"].standard_uncertainty
    assert "Wald test" in r.reason and "estimated, not held" in r.reason
    for name in ("R", "L", "L2", "R1"):
        p = cal.parameters[name]
        if not p.held:
            assert abs(p.estimate - true.parameters[name].nominal) <= 3 * p.std_error, name
    for name, reason in cal.identifiability.held.items():
        if "noise alone" in reason:   # a statistical hold names both tests and their p
            assert "Wald test" in reason and "likelihood ratio test" in reason, name
