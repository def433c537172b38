"""The regularised calibration (issue 24, item 5): a Gaussian prior on the parameters, solved
as the maximum a posteriori estimate; the regularised model's widths chosen as ``auto`` chooses
a model, every candidate scored on the same folds; on a simulated arm of known truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import kinverify as kv
from clitools import run, run_json
from kinverify.calibration.models import PRIOR_WIDTHS, TIE, calibrate_model, prior_scale
from kinverify.calibration.problem import Problem, observations
from kinverify.calibration.solver import fit
from kinverify.errors import InvalidInputError
from test_robot_calibration import _arm_files, _session

pytest.importorskip("pinocchio", reason="URDF robots need pinocchio (kinverify[urdf])")


def _arm(tmp_path: Path, sigma: float = 0.05) -> tuple[Path, object, Path, Path]:
    """An arm whose true placements are off by a few tenths of a mm and mrad everywhere: the
    full model's case, a training and a validation session."""
    device = _arm_files(tmp_path, "A = [10.0, 0.0, 5.0]")
    robot = kv.load_device(device).mechanism
    rng = np.random.default_rng(11)
    values = robot.parameters.to_vector()
    for k, p in enumerate(robot.parameters):
        if p.name.startswith("j"):
            values[k] += rng.normal(0, 0.3 if p.unit == "mm" else 3e-4)
    truth = robot.with_parameters(values)
    _session(tmp_path / "train.csv", robot, truth, rng.uniform(-2.5, 2.5, (30, 3)), rng, sigma)
    _session(tmp_path / "val.csv", robot, truth, rng.uniform(-2.5, 2.5, (20, 3)), rng, sigma)
    return device, robot, tmp_path / "train.csv", tmp_path / "val.csv"


def _problem(tmp_path: Path) -> tuple[Problem, np.ndarray]:
    device, robot, train, _ = _arm(tmp_path)
    m = kv.load_measurements(train, device=device)
    free = [robot.parameters.names.index(n) for n in ("j2.offset", "j3.dx", "j2.dry",
                                                      "marker.A.x")]
    problem = Problem(robot, observations(m, robot), free)
    return problem, np.concatenate([problem.initial_frame(), problem.theta[free]])


def test_the_prior_s_estimate_is_the_posterior_mode(tmp_path):
    problem, x0 = _problem(tmp_path)
    widths = np.array([2e-4, 0.1, 1e-4, np.inf])   # the marker: no prior
    f = 0.05
    got = fit(problem, x0, loss="linear", f_scale=f, prior=widths)
    # stationary: the data's pull J^T r balances the prior's f^2 (theta - centre) / width^2
    # parameter by parameter, and is zero on the frame and the marker (independent of scipy)
    pull = -got.jacobian.T @ got.residuals
    centre = problem.theta[problem.free]
    want = np.concatenate([np.zeros(6), f**2 * (got.x[6:] - centre) / widths**2])
    scale = np.abs(got.jacobian).sum(axis=0) * np.abs(got.residuals).max()
    np.testing.assert_allclose(pull, want, atol=1e-6 * scale.max())
    assert np.all(np.abs(got.x[6:9] - centre[:3]) > 0)          # the data did move them
    # the posterior covariance with the noise the residuals show: (J^T J / s^2 + W^-2)^-1, so
    # that no standard error exceeds its prior's width
    information = np.diag(np.concatenate([np.zeros(6), 1 / widths**2]))
    s2 = np.sum(got.residuals**2) / (got.residuals.size - problem.size)
    np.testing.assert_allclose(got.covariance, np.linalg.inv(
        got.jacobian.T @ got.jacobian / s2 + information), rtol=1e-9)
    assert np.all(np.sqrt(np.diag(got.covariance))[6:9] < widths[:3])


