"""Kinematic calibration: the measurement model's Jacobian against finite differences, recovery
of a known truth on simulated campaigns of both mechanisms, the covariance against Monte Carlo,
what is held and why, robust losses against outliers, the validation and every refusal."""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import kinverify as kv
from calsim import FIVE_BAR, campaign, five_bar_in_gauge, random_inputs
from kinverify.calibration import Problem, analyse, calibrate, observations
from kinverify.calibration.identifiability import observability_indices
from kinverify.calibration.problem import rotation
from kinverify.calibration.solver import fit
from kinverify.calibration.validation import fold_assignment
from kinverify.campaign.files import load_gauge_study, load_measurements
from kinverify.errors import DatasetError, InvalidInputError

FB_DELTA = np.array([0.15, -0.10, 0.20, 0.05, -0.30, 0.25, 0.40, -0.35, math.radians(0.08),
                     math.radians(-0.05)])


@pytest.fixture(scope="module")
def five_bar() -> kv.FiveBar:
    return kv.load_mechanism(FIVE_BAR)


@pytest.fixture(scope="module")
def cutter() -> kv.JointCutter:
    return kv.load_mechanism(None)


def _within(estimate, truth, sigma, k=3.0):
    return abs(estimate - truth) <= k * sigma


# ------------------------------------------------------------------ the model
def test_rotation_is_scipys_fixed_axis_xyz_and_its_derivatives_are_exact():
    angles = np.array([0.3, -0.7, 1.1])
    rot, drot = rotation(angles)
    assert rot == pytest.approx(Rotation.from_euler("xyz", angles).as_matrix(), abs=1e-15)
    for k in range(3):
        h = np.zeros(3)
        h[k] = 1e-6
        fd = (rotation(angles + h)[0] - rotation(angles - h)[0]) / 2e-6
        assert drot[k] == pytest.approx(fd, abs=1e-9)


@pytest.mark.parametrize("kind", ["five_bar", "joint_cutter"])
def test_problem_jacobian_matches_central_differences(kind, five_bar, cutter):
    mech = five_bar if kind == "five_bar" else cutter
    true = mech.with_parameters(mech.parameters.to_vector() * (1 + 1e-4))
    m = campaign(mech, true, random_inputs(mech, 12, seed=3), noise=0.01, seed=1)
    obs = observations(m, mech)
    free = list(range(len(mech.parameters)))
    problem = Problem(mech, obs, free)
    x = np.concatenate([[0.01, -0.02, 0.03, 1.0, -2.0, 0.5], mech.parameters.to_vector()])
    jac = problem.jacobian(x)
    scales = np.concatenate([[1e-3] * 3, [1e-2] * 3,
                             [max(abs(v), 1.0) * 1e-6 for v in mech.parameters.to_vector()]])
    for k in range(problem.size):
        h = np.zeros(problem.size)
        h[k] = scales[k]
        fd = (problem.residuals(x + h) - problem.residuals(x - h)) / (2 * scales[k])
        assert jac[:, k] == pytest.approx(fd, rel=1e-5, abs=1e-6 * max(1.0, np.abs(fd).max())), \
            problem.names[k]


def test_model_with_nominal_parameters_and_identity_frame_gives_the_nominal_points(cutter):
    m = campaign(cutter, cutter, random_inputs(cutter, 10, seed=4), noise=0.0, seed=0,
                 frame="home", rotation_deg=(0, 0, 0), translation=(0, 0, 0))
    problem = Problem(cutter, observations(m, cutter), [])
    assert problem.predict(np.zeros(6)) == pytest.approx(m.nominal, abs=1e-9)
    assert problem.predict(np.zeros(6)) == pytest.approx(m.measured, abs=1e-9)


def test_inputs_come_from_the_inverse_kinematics_when_the_campaign_has_none(cutter):
    q = random_inputs(cutter, 10, seed=5)
    m = campaign(cutter, cutter, q, noise=0.0, seed=0, frame="home", with_inputs=False)
    obs = observations(m, cutter)
    assert obs.q == pytest.approx(q, abs=1e-6)
    assert "inverse kinematics" in obs.inputs_from and "no commanded inputs" in obs.inputs_from


