"""A calibration's result in the uncertainty budget (issue 21, item 5), and the calibration on
one BLAS thread (item 9).

The budget of a corrected device must see that an estimate absorbs part of a held parameter's
true deviation from nominal: the two are correlated, cov = G Sigma_h with G the sensitivity of
the estimates to the held value. The reference here is re-derived independently of the code's
least-squares formula: G by central differences of whole re-fits with the held value moved,
the point's covariance by J Sigma_full J^T over every uncertain parameter and the commanded
inputs' quantisation.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import kinverify as kv
from calsim import campaign, random_inputs
from clitools import run
from kinverify.calibration import Problem, calibrate, observations
from kinverify.calibration.export import export_calibration
from kinverify.calibration.solver import fit
from kinverify.calibration_record import CalibrationRecord
from kinverify.uncertainty import gum, monte_carlo, position_budget

#: true - nominal of the README's worked example (examples/make_calibration_examples.py)
TRUE_MINUS_NOMINAL = {"R": 0.02, "L": -0.02, "L2": 0.35, "R1": -0.30, "r1_home": 0.01,
                      "kappa2": 2.0e-7, "e1_offset": 3.0, "e2_offset": -60.0}


@pytest.fixture(scope="module")
def cutter() -> kv.JointCutter:
    return kv.load_mechanism(None)


@pytest.fixture(scope="module")
def calibrated(cutter, tmp_path_factory):
    """A least-squares calibration of the default joint cutter off as in the README's example
    (R and L held by the statistical hold, their tolerances reaching L2, R1, e2_offset), its
    corrected device file, and the campaign's observations."""
    delta = np.array([TRUE_MINUS_NOMINAL.get(n, 0.0) for n in cutter.parameters.names])
    true = cutter.with_parameters(cutter.parameters.to_vector() + delta)
    m = campaign(cutter, true, random_inputs(cutter, 60, seed=31), noise=0.01, seed=32)
    cal = calibrate(cutter, m, instrument_sigma=0.01, loss="linear", validate=False)
    folder = tmp_path_factory.mktemp("cal")
    data = folder / "campaign.csv"
    data.write_text("the campaign's bytes, for its hash\n")
    out = folder / "corrected.toml"
    export_calibration(cal, out, campaign=data, date="2026-12-14", force=True,
                       campaign_frame=m.frame)
    return cal, kv.load_mechanism(out), observations(m, cutter), out


@pytest.fixture(scope="module")
def record(calibrated):
    """The corrected device file's [calibration] record, as the device reads it."""
    return kv.load_device(calibrated[3]).calibration


def _refit_sensitivity(cutter, cal, obs, name):
    """d(estimates)/d(held value) by central differences of two least-squares re-fits with the
    held parameter moved by +/- its standard uncertainty (the frame re-fitted too)."""
    params = cutter.parameters
    free = [params.index(n) for n in cal.estimated]
    h = params.index(name)
    step = params[name].standard_uncertainty
    out = []
    for sign in (1.0, -1.0):
        theta = params.to_vector()
        theta[h] += sign * step
        moved = cutter.with_parameters(theta)
        problem = Problem(moved, obs, free)
        x0 = np.concatenate([problem.initial_frame(), theta[free]])
        result = fit(problem, x0, loss="linear", f_scale=1.0)
        assert result.success
        out.append(result.x[6:])
    return (out[0] - out[1]) / (2.0 * step)


def _reference_covariance(cutter, cal, obs, corrected, q):
    """The point's covariance (device frame, mm^2) at q, J Sigma_full J^T: the estimates with
    their covariance, every other uncertain parameter with its standard uncertainty and its
    cross-covariance with the estimates from re-fits, and the inputs' quantisation."""
    params = cutter.parameters
    held = [p.name for p in params if p.name not in cal.estimated and p.uncertain]
    names = [*cal.estimated, *held]
    k = len(cal.estimated)
    # each hold counted with the uncertainty the calibration gave it (its tolerance's, or the
    # part of its change the noise does not explain added)
    u_held = np.array([cal.held_uncertainty.get(n, params[n].standard_uncertainty)
                       for n in held])
    g = np.column_stack([_refit_sensitivity(cutter, cal, obs, n) for n in held])   # (k, h)
    sigma = np.zeros((len(names), len(names)))
    sigma[:k, :k] = cal.covariance
    sigma[k:, k:] = np.diag(u_held**2)
    sigma[:k, k:] = g * u_held**2
    sigma[k:, :k] = sigma[:k, k:].T
    jp = corrected.jacobian_params(q)[:, [params.index(n) for n in names]]           # (2, n)
    ji = corrected.jacobian_inputs(q)                                                 # (2, 2)
    u_steps = np.array([s / 2.0 / math.sqrt(3.0) for s in corrected.command_resolution])
    uncorrelated = sigma.copy()
    uncorrelated[:k, k:] = uncorrelated[k:, :k] = 0.0
    steps = ji @ np.diag(u_steps**2) @ ji.T
    return jp @ sigma @ jp.T + steps, jp @ uncorrelated @ jp.T + steps