def test_a_wide_prior_is_no_prior_and_a_narrow_one_holds_the_centre(tmp_path):
    problem, x0 = _problem(tmp_path)
    free = fit(problem, x0, loss="linear", f_scale=0.05)
    wide = fit(problem, x0, loss="linear", f_scale=0.05, prior=np.full(4, 1e9))
    np.testing.assert_allclose(wide.x, free.x, atol=1e-7)
    narrow = fit(problem, x0, loss="linear", f_scale=0.05, prior=np.full(4, 1e-12))
    np.testing.assert_allclose(narrow.x[6:], problem.theta[problem.free], atol=1e-9)
    # and the prior's widths order the shrinkage: a narrower prior, a smaller change
    changes = [np.abs(fit(problem, x0, loss="linear", f_scale=0.05,
                          prior=np.array([w, 1e3 * w, w, np.inf])).x[6] - problem.theta[
                              problem.free[0]]) for w in (1e-5, 1e-4, 1e-3)]
    assert changes[0] < changes[1] < changes[2]


def test_the_regularised_model_chooses_its_width_on_the_validation_session(tmp_path, capsys):
    device, robot, train, val = _arm(tmp_path)
    out = tmp_path / "corrected.toml"
    doc = run_json(capsys, "calibrate", train, "--device", device, "--model", "regularised",
                   "--validate", val, "--loss", "linear", "--instrument-sigma", "0.05",
                   "--folds", "0", "--out", out, "--date", "2026-12-25")
    model = doc["model"]
    widths = {float(k): v for k, v in model["prior_widths"].items()}
    assert tuple(widths) == PRIOR_WIDTHS
    low = min(widths.values())
    assert model["prior_width"] == max(k for k, v in widths.items() if v <= low * (1 + TIE))
    session = doc["validation"]["sessions"][0]
    assert session["calibrated_rms"] == pytest.approx(widths[model["prior_width"]], rel=1e-12)
    assert "regularised model (prior width" in model["why"] and "validation session" in model["why"]
    # the prior: on every estimate but the registration's (the marker), its width the chosen
    # multiple of the parameter's scale (1 mm, 1 mrad: the arm states no tolerance)
    # the markers and the offsets as free as in the offsets model: the prior's centre is the
    # device's (the placements' errors zero), whatever the data, and the k-fold stays honest
    prior = doc["prior"]
    assert prior and not any(n.startswith("marker.") or n.endswith(".offset") for n in prior)
    assert {n for n in doc["estimated"] if n.endswith(".offset")}
    for name, width in prior.items():
        assert width == pytest.approx(model["prior_width"] * prior_scale(
            robot.parameters[name]), rel=1e-12)
    assert {prior_scale(robot.parameters[n]) for n in prior} <= {1.0, 1e-3}
    # the corrected device file says its estimates are a prior's (degrees for an angle)
    record = kv.load_device(out).calibration
    assert record is not None and list(record.get("prior")) == list(prior)
    want = [w * (180 / np.pi if robot.parameters[n].unit == "rad" else 1.0)
            for n, w in prior.items()]
    np.testing.assert_allclose(record.get("prior_std"), want, rtol=1e-5)
    # the truth is a few tenths everywhere: the regularised model beats the offsets one
    offsets = run_json(capsys, "calibrate", train, "--device", device, "--model", "offsets",
                       "--validate", val, "--loss", "linear", "--instrument-sigma", "0.05",
                       "--folds", "0")
    assert session["calibrated_rms"] < 0.5 * offsets["validation"]["sessions"][0][
        "calibrated_rms"]


def test_auto_scores_every_candidate_on_the_same_folds(tmp_path):
    device, robot, train, _ = _arm(tmp_path)
    m = kv.load_measurements(train, device=device)
    options = dict(loss="linear", instrument_sigma=0.05, folds=5)
    _, auto = calibrate_model(robot, m, "auto", rng=np.random.default_rng(3), **options)
    assert set(auto.scores) == {"registration", "offsets", "full", "significant",
                                "regularised"}
    for model in ("offsets", "full"):
        alone, _ = calibrate_model(robot, m, model, rng=np.random.default_rng(3), **options)
        assert auto.scores[model] == alone.validation.kfold.calibrated_rms
    again = calibrate_model(robot, m, "auto", rng=np.random.default_rng(3), **options)[1]
    assert again.scores == auto.scores and again.widths == auto.widths
    assert auto.by == "the training session's k-fold held-out points"