# ------------------------------------------------------------------ identifiability
def test_a_dependent_column_is_held_with_its_combination_in_words():
    rng = np.random.default_rng(0)
    frame = rng.normal(size=(30, 6))
    a, b = rng.normal(size=30), rng.normal(size=30)
    jac = np.column_stack([frame, a, b, 0.2 * a - 0.05 * b, np.zeros(30)])
    names = ("rx", "ry", "rz", "tx", "ty", "tz", "p", "q", "s", "zero")
    ident = analyse(jac, names, np.ones(10), 10)
    assert ident.rank == 8 and ident.base == ("rx", "ry", "rz", "tx", "ty", "tz", "p", "q")
    assert "+0.2 x its change in p" in ident.held["s"] and "-0.05 x its change in q" in \
        ident.held["s"] and "exactly" in ident.held["s"]
    assert "does not move the measured point" in ident.held["zero"]
    # scales enter the words in the parameters' own units
    ident = analyse(jac * np.r_[np.ones(6), 1.0, 1.0, 10.0, 1.0], names,
                    np.r_[np.ones(6), 1.0, 1.0, 0.1, 1.0], 10)
    assert "+2 x its change in p" in ident.held["s"]


def test_collinear_postures_do_not_determine_the_frame(five_bar):
    # all postures with the same point: nothing to fix the frame's rotation
    q = np.repeat(random_inputs(five_bar, 1, seed=1), 8, axis=0)
    m = campaign(five_bar, five_bar, q, noise=0.01, seed=2)
    with pytest.raises(DatasetError, match="does not determine the measuring frame"):
        calibrate(five_bar, m, instrument_sigma=0.01, validate=False)


def test_observability_indices_by_hand():
    s = np.array([4.0, 2.0, 1.0])
    o = observability_indices(s, 16)
    assert o["O1"] == pytest.approx(2.0 / 4.0)          # (4*2*1)^(1/3) / sqrt(16)
    assert o["O2"] == pytest.approx(0.25)
    assert o["O3"] == pytest.approx(1.0)
    assert o["O4"] == pytest.approx(0.25)                # 1^2 / 4
    assert o["O5"] == pytest.approx(1 / (0.25 + 0.5 + 1.0))


def test_constant_encoder_makes_its_lead_and_offset_indistinguishable(cutter):
    """With E1 the same at every posture, kappa1 and e1_offset both move r1 = r1_home +
    kappa1 (E1 + e1_offset) by the same pattern: one of them is held, naming the other."""
    q = random_inputs(cutter, 30, seed=6)
    q[:, 0] = 4000.0
    m = campaign(cutter, cutter, q, noise=0.005, seed=3)
    cal = calibrate(cutter, m, instrument_sigma=0.005, free=("kappa1", "e1_offset"),
                    validate=False)
    held = cal.identifiability.held
    pair = {"kappa1", "e1_offset"}
    (one,) = pair & set(held)
    (other,) = pair - {one}
    assert other in held[one] and "cannot tell them apart" in held[one]
    assert cal.parameters[one].held and cal.parameters[one].estimate == \
        cal.parameters[one].nominal


# ------------------------------------------------------------------ recovery
def test_five_bar_recovers_the_truth_in_its_gauge(five_bar):
    truth = five_bar.parameters.to_vector() + FB_DELTA
    true = five_bar.with_parameters(truth)
    m = campaign(five_bar, true, random_inputs(five_bar, 36, seed=7), noise=0.01, seed=4)
    cal = calibrate(five_bar, m, instrument_sigma=0.01, rng=np.random.default_rng(0))
    gauge = five_bar_in_gauge(truth)
    assert set(cal.identifiability.held) == {"a1x", "a1y", "a2y"}
    for k, name in enumerate(five_bar.parameters.names):
        est = cal.parameters[name]
        if est.held:
            continue
        assert _within(est.estimate, gauge[k], est.std_error), (name, est, gauge[k])
    h = cal.validation.holdout
    assert h.method == "leave-one-point-out" and h.folds == 36
    assert h.nominal_rms >= 5 * h.calibrated_rms and cal.gain
    assert cal.status == "converged" and cal.outliers == ()