def test_the_calibration_keeps_the_cross_covariance_with_the_held_parameters(cutter,
                                                                             calibrated):
    """Calibration.held_covariance is G Sigma_h, G from re-fits with the held value moved."""
    cal, _, obs, _ = calibrated
    assert {"R", "L"} <= set(cal.held_correlated)
    assert cal.held_covariance.shape == (len(cal.estimated), len(cal.held_correlated))
    for j, name in enumerate(cal.held_correlated):
        u = cal.held_uncertainty[name]
        assert u >= cutter.parameters[name].standard_uncertainty
        expected = _refit_sensitivity(cutter, cal, obs, name) * u**2
        scale = np.sqrt(np.diag(cal.covariance)) * u
        assert np.allclose(cal.held_covariance[:, j] / scale, expected / scale, atol=2e-4), name
    doc = cal.as_dict()["held_covariance"]
    assert doc["held"] == list(cal.held_correlated)
    assert np.allclose(doc["matrix"], cal.held_covariance)


def test_the_budget_of_a_corrected_device_is_the_joint_linear_propagation(cutter, calibrated,
                                                                          record):
    """At postures over the workspace, the GUM's covariance of the point from the corrected
    device's budget is J Sigma_full J^T (to the six digits the file keeps), and it differs
    measurably from the one that takes estimates and held parameters as independent (what the
    budget did before: the point's u off by more than 5 % somewhere)."""
    cal, corrected, obs, _ = calibrated
    budget = position_budget(corrected, record)
    assert budget.correlated
    q = random_inputs(cutter, 12, seed=33)
    off = []
    for qi in q:
        full, independent = _reference_covariance(cutter, cal, obs, corrected, qi)
        got = gum(corrected, budget, qi).covariance
        assert np.allclose(got, full, rtol=2e-3, atol=2e-3 * np.abs(full).max()), qi
        off.append(np.sqrt(np.diag(independent) / np.diag(full)) - 1.0)
    assert np.abs(off).max() > 0.05


def test_the_monte_carlo_draws_the_held_parameters_with_the_estimates(cutter, calibrated,
                                                                     record):
    """The Monte Carlo of the same budget gives the joint propagation's standard uncertainty
    (the model is nearly linear over these tolerances), not the independent one's."""
    cal, corrected, obs, _ = calibrated
    budget = position_budget(corrected, record)
    q = random_inputs(cutter, 12, seed=33)
    ratios = []
    for qi in q:
        full, independent = _reference_covariance(cutter, cal, obs, corrected, qi)
        ratios.append(np.sqrt(np.diag(independent) / np.diag(full)))
    ratios = np.array(ratios)
    qi = q[int(np.argmax(np.abs(ratios - 1.0).max(axis=1)))]
    full, independent = _reference_covariance(cutter, cal, obs, corrected, qi)
    mc = monte_carlo(corrected, budget, qi, trials=200_000, seed=4, workers=1)
    u_full, u_ind = np.sqrt(np.diag(full)), np.sqrt(np.diag(independent))
    assert np.allclose(mc.std, u_full, rtol=0.01)
    assert np.abs(mc.std / u_ind - 1.0).max() > 0.04