def test_a_prior_on_an_unknown_parameter_or_of_a_bad_width_is_refused(tmp_path):
    device, _, train, _ = _arm(tmp_path)
    m = kv.load_measurements(train, device=device)
    with pytest.raises(InvalidInputError, match=r"'j9\.dx', not a parameter of arm"):
        kv.calibrate(m, device, prior={"j9.dx": 1.0})
    for bad in (0.0, -1.0, float("nan"), float("inf"), True):
        with pytest.raises(InvalidInputError, match=r"prior width of j2\.dx must be a positive"):
            kv.calibrate(m, device, prior={"j2.dx": bad})


def test_a_choice_with_nothing_held_out_is_refused_in_one_line(tmp_path, capsys):
    device = _arm_files(tmp_path, "A = [10.0, 0.0, 5.0]")
    robot = kv.load_device(device).mechanism
    rng = np.random.default_rng(8)
    # 65 points: too many to leave one out at a time (60), and --folds 0: no k-fold either
    _session(tmp_path / "big.csv", robot, robot, rng.uniform(-2.5, 2.5, (65, 3)), rng)
    for model in ("auto", "regularised"):
        code, out, err = run(capsys, "calibrate", tmp_path / "big.csv", "--device", device,
                             "--model", model, "--folds", "0", "--instrument-sigma", "0.01")
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
        assert "nothing held out to choose by" in err and "--folds 0" in err
        assert "(--validate), more points or --folds of 2 or more" in err
        code, out, _ = run(capsys, "calibrate", tmp_path / "big.csv", "--device", device,
                           "--model", model, "--folds", "0", "--json")
        assert code == 2 and "nothing held out to choose by" in json.loads(out)["error"]
    # with --folds 0 on fewer points, the choice says it looked at leaving one point out
    _session(tmp_path / "small.csv", robot, robot, rng.uniform(-2.5, 2.5, (20, 3)), rng)
    m = kv.load_measurements(tmp_path / "small.csv", device=device)
    _, choice = calibrate_model(robot, m, "auto", folds=0, loss="linear",
                                instrument_sigma=0.01)
    assert choice.by == "the training session's leave-one-point-out held-out points"
    assert all(np.isfinite(list(choice.scores.values())))


def test_a_prior_holds_its_estimates_in_the_held_parameters_part_of_their_uncertainty():
    # R pinned by a prior of 1e-6 mm: its uncertainty is the prior's, not the held
    # parameters' tolerances passed through an unconstrained fit (0.1 mm)
    cal = kv.calibrate(Path(__file__).parents[1] / "examples" / "joint_cutter_calibration.csv",
                       prior={"R": 1e-6}, folds=0)
    r = cal.parameters["R"]
    assert abs(r.estimate - r.nominal) < 1e-9 and r.std_error <= 1.0000001e-6
    # (a consider covariance without the prior's rows gave 0.104 mm: the held parameters'
    # tolerances passed through a fit R was free in)


def test_a_regularised_calibration_of_a_device_with_tolerances_keeps_within_its_prior():
    from kinverify.loaders import mechanism_of

    mech = mechanism_of(None)   # the joint cutter: tolerances on every parameter
    m = kv.load_measurements(Path(__file__).parents[1] / "examples"
                             / "joint_cutter_calibration.csv")
    cal, choice = calibrate_model(mech, m, "regularised", folds=5)
    assert choice.width in PRIOR_WIDTHS and cal.prior
    assert not any(n.endswith("_offset") for n in cal.prior)   # the encoders' offsets: free
    for name, width in cal.prior.items():
        assert width == pytest.approx(choice.width * prior_scale(mech.parameters[name]))
        assert cal.parameters[name].std_error_noise <= width
    # within the tie, the weaker prior: no width scoring within TIE of the best is wider
    low = min(choice.widths.values())
    tied = [k for k, v in choice.widths.items() if v <= low * (1 + TIE)]
    assert choice.width == max(tied)


def test_nothing_to_shrink_is_no_width_chosen(tmp_path, capsys):
    device, _, train, _ = _arm(tmp_path)
    doc = run_json(capsys, "calibrate", train, "--device", device, "--model", "regularised",
                   "--fix", "*", "--free", "marker.*", "--folds", "0")
    assert doc["model"]["prior_width"] is None and doc["model"]["prior_widths"] is None
    assert doc["prior"] is None and doc["model"]["why"] == "the regularised model, as asked"