def test_joint_cutter_recovers_what_it_identifies(cutter):
    names = cutter.parameters.names
    u = {p.name: p.standard_uncertainty for p in cutter.parameters}
    delta = dict.fromkeys(names, 0.0)
    delta |= {"L2": 0.35, "R1": -0.30, "e2_offset": -60.0}            # far out of tolerance
    delta |= {"R": 0.3 * u["R"], "L": -0.3 * u["L"], "kappa2": 0.3 * u["kappa2"]}  # within
    truth = cutter.parameters.to_vector() + np.array([delta[n] for n in names])
    true = cutter.with_parameters(truth)
    m = campaign(cutter, true, random_inputs(cutter, 40, seed=8), noise=0.01, seed=5,
                 frame="home")
    cal = calibrate(cutter, m, instrument_sigma=0.01, rng=np.random.default_rng(0))
    assert {"L2", "R1", "e2_offset"} <= set(cal.estimated)
    for k, name in enumerate(names):
        est = cal.parameters[name]
        if not est.held:
            assert _within(est.estimate, truth[k], est.std_error), (name, est, truth[k])
            assert est.std_error >= est.std_error_noise
    assert "Rc" in cal.identifiability.held
    assert "does not move" in cal.identifiability.held["Rc"]
    h = cal.validation.holdout
    assert h.nominal_rms >= 5 * h.calibrated_rms and cal.gain


def test_standard_errors_match_the_spread_of_repeated_calibrations(five_bar):
    """The reported standard errors against the spread of 40 calibrations of the same postures
    under fresh noise (linear and soft_l1 losses): within 35 %."""
    true = five_bar.with_parameters(five_bar.parameters.to_vector() + FB_DELTA)
    q = random_inputs(five_bar, 25, seed=9)
    for loss in ("linear", "soft_l1"):
        est, se = [], []
        for seed in range(40):
            m = campaign(five_bar, true, q, noise=0.01, seed=100 + seed)
            cal = calibrate(five_bar, m, instrument_sigma=0.01, loss=loss, validate=False)
            est.append([cal.parameters[n].estimate for n in ("l11", "l21", "q1_offset")])
            se.append([cal.parameters[n].std_error for n in ("l11", "l21", "q1_offset")])
        spread = np.std(est, axis=0, ddof=1)
        reported = np.mean(se, axis=0)
        assert reported == pytest.approx(spread, rel=0.35), loss


def test_the_robust_loss_resists_outliers_and_flags_them_without_dropping(five_bar):
    truth = five_bar.parameters.to_vector() + FB_DELTA
    true = five_bar.with_parameters(truth)
    m = campaign(five_bar, true, random_inputs(five_bar, 36, seed=10), noise=0.01, seed=6)
    bad = [3, 17, 29]
    measured = m.measured.copy()
    measured[bad] += np.array([1.5, -1.0, 0.8])
    import dataclasses
    m = dataclasses.replace(m, measured=measured)
    gauge = five_bar_in_gauge(truth)
    robust = calibrate(five_bar, m, instrument_sigma=0.01, validate=False)
    linear = calibrate(five_bar, m, instrument_sigma=0.01, loss="linear", validate=False)
    assert list(robust.outliers) == bad and len(robust.after) == len(m)
    assert robust.weights[bad].max() < 0.05 < np.delete(robust.weights, bad).min()
    k = five_bar.parameters.names.index("l21")
    assert abs(robust.parameters["l21"].estimate - gauge[k]) < 0.02
    assert abs(linear.parameters["l21"].estimate - gauge[k]) > 3 * abs(
        robust.parameters["l21"].estimate - gauge[k])


def test_no_error_to_correct_means_no_gain(five_bar):
    m = campaign(five_bar, five_bar, random_inputs(five_bar, 20, seed=11), noise=0.01, seed=7)
    cal = calibrate(five_bar, m, instrument_sigma=0.01)
    h = cal.validation.holdout
    assert not cal.gain and cal.removed <= cal.gain_threshold
    assert cal.removed == pytest.approx(
        math.sqrt(max(h.nominal_rms**2 - h.calibrated_rms**2, 0.0)))
    assert "is no more than the instrument's uncertainty of a point" in cal.verdict