def test_held_parameters_correlated_with_estimates_enter_as_normal(calibrated, record):
    """A correlated input must be normal: R and L, bands in the file, enter with their
    standard uncertainty, normal, and say why; a held parameter the estimates do not absorb
    keeps its rectangle."""
    cal, corrected, _, _ = calibrated
    by = {i.name: i for i in position_budget(corrected, record).inputs}
    for name in ("R", "L"):
        assert by[name].distribution == "normal"
        # the uncertainty the hold was counted with: the tolerance's, or the larger change
        # the data suggested (a statistical hold), to the file's six digits
        assert by[name].u == pytest.approx(cal.held_uncertainty[name], rel=1e-5)
        assert by[name].u >= 0.1 / math.sqrt(3.0) * (1 - 1e-6)
        assert "held by the calibration" in by[name].source
    assert record.held_correlated
    plain = position_budget(corrected, CalibrationRecord.from_table(
        {k: v for k, v in record.as_table().items()
         if k not in ("held_correlated", "held_correlation", "held_uncertainty")},
        "plain", corrected.parameters, corrected.frames))
    assert {i.name: i for i in plain.inputs}["R"].distribution == "rectangular"
    assert not np.abs(plain.correlation[:3, 3:]).any()


def test_an_edited_held_correlation_is_refused_by_name(calibrated, tmp_path, capsys):
    _, _, _, out = calibrated
    text = out.read_text()
    line = next(x for x in text.splitlines() if x.startswith("held_correlation = "))
    for bad, message in ((line.replace("[[", "[[2.5, ", 1), r"held_correlation = .*must be"),
                         (re.sub(r"\[\[[-0-9.e]+", "[[1.5", line, count=1),
                          "not a correlation matrix"),
                         ('held_correlation = [[0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9], '
                          '[0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9], '
                          '[0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9]]', "not a correlation matrix")):
        broken = tmp_path / "broken.toml"
        broken.write_text(text.replace(line, bad))
        with pytest.raises(kv.DeviceFileError, match=message):
            kv.load_mechanism(broken)       # checked once, as the file is read
        code, _, err = run(capsys, "uncertainty", "--device", broken, "--at", "0,300")
        assert code == 2 and "calibration.held_correlat" in err and "\n" not in err.strip()
    line = next(x for x in text.splitlines() if x.startswith("held_uncertainty = "))
    for bad in (re.sub(r"\[[-0-9.e]+", "[-1.0", line, count=1), "held_uncertainty = [0.1]",
                re.sub(r"\[[-0-9.e]+", "[true", line, count=1)):
        broken = tmp_path / "u.toml"
        broken.write_text(text.replace(line, bad))
        with pytest.raises(kv.DeviceFileError,
                           match=r"held_uncertainty = .*must be \d+ positive"):
            kv.load_mechanism(broken)
    unknown = tmp_path / "unknown.toml"
    unknown.write_text(text.replace('held_correlated = ["R"', 'held_correlated = ["L2"'))
    with pytest.raises(kv.DeviceFileError, match=r"held_correlated = .*must list held "
                                                 "parameters"):
        kv.load_mechanism(unknown)


# ------------------------------------------------------------------ one BLAS thread
def test_the_calibration_runs_on_one_blas_thread(cutter, monkeypatch):
    """Every solve of a calibration, its validation folds' too, sees a BLAS limit of one thread,
    whatever the limit outside (set to 2 here); the limit outside is back afterwards."""
    import threadpoolctl

    import kinverify.calibration.fit as fit_module
    import kinverify.calibration.validation as validation_module

    seen: list[int] = []

    def spy(solve):
        def wrapped(*args, **kwargs):
            seen.extend(int(i["num_threads"]) for i in threadpoolctl.threadpool_info()
                        if i["user_api"] == "blas")
            return solve(*args, **kwargs)
        return wrapped

    monkeypatch.setattr(fit_module, "fit", spy(fit_module.fit))
    monkeypatch.setattr(validation_module, "fit", spy(validation_module.fit))
    m = campaign(cutter, cutter, random_inputs(cutter, 20, seed=34), noise=0.01, seed=35)
    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
        calibrate(cutter, m, instrument_sigma=0.01, folds=2)
        after = [int(i["num_threads"]) for i in threadpoolctl.threadpool_info()
                 if i["user_api"] == "blas"]
    assert seen and set(seen) == {1}
    assert after and set(after) == {2}


def test_a_calibration_does_not_import_the_analysis_libraries():
    """The calibration's starting frame needs the registration only: importing it (and the
    calibration) loads neither statsmodels nor pandas (a second of the CLI's 1.5 s)."""
    import subprocess
    import sys

    code = ("import sys\nimport kinverify.calibration.fit\n"
            "from kinverify.verification.registration import register\n"
            "from kinverify.verification import register as again\nassert register is again\n"
            "print(sorted(m for m in ('statsmodels', 'pandas') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