# ------------------------------------------------------------------ the paper's campaign
def test_the_papers_five_points_hold_every_parameter_and_say_so(cutter):
    data = resources.files("kinverify.data")
    m = load_measurements(str(data.joinpath("paper_coordinate_measurements.csv")))
    gauge = load_gauge_study(str(data.joinpath("paper_gauge_study.csv")))
    cal = calibrate(cutter, m, gauge=gauge)
    # 5 points x 2 in-plane coordinates = 10 equations; 3 go to the frame's in-plane DOFs
    assert cal.identifiability.rank == 13
    assert "7 combination(s) of the 10 candidate" in cal.identified
    # what the data move is estimated, each with the test that kept it; the rest held, each
    # statistical hold with both tests; no gain on held-out points all the same
    for name, p in cal.parameters.items():
        if p.held:
            assert "noise alone" not in p.reason or ("Wald test" in p.reason
                                                     and "F test" in p.reason), name
        else:
            assert "Wald test" in p.reason or "F test" in p.reason, name
    assert cal.instrument_sigma == pytest.approx(0.163 / math.sqrt(2), rel=0.02)
    assert "gauge study" in cal.sigma_from and "inverse kinematics" in cal.inputs_from
    assert not cal.gain and cal.validation.holdout.folds == 5
    assert "exceed the instrument's uncertainty" in cal.model_fit and "chi-square" in cal.model_fit


# ------------------------------------------------------------------ validation
def test_folds_keep_every_replicate_of_a_point_together():
    point = [f"P{k % 7}" for k in range(35)]
    fold = fold_assignment(point, 3, np.random.default_rng(1))
    for p in set(point):
        assert len({int(fold[i]) for i, x in enumerate(point) if x == p}) == 1
    per_point = {p: int(fold[point.index(p)]) for p in set(point)}
    counts = np.bincount(list(per_point.values()), minlength=3)
    assert counts.max() - counts.min() <= 1


def test_replicates_are_held_out_with_their_point(five_bar):
    """With 3 replicates per posture, leaving out one observation at a time would leave its
    twins in the training set; leaving out the point does not: 12 folds, not 36."""
    true = five_bar.with_parameters(five_bar.parameters.to_vector() + FB_DELTA)
    m = campaign(five_bar, true, random_inputs(five_bar, 12, seed=12), noise=0.01, seed=8,
                 replicates=3)
    cal = calibrate(five_bar, m, instrument_sigma=0.01)
    assert cal.validation.holdout.folds == 12 and cal.points == 12 and cal.observations == 36
    assert np.isfinite(cal.validation.holdout.calibrated).all()


def test_the_solver_reports_non_convergence(five_bar):
    true = five_bar.with_parameters(five_bar.parameters.to_vector() + FB_DELTA)
    m = campaign(five_bar, true, random_inputs(five_bar, 20, seed=13), noise=0.01, seed=9)
    problem = Problem(five_bar, observations(m, five_bar), [4, 5, 6, 7])
    x0 = np.concatenate([np.zeros(6), five_bar.parameters.to_vector()[[4, 5, 6, 7]]])
    import scipy.optimize
    result = fit(problem, x0, loss="linear", f_scale=1.0)
    assert result.success
    # one evaluation allowed: scipy stops, and the result says so
    orig = scipy.optimize.least_squares
    try:
        import kinverify.calibration.solver as solver
        solver.least_squares = lambda *a, **k: orig(*a, **(k | {"max_nfev": 1}))
        result = fit(problem, x0, loss="linear", f_scale=1.0)
    finally:
        solver.least_squares = orig
    assert not result.success and "maximum number" in result.message


# ------------------------------------------------------------------ refusals
@pytest.mark.parametrize(("kwargs", "message"), [
    ({"fix": ("nope",)}, "nope"),
    ({"free": ("l99",)}, "l99"),
    ({"fix": ("l11",), "free": ("l11",)}, "both fixed and freed"),
    ({"loss": "cauchy"}, "loss must be one of"),
    ({"instrument_sigma": 0.0}, "positive length"),
    ({"instrument_sigma": float("nan")}, "positive length"),
    ({"folds": -1}, "folds must be"),
])
def test_bad_options_are_refused_by_name(five_bar, kwargs, message):
    m = campaign(five_bar, five_bar, random_inputs(five_bar, 10, seed=14), noise=0.01, seed=0)
    with pytest.raises(InvalidInputError, match=message):
        calibrate(five_bar, m, **({"instrument_sigma": 0.01} | kwargs))


def test_a_freed_parameter_of_tolerance_zero_is_refused(five_bar, tmp_path):
    text = kv.device_file_text(five_bar).replace("l11 = { tolerance = 0.05 }",
                                                 "l11 = { tolerance = 0.0 }")
    (tmp_path / "d.toml").write_text(text)
    mech = kv.load_mechanism(tmp_path / "d.toml")
    assert mech.parameters["l11"].tolerance == 0.0
    m = campaign(mech, mech, random_inputs(mech, 10, seed=15), noise=0.01, seed=0)
    with pytest.raises(InvalidInputError, match="tolerance 0"):
        calibrate(mech, m, instrument_sigma=0.01, free=("l11",))
    cal = calibrate(mech, m, instrument_sigma=0.01, validate=False)
    assert "known exactly" in cal.identifiability.held["l11"]


def test_too_few_observations_are_refused(five_bar):
    m = campaign(five_bar, five_bar, random_inputs(five_bar, 3, seed=16), noise=0.01, seed=0)
    with pytest.raises(InvalidInputError, match="equations"):
        calibrate(five_bar, m, instrument_sigma=0.01, free=("l11", "l12", "l21", "l22"))


def test_inputs_out_of_stroke_and_unreachable_nominals_are_dataset_errors(cutter):
    q = random_inputs(cutter, 10, seed=17)
    m = campaign(cutter, cutter, q, noise=0.0, seed=0)
    import dataclasses
    inputs = m.inputs.copy()
    inputs[4, 0] = 90_000.0
    with pytest.raises(DatasetError, match="cannot be taken"):
        calibrate(cutter, dataclasses.replace(m, inputs=inputs), instrument_sigma=0.01)
    far = m.nominal.copy()
    far[2] = [900.0, 0.0, 900.0]
    with pytest.raises(DatasetError, match="cannot all be reached"):
        calibrate(cutter, dataclasses.replace(m, inputs=None, input_names=(), nominal=far),
                  instrument_sigma=0.01)


# ------------------------------------------------------------------ from the review
def test_standard_errors_stay_honest_when_the_stated_sigma_is_too_small(five_bar):
    """A stated instrument sigma 10 times below the noise: the loss scale follows the
    residuals' robust spread, and the standard errors still match the spread of repeated
    calibrations (within 35 %)."""
    true = five_bar.with_parameters(five_bar.parameters.to_vector() + FB_DELTA)
    q = random_inputs(five_bar, 25, seed=21)
    for loss in ("soft_l1", "huber"):
        est, se = [], []
        for seed in range(40):
            m = campaign(five_bar, true, q, noise=0.01, seed=300 + seed)
            cal = calibrate(five_bar, m, instrument_sigma=0.001, loss=loss, validate=False)
            assert cal.loss_scale > 0.005
            est.append(cal.parameters["l11"].estimate)
            se.append(cal.parameters["l11"].std_error)
        assert np.mean(se) == pytest.approx(np.std(est, ddof=1), rel=0.35), loss


def test_held_parameters_tolerances_reach_the_standard_errors(five_bar):
    """l12 held while the true one is drawn from its tolerance each time: the spread of the
    other estimates is covered by the reported standard uncertainty (noise plus the held
    parameter's), not by the noise's alone."""
    import dataclasses
    base = five_bar.parameters.to_vector() + FB_DELTA
    k12 = five_bar.parameters.index("l12")
    u12 = five_bar.parameters["l12"].standard_uncertainty
    q = random_inputs(five_bar, 30, seed=22)
    rng = np.random.default_rng(5)
    est, total, noise = [], [], []
    for seed in range(40):
        truth = base.copy()
        truth[k12] = five_bar.parameters["l12"].nominal + rng.normal(0.0, u12)
        m = campaign(five_bar, five_bar.with_parameters(truth), q, noise=0.005, seed=400 + seed)
        cal = calibrate(five_bar, m, instrument_sigma=0.005, fix=("l12",), validate=False)
        p = cal.parameters["l22"]
        est.append(p.estimate)
        total.append(p.std_error)
        noise.append(p.std_error_noise)
    spread = np.std(est, ddof=1)
    assert np.mean(noise) < 0.7 * spread       # the noise alone does not explain the spread
    assert 0.75 * spread < np.mean(total) < 2.0 * spread
    assert dataclasses.is_dataclass(cal)


def test_a_gauge_study_without_spread_is_refused(cutter):
    from kinverify.campaign.records import GaugeStudy

    gauge = GaugeStudy(("d1",), np.array([100.0]), np.full((5, 1), 100.02), "flat.csv")
    m = campaign(cutter, cutter, random_inputs(cutter, 10, seed=23), noise=0.01, seed=1)
    with pytest.raises(DatasetError, match="do not vary"):
        calibrate(cutter, m, gauge=gauge)


def test_the_e_criterion_search_is_exact():
    from kinverify.calibration.design import _best_e

    rng = np.random.default_rng(7)
    for trial in range(20):
        blocks = rng.normal(size=(300, 3, 9)) * rng.uniform(0.1, 3.0, 9)
        minfo = np.einsum("kip,kiq->pq", blocks[:12], blocks[:12]) + 1e-3 * np.eye(9)
        available = rng.random(300) > 0.3
        brute = np.linalg.eigvalsh(minfo + np.einsum("mip,miq->mpq", blocks, blocks))[:, 0]
        brute[~available] = -np.inf
        assert _best_e(minfo, blocks, available) == int(np.argmax(brute)), trial


def test_the_gauge_adds_uncertainty_only_when_it_is_not_a_pure_convention(five_bar):
    """Nothing else held: the gauge's a1x, a1y, a2y are a rigid motion the frame and the
    offsets absorb, and add nothing. With q2_offset held, A2's y no longer is: the base's tilt
    turns into an error of the held offset, and its tolerance reaches the estimates."""
    q = random_inputs(five_bar, 30, seed=24)
    m = campaign(five_bar, five_bar, q, noise=0.005, seed=2)
    pure = calibrate(five_bar, m, instrument_sigma=0.005, validate=False)
    assert pure.parameters["l22"].std_error == pytest.approx(
        pure.parameters["l22"].std_error_noise, rel=1e-9)
    impure = calibrate(five_bar, m, instrument_sigma=0.005, fix=("q2_offset",),
                       validate=False)
    assert impure.parameters["l22"].std_error > 3 * impure.parameters["l22"].std_error_noise


# ------------------------------------------------------------------ issue 21: what it says
def test_the_model_fit_is_a_chi_square_test_on_its_degrees_of_freedom(five_bar):
    """Residuals 1.28 times the stated sigma on ~3,000 degrees of freedom are no match (the
    old factor band [0.5, 2] called them one); the stated sigma gives a consistent verdict, a
    sigma twice the noise the lower tail; the p is scipy's chi-square of the residuals."""
    q = random_inputs(five_bar, 1000, seed=31)
    m = campaign(five_bar, five_bar, q, noise=0.0128, seed=32)
    import scipy.stats
    over = calibrate(five_bar, m, instrument_sigma=0.01, validate=False)
    assert "exceed the instrument's uncertainty" in over.model_fit
    assert over.chi_square_dof == 3 * (1000 - len(over.outliers)) - (6 + len(over.estimated))
    assert over.chi_square_p < 1e-10 and "p < 0.001" in over.model_fit
    right = calibrate(five_bar, m, instrument_sigma=0.0128, validate=False)
    assert "consistent with the instrument's uncertainty" in right.model_fit
    assert right.chi_square_p == pytest.approx(
        scipy.stats.chi2.sf(right.chi_square, right.chi_square_dof))
    assert right.chi_square_p > 0.001
    under = calibrate(five_bar, m, instrument_sigma=0.0256, validate=False)
    assert "smaller than the instrument's uncertainty" in under.model_fit
    doc = right.as_dict()["chi_square"]
    assert doc["dof"] == right.chi_square_dof and doc["p"] == right.chi_square_p


def test_held_out_validation_leaves_the_flagged_outliers_apart(five_bar):
    """Three gross errors in 36 postures: the robust fit is as good as the clean one's, and so
    must the held-out errors be (they were dominated by the three); the three are reported
    apart."""
    import dataclasses
    true = five_bar.with_parameters(five_bar.parameters.to_vector() + FB_DELTA)
    clean = campaign(five_bar, true, random_inputs(five_bar, 36, seed=10), noise=0.01, seed=6)
    bad = [3, 17, 29]
    measured = clean.measured.copy()
    measured[bad] += np.array([1.5, -1.0, 0.8])
    dirty = dataclasses.replace(clean, measured=measured)
    c = calibrate(five_bar, clean, instrument_sigma=0.01).validation.holdout
    cal = calibrate(five_bar, dirty, instrument_sigma=0.01)
    d = cal.validation.holdout
    assert list(cal.outliers) == bad and d.flagged == tuple(bad)
    assert d.calibrated_rms == pytest.approx(c.calibrated_rms, rel=0.25)
    assert d.nominal_rms == pytest.approx(c.nominal_rms, rel=0.25)
    assert d.flagged_calibrated_rms > 10 * d.calibrated_rms
    assert len(d.calibrated) == 36          # every observation still predicted, none dropped
    assert "flagged as outliers are validated apart" in cal.verdict
    # the fit's sentence quotes the residuals of what it kept, as its chi-square tests them
    quoted = float(cal.model_fit.split("the residuals (")[1].split(" mm")[0])
    assert quoted == pytest.approx(0.01, rel=0.3) and cal.residual_sigma > 3 * quoted


def test_nothing_estimated_means_one_model_and_no_pair(five_bar):
    m = campaign(five_bar, five_bar, random_inputs(five_bar, 12, seed=33), noise=0.01, seed=34)
    cal = calibrate(five_bar, m, instrument_sigma=0.01, fix=five_bar.parameters.names)
    assert cal.estimated == ()
    assert np.array_equal(cal.after, cal.before)
    h = cal.validation.holdout
    assert np.array_equal(h.calibrated, h.nominal) and not cal.gain
    assert "nothing estimated" in cal.verdict and "->" not in cal.verdict


def test_a_statistically_held_parameter_far_out_of_tolerance_widens_what_absorbs_it(cutter):
    """A hold assumes the part within its tolerance only where the data allow it: the held
    parameter's consider uncertainty is the larger of its tolerance's and the change the data
    suggested, so that the parameters absorbing it are not reported too sure."""
    names = cutter.parameters.names
    delta = np.zeros(len(names))
    delta[names.index("L")] = 0.27   # 4.7 standard uncertainties, ~1 noise SE at 200 postures
    true = cutter.with_parameters(cutter.parameters.to_vector() + delta)
    m = campaign(cutter, true, random_inputs(cutter, 200, seed=1), noise=0.02, seed=1000)
    cal = calibrate(cutter, m, instrument_sigma=0.02, validate=False)
    assert cal.parameters["L"].held and "Wald test" in cal.identifiability.held["L"]
    for name in cal.estimated:
        p = cal.parameters[name]
        assert abs(p.estimate - true.parameters[name].nominal) <= 2.5 * p.std_error, name


def test_a_held_parameters_combination_is_exact_or_says_what_it_leaves():
    """A column equal to a combination of five others: the four terms printed cannot be
    exact, so the reason says what they leave, and that share is what the printed
    coefficients really leave (re-derived from the words); a combination of two is printed
    whole and exact."""
    import re
    rng = np.random.default_rng(5)
    frame = rng.normal(size=(40, 6))
    cols = rng.normal(size=(40, 5))
    coef = np.array([1.0, -0.9, 0.8, 0.7, -0.6])
    names = ("rx", "ry", "rz", "tx", "ty", "tz", "a", "b", "c", "d", "e", "s")
    jac = np.column_stack([frame, cols, cols @ coef])
    ((held, reason),) = analyse(jac, names, np.ones(12), 40).held.items()
    column = jac[:, names.index(held)]
    terms = re.findall(r"([+-][0-9.e+-]+) x its change in (\w+)", reason)
    assert len(terms) == 4
    printed = sum(float(c) * jac[:, names.index(n)] for c, n in terms)
    left = np.linalg.norm(column - printed) / np.linalg.norm(column)
    shown = float(re.search(r"to within ([0-9.]+)% of its effect \(all", reason).group(1))
    assert shown == pytest.approx(100 * left, rel=0.05) and left > 0.01
    assert "together: exactly" in reason
    jac2 = np.column_stack([frame, cols, cols[:, :2] @ [0.5, -0.25]])
    ((held2, reason2),) = analyse(jac2, names, np.ones(12), 40).held.items()
    terms2 = re.findall(r"([+-][0-9.e+-]+) x its change in (\w+)", reason2)
    assert len(terms2) == 2 and held2 in ("a", "b", "s")
    printed2 = sum(float(c) * jac2[:, names.index(n)] for c, n in terms2)
    assert printed2 == pytest.approx(jac2[:, names.index(held2)], rel=1e-3, abs=1e-3)
    assert "exactly" in reason2 and "% of its effect" not in reason2



def test_a_noisy_small_campaign_removes_the_systematic_error_it_can_and_says_so(cutter):
    """30 postures at 0.1 mm of a cutter far out of tolerance (R +0.4, L -0.5, L2 +0.3, R1
    -0.3 mm, e2_offset -60 counts): the held-out rms reaches the noise floor (sqrt(3) x 0.1
    mm, within 10 %), and what it removes, in quadrature, is more than the instrument's
    uncertainty of a point, so the calibration is a gain (the rms difference alone, 0.08 mm,
    is not: the noise adds in quadrature to both)."""
    names = cutter.parameters.names
    delta = dict.fromkeys(names, 0.0) | {"R": 0.4, "L": -0.5, "L2": 0.3, "R1": -0.3,
                                         "e2_offset": -60.0}
    true = cutter.with_parameters(cutter.parameters.to_vector()
                                  + np.array([delta[n] for n in names]))
    m = campaign(cutter, true, random_inputs(cutter, 30, seed=41), noise=0.1, seed=42)
    cal = calibrate(cutter, m, instrument_sigma=0.1)
    h = cal.validation.holdout
    assert cal.estimated
    assert h.calibrated_rms <= 1.10 * math.sqrt(3.0) * 0.1
    assert h.nominal_rms - h.calibrated_rms < cal.gain_threshold < cal.removed
    assert cal.gain and "removes a systematic error" in cal.verdict



def test_a_gain_must_be_significant_over_the_points(five_bar):
    """The same held-out rms values, once from every point improving and once from two
    points improving hugely while the others worsen: only the first is a gain (Wilcoxon's
    signed-rank test over the points, one-sided, below 0.05); the second's gain is unproven."""
    import dataclasses
    true = five_bar.with_parameters(five_bar.parameters.to_vector() + FB_DELTA)
    m = campaign(five_bar, true, random_inputs(five_bar, 12, seed=43), noise=0.01, seed=44)
    cal = calibrate(five_bar, m, instrument_sigma=0.01)
    h = cal.validation.holdout
    assert cal.gain and cal.gain_p < 0.05
    nominal = np.full(12, 0.3)
    calibrated = np.full(12, 0.35)
    calibrated[:2] = 0.0
    nominal[:2] = np.sqrt(0.3**2 + 5 * (0.35**2 - 0.3**2) + 0.2)   # the rms still falls
    lopsided = dataclasses.replace(cal, validation=dataclasses.replace(
        cal.validation, holdout=dataclasses.replace(h, nominal=nominal, calibrated=calibrated)))
    assert lopsided.removed > lopsided.gain_threshold
    assert lopsided.gain_p > 0.05 and not lopsided.gain
    assert "not significantly over the points" in lopsided.verdict


def test_a_calibration_of_pure_noise_is_no_gain(cutter):
    """Measurements that are pure noise (130 mm per coordinate, the instrument stated at
    0.01 mm): whatever the fit moves, the held-out rms barely changes and not consistently
    over the points, so no gain and no corrected file (issue 22, item 18: it 'helped')."""
    import dataclasses
    m = campaign(cutter, cutter, random_inputs(cutter, 30, seed=51), noise=0.0, seed=52)
    rng = np.random.default_rng(54)
    noise = dataclasses.replace(m, measured=m.nominal + rng.normal(0.0, 130.0, m.nominal.shape))
    assert calibrate(cutter, noise, instrument_sigma=0.01).estimated == ()
    cal = calibrate(cutter, noise, instrument_sigma=0.01, free=("L2", "R1", "e2_offset"))
    h = cal.validation.holdout
    assert h.calibrated_rms < h.nominal_rms and cal.removed > cal.gain_threshold   # 'helps'
    assert cal.gain_p >= 0.05 and not cal.gain                 # but not over the points
