"""Measurement uncertainty: the GUM exact on a linear model, its sensitivities against finite
differences of the very model the Monte Carlo evaluates, a non-linear case where the two differ
and the validation says so, reproducibility by seed and across batch sizes, correlated inputs,
the distributions, Welch-Satterthwaite by hand, the budget's sources and every refusal."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import kinverify as kv
from clitools import run, run_json
from kinverify.campaign.files import load_gauge_study
from kinverify.errors import InvalidInputError
from kinverify.examples import GAUGE_FILE, example_path
from kinverify.uncertainty import (
    Budget,
    Input,
    device_budget,
    gum,
    gum_map,
    instrument_budget,
    measurement_inputs,
    monte_carlo,
    position_budget,
    validate,
)
from kinverify.uncertainty.model import Plan, evaluate
from kinverify.uncertainty.montecarlo import BLOCK, draw, numerical_tolerance
from kinverify.uncertainty.table import parse_cli_input

FIVE_BAR = "examples/five_bar.toml"
POINT_6 = np.array([24.987, 25.354])       # the paper's point 6, home frame


@pytest.fixture(scope="module")
def cutter():
    return kv.load_mechanism(None)


@pytest.fixture(scope="module")
def q6(cutter):
    return cutter.checked_inverse(POINT_6, "home")


def _everything(mech):
    """A budget with an input of every kind (the frame's correlated)."""
    table = {"temperature": {"value": 2.0, "half_width": 1.5}}
    b = device_budget(mech, table)
    cov = np.diag([2e-4, 3e-4, 1e-4, 0.02, 0.03, 0.01]) ** 2
    cov[0, 4] = cov[4, 0] = 0.5 * math.sqrt(cov[0, 0] * cov[4, 4])
    return b.plus(measurement_inputs(mech, instrument_sigma=0.01, scale_u=2e-4,
                                     frame_covariance=cov))


# ------------------------------------------------------------------ the GUM
def test_gum_is_exact_on_a_linear_model(cutter, q6):
    """Instrument repeatability and frame translations add to the point: the GUM's covariance
    is the sum of their variances, to the last bits, and a Monte Carlo of normal inputs
    agrees (the GUM valid at 2 digits)."""
    b = measurement_inputs(cutter, instrument_sigma=0.013,
                           frame_covariance=np.diag([0, 0, 0, 0.02, 0.5, 0.03]) ** 2)
    g = gum(cutter, b, q6, frame="home")
    expected = np.diag([0.013**2 + 0.02**2, 0.013**2 + 0.03**2])   # ty is out of the plane
    assert g.covariance == pytest.approx(expected, abs=1e-15)
    assert g.point == pytest.approx(POINT_6, abs=1e-9)
    assert g.k == pytest.approx([2.0, 2.0]) and g.U == pytest.approx(2 * np.sqrt(np.diag(
        expected)))
    mc = monte_carlo(cutter, b, q6, frame="home", seed=3)
    assert mc.std == pytest.approx(np.sqrt(np.diag(expected)), rel=0.01)
    assert validate(g, mc).valid


def test_sensitivities_are_the_models_derivatives(cutter, q6):
    """Every input kind: the GUM's c_i against central differences of the model the Monte
    Carlo evaluates (parameters, quantisation, temperature, instrument, scale, frame)."""
    for mech, q, frame in ((cutter, q6, "home"),     # the scale pivots about "device"
                           (kv.load_mechanism(FIVE_BAR), np.radians([80.0, 100.0]), "device")):
        b = _everything(mech)
        g = gum(mech, b, q, frame=frame)
        plan = Plan(mech, b, q, frame)
        values = np.array([i.value for i in b.inputs])
        for k, item in enumerate(b.inputs):
            h = max(item.u, 1e-9) * 1e-3
            up, down = values.copy(), values.copy()
            up[k] += h
            down[k] -= h
            y, ok = evaluate(plan, np.vstack([up, down]))
            assert ok.all()
            fd = (y[0] - y[1]) / (2 * h)
            assert g.sensitivity[:, k] == pytest.approx(fd, rel=1e-5, abs=1e-9), \
                (mech.kind, item.name)


def test_welch_satterthwaite_by_hand(cutter, q6):
    b = Budget.independent([
        Input("instrument x", "instrument", "x", 0.0, 0.03, "mm", type="A", dof=4),
        Input("instrument z", "instrument", "z", 0.0, 0.04, "mm", type="A", dof=9),
        Input("frame tx", "frame", "tx", 0.0, 0.04, "mm")])
    g = gum(cutter, b, q6, frame="home")
    ux = math.hypot(0.03, 0.04)
    assert g.dof_eff[0] == pytest.approx(ux**4 / (0.03**4 / 4))
    assert math.isinf(g.dof_eff[1]) is False and g.dof_eff[1] == pytest.approx(9.0)
    from scipy import stats
    assert g.k[1] == pytest.approx(stats.t.ppf(0.5 + 0.9545 / 2, 9), rel=1e-3)


def test_the_budget_at_the_papers_point_6(cutter, q6):
    """The default device's tolerances at point 6: each contribution is |c| u, the combined
    u their root sum of squares, U = 2 u (infinite degrees of freedom)."""
    g = gum(cutter, position_budget(cutter), q6, frame="home")
    d = g.as_dict()
    names = [r["name"] for r in d["budget"]]
    assert names[:10] == list(cutter.parameters.names) and names[10:] == ["e1 step", "e2 step"]
    for r in d["budget"]:
        u = r["u"]
        assert r["contribution"] == pytest.approx([abs(c) * u for c in r["sensitivity"]])
    u = np.sqrt(np.sum(np.square([r["contribution"] for r in d["budget"]]), axis=0))
    assert d["u_combined"] == pytest.approx(u)
    assert d["U"] == pytest.approx(2 * u) and d["dof_eff"] == [None, None]
    rc = d["budget"][names.index("Rc")]
    assert rc["sensitivity"] == [0.0, 0.0]    # the blade radius does not move C
    r_row = d["budget"][names.index("R")]
    assert r_row["u"] == pytest.approx(0.1 / math.sqrt(3)) and r_row["distribution"] == \
        "rectangular"


# ------------------------------------------------------------------ Monte Carlo
def test_the_same_seed_gives_the_same_result_whatever_the_batch_size(cutter, q6):
    b = position_budget(cutter)
    runs = [monte_carlo(cutter, b, q6, frame="home", seed=11, trials=35_000, batch_size=s)
            for s in (1, 10_000, 25_000, 1_000_000)]
    for r in runs[1:]:
        assert np.array_equal(r.mean, runs[0].mean) and np.array_equal(r.interval,
                                                                       runs[0].interval)
    adaptive = [monte_carlo(cutter, b, q6, frame="home", seed=11, batch_size=s)
                for s in (10_000, 70_000)]
    assert adaptive[0].trials == adaptive[1].trials and adaptive[0].trials % BLOCK == 0
    assert np.array_equal(adaptive[0].std, adaptive[1].std)
    other = monte_carlo(cutter, b, q6, frame="home", seed=12, trials=35_000)
    assert not np.array_equal(other.mean, runs[0].mean)


def test_the_adaptive_procedure_reaches_its_tolerance(cutter, q6):
    b = position_budget(cutter)
    mc = monte_carlo(cutter, b, q6, frame="home", seed=5, ndig=2)
    assert mc.adaptive and mc.tolerance <= numerical_tolerance(float(mc.std.max()), 2) + 1e-15
    again = monte_carlo(cutter, b, q6, frame="home", seed=6, trials=mc.trials)
    assert np.abs(again.std - mc.std).max() <= 4 * mc.tolerance


def test_a_strongly_non_linear_case_fails_the_validation():
    """The five-bar with a leg nearly stretched (a serial singularity) and loose links: the
    Monte Carlo's interval departs from the linearisation's y +/- U, and the validation says
    so; with tight tolerances there, the GUM is valid again."""
    fb = kv.load_mechanism(FIVE_BAR)
    q = fb.checked_inverse(np.array([50.0, 265.0]))
    assert fb.singularity(q).distance < 0.15
    loose = Budget.independent([
        Input("l11", "parameter", "l11", 120.0, 0.5, "mm"),
        Input("l21", "parameter", "l21", 150.0, 0.5, "mm")])
    v = validate(gum(fb, loose, q), monte_carlo(fb, loose, q, seed=2))
    assert not v.valid
    assert (np.maximum(v.d_low, v.d_high) > 3 * v.tolerance).any()
    tight = Budget.independent([
        Input("l11", "parameter", "l11", 120.0, 0.001, "mm"),
        Input("l21", "parameter", "l21", 150.0, 0.001, "mm")])
    assert validate(gum(fb, tight, q), monte_carlo(fb, tight, q, seed=2)).valid


def test_correlated_inputs(cutter, q6):
    """Calibrated parameters correlate: the Monte Carlo's covariance of the point matches the
    GUM's, and the effective degrees of freedom are not claimed."""
    base = position_budget(cutter)
    names = ["L2", "R1", "e2_offset"]
    inputs = [Input(n, "parameter", n, cutter.parameters[n].nominal, u, cutter.parameters[n].unit)
              for n, u in zip(names, (0.04, 0.06, 10.0), strict=True)]
    r = np.array([[1.0, -0.6, 0.3], [-0.6, 1.0, -0.5], [0.3, -0.5, 1.0]])
    b = Budget(tuple(inputs), r)
    g = gum(cutter, b, q6, frame="home")
    # correlated inputs of infinite degrees of freedom leave Welch-Satterthwaite's sum alone
    assert g.dof_eff is not None and np.isinf(g.dof_eff).all() and np.allclose(g.k, 2.0)
    finite = Budget(tuple(dataclasses.replace(i, dof=8.0) for i in inputs), r)
    g8 = gum(cutter, finite, q6, frame="home")
    assert g8.dof_eff is None and "correlated" in g8.dof_reason
    assert g8.as_dict()["dof_eff"] is None
    mc = monte_carlo(cutter, b, q6, frame="home", seed=4, trials=400_000)
    assert mc.covariance == pytest.approx(g.covariance, rel=0.02, abs=1e-7)
    uncorrelated = gum(cutter, Budget.independent(inputs), q6, frame="home")
    assert not np.allclose(uncorrelated.covariance, g.covariance, rtol=0.05)
    others = Budget(tuple(i for i in base.inputs if i.name not in names),
                    np.eye(len(base) - len(names)))
    assert others.plus(b).correlated and not others.correlated


@pytest.mark.parametrize("distribution", ["normal", "rectangular", "triangular", "u-shaped"])
def test_every_distribution_has_its_standard_uncertainty(distribution):
    item = Input("x", "instrument", "x", 1.0, 0.2, "mm", distribution=distribution)
    d = draw(Budget.independent([item]), np.random.default_rng(0), 400_000)[:, 0]
    assert d.mean() == pytest.approx(1.0, abs=2e-3)
    assert d.std() == pytest.approx(0.2, rel=5e-3)
    if item.half_width is not None:
        assert np.abs(d - 1.0).max() <= item.half_width


# ------------------------------------------------------------------ budgets
def test_the_gauge_study_gives_the_instruments_inputs(cutter):
    b = instrument_budget(cutter, gauge=load_gauge_study(example_path(GAUGE_FILE)))
    by = {i.name: i for i in b.inputs}
    assert by["instrument x"].u == pytest.approx(0.1626 / math.sqrt(2), rel=1e-3)
    assert by["instrument x"].dof == 12 and by["instrument x"].type == "A"
    # the paper's robot reads about 0.49 % short on the gauge's distances
    assert by["instrument scale"].u == pytest.approx(0.0049, rel=0.05)
    assert "short" in by["instrument scale"].source


def test_a_calibration_feeds_its_covariance_to_the_budget(tmp_path, capsys):
    out = tmp_path / "c.toml"
    run_json(capsys, "calibrate", "examples/five_bar_calibration.csv", "--device", FIVE_BAR,
             "--instrument-sigma", "0.02", "--out", out, "--date", "2026-12-14")
    dev = kv.load_device(out)
    fb, record = dev.mechanism, dev.calibration
    b = position_budget(fb, record)
    assert b.correlated
    l21 = next(i for i in b.inputs if i.name == "l21")
    assert l21.distribution == "normal" and "calibration of 2026-12-14" in l21.source
    written = record.get("std_errors")[record.get("estimated").index("l21")]   # mm, as written
    assert l21.u == pytest.approx(written, rel=1e-5)
    assert record.std_errors[record.estimated.index("l21")] == written    # l21 is in mm
    assert any(i.name == "a1x" and i.distribution == "rectangular" for i in b.inputs)
    # the mechanism alone knows no calibration: its tolerances stand
    assert not position_budget(fb).correlated


def test_the_device_files_uncertainty_table(tmp_path):
    text = kv.device_file_text(kv.load_mechanism(None)) + (
        '\n[uncertainty]\nR = { u = 0.02, type = "A", dof = 9, source = "CMM" }\n'
        'temperature = { value = 3.0, half_width = 2.0 }\n')
    path = tmp_path / "d.toml"
    path.write_text(text)
    dev = kv.load_device(path)
    b = device_budget(dev.mechanism, uncertainty=dev.uncertainty)
    r = next(i for i in b.inputs if i.name == "R")
    assert (r.u, r.type, r.dof, r.source) == (0.02, "A", 9.0, "CMM")
    t = next(i for i in b.inputs if i.name == "temperature")
    assert t.u == pytest.approx(2.0 / math.sqrt(3)) and t.value == 3.0
    # it reads back whole, and survives a new parameter vector
    again = tmp_path / "e.toml"
    again.write_text(kv.device_file_text(dev))
    assert kv.load_device(again).uncertainty == dev.uncertainty
    mech = dev.mechanism
    assert dev.with_mechanism(mech.with_parameters(mech.parameters.to_vector())).uncertainty \
        == dev.uncertainty
    with pytest.raises(TypeError):
        dev.uncertainty["R"]["u"] = 1.0          # read-only, as the device is


def test_a_named_encoder_and_the_command_line_have_the_last_word(tmp_path):
    """``encoders`` sets every encoder, one named on its own overrides it, in whatever order
    the file lists them; the command line's entries override the file's."""
    mech = kv.load_mechanism(None)
    e1, e2 = mech.input_names
    path = tmp_path / "d.toml"
    path.write_text(kv.device_file_text(mech) + f"\n[uncertainty]\n{e1} = {{ u = 0.5 }}\n"
                    "encoders = { u = 0.25 }\n")
    dev = kv.load_device(path)
    mech, table = dev.mechanism, dev.uncertainty
    by = {i.name: i for i in device_budget(mech, uncertainty=table).inputs}
    assert (by[f"{e1} step"].u, by[f"{e2} step"].u) == (0.5, 0.25)
    by = {i.name: i for i in device_budget(mech, {"encoders": {"u": 0.125}},
                                           uncertainty=table).inputs}
    assert (by[f"{e1} step"].u, by[f"{e2} step"].u) == (0.125, 0.125)


def test_a_calibrations_correlation_is_checked(tmp_path, capsys):
    """A [calibration] correlation edited into nonsense is refused, naming it; the six digits it
    was written to are forgiven."""
    out = tmp_path / "c.toml"
    run_json(capsys, "calibrate", "examples/five_bar_calibration.csv", "--device", FIVE_BAR,
             "--instrument-sigma", "0.02", "--out", out, "--date", "2026-12-14")
    dev = kv.load_device(out)
    corr = np.array(dev.calibration.get("correlation"))
    assert np.allclose(position_budget(dev.mechanism, dev.calibration).correlation[
        :len(corr), :len(corr)], corr, atol=1e-5)
    bad = corr.copy()
    bad[0, 1] = bad[1, 0] = 1.5
    text = out.read_text()
    line = next(x for x in text.splitlines() if x.startswith("correlation = "))
    broken = tmp_path / "broken.toml"
    broken.write_text(text.replace(line, f"correlation = {bad.tolist()}"))
    with pytest.raises(kv.DeviceFileError, match=r"calibration\.correlation = .*not a "
                                                 "correlation matrix"):
        kv.load_mechanism(broken)       # checked once, as the file is read
    code, _, err = run(capsys, "uncertainty", "--device", broken, "--at", "0,300")
    assert code == 2 and "calibration.correlation" in err and "\n" not in err.strip()


@pytest.mark.parametrize(("entry", "message"), [
    ("Rx = { u = 0.1 }", "unknown input"),
    ("R = { u = -0.1 }", "must be >= 0"),
    ("R = { u = 0.1, distribution = \"cauchy\" }", "distribution must be one of"),
    ("R = { half_width = 0.1, distribution = \"normal\" }", "no half-width"),
    ("R = { u = 0.1, half_width = 0.2 }", "one of them"),
    ("R = { u = 0.1, colour = 1 }", "unknown field"),
    ("R = 0.1", "inline tables"),
    ("L = { value = 3.0, u = 0.1 }", "only temperature takes a value"),
])
def test_bad_uncertainty_tables_are_refused(tmp_path, entry, message):
    path = tmp_path / "d.toml"
    path.write_text(kv.device_file_text(kv.load_mechanism(None)) + f"\n[uncertainty]\n{entry}\n")
    with pytest.raises(kv.DeviceFileError, match=message):
        kv.load_device(path)
    assert kv.load_mechanism(path).parameters == kv.load_mechanism(None).parameters


def test_bad_budgets_are_refused():
    ok = Input("a", "instrument", "x", 0.0, 0.1, "mm")
    with pytest.raises(InvalidInputError, match="finite"):
        Input("a", "instrument", "x", 0.0, float("nan"), "mm")
    with pytest.raises(InvalidInputError, match=">= 0"):
        Input("a", "instrument", "x", 0.0, -1.0, "mm")
    with pytest.raises(InvalidInputError, match="distribution"):
        Input("a", "instrument", "x", 0.0, 0.1, "mm", distribution="gamma")  # type: ignore
    b = Input("b", "instrument", "z", 0.0, 0.1, "mm")
    with pytest.raises(InvalidInputError, match="symmetric"):
        Budget((ok, b), np.array([[1.0, 0.5], [0.2, 1.0]]))
    with pytest.raises(InvalidInputError, match="semi-definite"):
        Budget((ok, b, Input("c", "scale", "", 0.0, 1e-3, "1")),
               np.array([[1, 0.9, -0.9], [0.9, 1, 0.9], [-0.9, 0.9, 1.0]]))
    rect = Input("r", "instrument", "z", 0.0, 0.1, "mm", distribution="rectangular")
    with pytest.raises(InvalidInputError, match="must be normal"):
        Budget((ok, rect), np.array([[1.0, 0.5], [0.5, 1.0]]))
    with pytest.raises(InvalidInputError, match="twice"):
        Budget.independent([ok, ok])


@pytest.mark.parametrize("text", ["R", "R=", "R=abc", "=0.1"])
def test_bad_cli_inputs_are_refused(text):
    with pytest.raises(InvalidInputError):
        parse_cli_input(text)


def test_the_cli_input_forms():
    assert parse_cli_input("R=0.05")[1]["u"] == 0.05
    name, entry = parse_cli_input("temperature=+-2:triangular")
    assert name == "temperature" and entry["half_width"] == 2.0
    assert entry["distribution"] == "triangular"


def test_the_map_is_the_gum_at_every_grid_point(cutter):
    b = position_budget(cutter)
    grid, result = gum_map(cutter, b, 21)
    i, j = 10, 7
    if np.isfinite(result.u[i, j]).all():
        q, _ = cutter.inverse(grid[i, j])
        single = gum(cutter, b, q)
        assert result.u[i, j] == pytest.approx(single.u, rel=1e-12)
    assert np.isnan(result.u).any() and np.isfinite(result.u).any()


# ------------------------------------------------------------------ the command line
def test_uncertainty_json_has_every_key(capsys):
    doc = run_json(capsys, "uncertainty", "--at", "24.987,25.354", "--frame", "home",
                   "--monte-carlo", "--seed", "1")
    row = doc["budget"][0]
    assert set(row) >= {"name", "value", "u", "distribution", "sensitivity", "contribution",
                        "share"}
    assert set(doc) >= {"covariance", "u_combined", "k", "U", "dof_eff", "ellipse",
                        "monte_carlo", "gum_valid"}
    assert set(doc["monte_carlo"]) >= {"trials", "tolerance", "mean", "std", "interval"}
    assert doc["dof_eff"] == [None, None] and doc["dof_reason"]
    assert doc["point"] == pytest.approx(list(POINT_6), abs=1e-6)


def test_uncertainty_over_a_campaign_with_the_gauge(capsys, tmp_path):
    doc = run_json(capsys, "uncertainty", "--gauge", example_path(GAUGE_FILE), "--campaign-csv",
                   "src/kinverify/data/paper_coordinate_measurements.csv", "--figures",
                   tmp_path)
    assert [p["point_id"] for p in doc["points"]] == ["6", "7", "8", "9", "10"]
    names = [r["name"] for r in doc["points"][0]["budget"]]
    assert "instrument x" in names and "instrument scale" in names
    for name in ("uncertainty_map", "uncertainty_budget", "uncertainty_ellipses"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000


@pytest.mark.parametrize(("args", "message"), [
    (["--at", "500,500", "--frame", "home"], "out of reach"),
    (["--input", "Rz=0.1"], "unknown input"),
    (["--input", "R=-0.1"], "≥ 0"),
    (["--input", "R=0.1:cauchy"], "distribution must be one of"),
    (["--frame", "moon"], "frame must be one of"),
    (["--trials", "20000"], "needs --monte-carlo"),
    (["--monte-carlo", "--trials", "100"], "10000"),
    (["--at", "1,2", "--campaign-csv", "x.csv"], "not both"),
    (["--instrument-sigma", "0"], "Invalid value for '--instrument-sigma'"),
    (["--input", "R=1e308"], "within ± 1e+09"),
    (["--input", "Rc=1e300"], "within ± 1e+09"),
    (["--instrument-sigma", "1e308"], "not in the range 0<x<=1000.0"),
    (["--input", "temperature=1e4"], "temperature deviation"),
    (["--monte-carlo", "--trials", "99999999999999"], "10000000"),
    (["--figures", ""], "--figures is empty"),
    (["--campaign-csv", "{one}", "--frame-fit"], "coincide"),
    (["--gauge", "{gauge0}"], "a gauge distance is a length in (0, 10000] mm"),
    (["--device", "{hot}"], "temperature deviation from 20 degC"),
    (["--device", "{badcal}"], "must be 3 numbers, one per estimated parameter"),
])
def test_bad_input_is_one_line(capsys, tmp_path, args, message):
    """Each one line, exit 2: no traceback, no numpy warning, no NaN printed with exit 0."""
    one = tmp_path / "one.csv"
    lines = Path("src/kinverify/data/paper_coordinate_measurements.csv").read_text().splitlines()
    body = [x for x in lines if not x.startswith("#")]
    one.write_text("\n".join(body[:2]) + "\n")
    gauge = Path(example_path(GAUGE_FILE)).read_text().splitlines()
    k = next(i for i, x in enumerate(gauge) if x.startswith("actual"))
    cells = gauge[k].split(",")
    gauge[k] = ",".join([*cells[:2], "0", *cells[3:]])      # P1_P2 = 0 mm
    (tmp_path / "g0.csv").write_text("\n".join(gauge) + "\n")
    default = kv.device_file_text(kv.load_mechanism(None))
    (tmp_path / "hot.toml").write_text(default + "\n[uncertainty]\ntemperature = { value = "
                                       "1e6, half_width = 2.0 }\n")
    cal = tmp_path / "cal.toml"
    run(capsys, "calibrate", "examples/joint_cutter_calibration.csv", "--instrument-sigma",
        "0.01", "--out", cal, "--date", "2026-12-14")
    (tmp_path / "badcal.toml").write_text(cal.read_text().replace("std_errors = [",
                                                                  'std_errors = ["a", '))
    paths = {"one": one, "gauge0": tmp_path / "g0.csv", "hot": tmp_path / "hot.toml",
             "badcal": tmp_path / "badcal.toml"}
    code, out, err = run(capsys, "uncertainty", *[a.format(**paths) for a in args])
    assert code == 2 and message in err and err.count("\n") == 1, err
    assert "nan" not in out


# ------------------------------------------------------------------ a campaign's errors
def test_errors_beyond_the_measurement_uncertainty_are_told_from_noise(cutter):
    """A simulated campaign: 5 replicates of 6 postures measured with 0.02 mm noise, the
    device perfect at three of them and 0.5 mm off at the others (a shifted measured point):
    exactly the displaced points' errors exceed their U, judged from the campaign's own
    replicates."""
    from calsim import campaign, random_inputs
    from kinverify.uncertainty.campaign import campaign_uncertainty

    q = random_inputs(cutter, 6, seed=31)
    m = campaign(cutter, cutter, q, noise=0.02, seed=32, frame="home", replicates=5,
                 rotation_deg=(0, 0, 0), translation=(0, 0, 0))
    import dataclasses
    measured = m.measured.copy()
    off = [p for p in m.points[:3]]
    for p in off:
        measured[m.indices(p)] += np.array([0.3, 0.0, 0.4])
    m = dataclasses.replace(m, measured=measured)
    cu = campaign_uncertainty(m, cutter)
    assert cu.instrument_sigma == pytest.approx(0.02, rel=0.3)
    by = {p.point: p for p in cu.points}
    for p in m.points:
        assert by[p].exceeds is (p in off), (p, by[p])
        assert by[p].device_U == pytest.approx(float(cu.position[p].U_max))
    assert "3 of 6 points" in cu.conclusion
    # with the paper's gauge study the scale error enters: U grows with the point's distance
    gauge = load_gauge_study(example_path(GAUGE_FILE))
    cg = campaign_uncertainty(m, cutter, gauge=gauge)
    assert cg.scale_u is not None and all(p.U > 2 * 0.115 / math.sqrt(5) for p in cg.points)


def test_verify_reports_the_uncertainty(capsys, tmp_path):
    import json

    doc = run_json(capsys, "verify", "--out-dir", tmp_path / "r")
    assert "5 of 5 points' errors exceed" in doc["uncertainty"]
    results = json.loads((tmp_path / "r" / "results.json").read_text())
    un = results["uncertainty"]
    assert [p["point"] for p in un["points"]] == ["6", "7", "8", "9", "10"]
    assert all(p["U"] < p["error"] for p in un["points"])
    html = (tmp_path / "r" / "report.html").read_text()
    assert "<section id=\"uncertainty\">" in html and "position budget</h3>" in html


def test_the_registrations_covariance_enters_with_frame_fit(capsys):
    """--frame-fit: the measuring frame's six DOFs from the campaign's registration, correlated;
    their covariance in rad and mm (the registration reports degrees)."""
    from kinverify.campaign.files import load_measurements
    from kinverify.uncertainty.budget import frame_covariance_of
    from kinverify.verification.registration import register

    data = "src/kinverify/data/paper_coordinate_measurements.csv"
    m = load_measurements(data)
    reg = register(m.nominal, m.measured)
    cov = frame_covariance_of(reg)
    k = reg.covariance_names.index("ry")
    assert cov[1, 1] == pytest.approx(reg.covariance[k, k] * math.radians(1) ** 2)
    doc = run_json(capsys, "uncertainty", "--campaign-csv", data, "--frame-fit")
    rows = {r["name"]: r for r in doc["points"][0]["budget"]}
    assert {"frame rx", "frame ty", "frame tz"} <= set(rows)
    # the frame's six inputs are correlated but of infinite degrees of freedom: W-S still holds
    assert doc["points"][0]["dof_eff"] == [None, None]
    assert "infinite" in doc["points"][0]["dof_reason"]
    # tx moves x one to one, ty (out of the plane) nothing in it
    assert rows["frame tx"]["sensitivity"] == pytest.approx([1.0, 0.0])
    assert rows["frame ty"]["sensitivity"] == pytest.approx([0.0, 0.0])
    code, _, err = run(capsys, "uncertainty", "--frame-fit")
    assert code == 2 and "needs --campaign-csv" in err


@pytest.mark.parametrize(("points", "replicates", "trials"), [(400, 3, 5), (5, 2, 400)])
def test_a_perfect_device_is_flagged_at_the_stated_rate(cutter, points, replicates, trials):
    """No device error, isotropic normal noise of unknown sigma: each point's error is called
    real 4.55 % of the time (the 95.45 % level), with many degrees of freedom (chi^2_3) and with
    few (3 F(3, nu): the chi^2 point would flag about 8.5 % at nu = 15)."""
    from kinverify.campaign.records import MeasurementSet
    from kinverify.uncertainty.campaign import campaign_uncertainty, critical_mahalanobis2

    rng = np.random.default_rng(2026)
    flags = []
    for _ in range(trials):
        nominal = np.repeat(rng.uniform(-50, 50, (points, 3)), replicates, axis=0)
        measured = nominal + rng.normal(0.0, 0.05, nominal.shape)
        ids = np.repeat(np.arange(points), replicates)
        m = MeasurementSet.from_arrays(ids, ["accuracy"] * len(ids), nominal, measured,
                                       frame="device")
        cu = campaign_uncertainty(m, cutter)
        assert cu.instrument_dof == 3 * points * (replicates - 1)
        flags += [p.exceeds for p in cu.points]
    rate = np.mean(flags)
    se = math.sqrt(0.0455 * 0.9545 / len(flags))
    assert abs(rate - 0.0455) < 4 * se, rate
    assert critical_mahalanobis2(math.inf) == pytest.approx(8.0249, abs=1e-3)
    assert critical_mahalanobis2(15) > critical_mahalanobis2(1e6) > 8.02


def test_the_decision_is_the_ellipsoid_not_the_length(cutter):
    """U is the coverage ellipsoid's radius along the error: exceeds is exactly |e| > U, and a
    long arm (the scale error) stretches U along the arm, not across it."""
    from kinverify.campaign.records import MeasurementSet
    from kinverify.uncertainty.campaign import campaign_uncertainty

    gauge = load_gauge_study(example_path(GAUGE_FILE))
    nominal = np.array([[400.0, 0.0, 0.0], [400.0, 0.0, 0.0]])
    for shift, along in (([0.9, 0, 0], True), ([0, 0.9, 0], False)):
        measured = nominal + np.array(shift)
        m = MeasurementSet.from_arrays(["a", "a"], ["accuracy"] * 2, nominal, measured,
                                       frame="device")
        p = campaign_uncertainty(m, cutter, gauge=gauge).points[0]
        assert p.exceeds is (p.error > p.U)
        assert p.exceeds is (not along), p     # the scale's 0.49 % x 400 mm covers x only


@pytest.mark.parametrize("args", [
    ["examples/five_bar_campaign.csv"],                      # a campaign of another device
    ["src/kinverify/data/paper_coordinate_measurements.csv", "--device",
     "examples/five_bar.toml"],                              # a frame that is not the device's
])
def test_verify_without_a_position_budget_still_reports(capsys, tmp_path, args):
    """When the campaign's points cannot be put in the device's frame there is no position
    budget at them: the report says the measurement's part and leaves the budget out."""
    code, _, err = run(capsys, "verify", *args, "--out-dir", tmp_path / "r")
    assert code == 0, err
    html = (tmp_path / "r" / "report.html").read_text()
    assert '<section id="uncertainty">' in html and "position budget</h3>" not in html


def test_a_monte_carlo_too_small_to_judge_says_so(cutter, q6):
    """A fixed 20,000 trials: the GUM is not judged (None, with the reason), whatever the
    distances; the adaptive run at the same seed judges."""
    b = position_budget(cutter)
    g = gum(cutter, b, q6, frame="home")
    small = validate(g, monte_carlo(cutter, b, q6, frame="home", seed=3, trials=20_000))
    assert small.valid is None and "too few" in small.reason
    full = validate(g, monte_carlo(cutter, b, q6, frame="home", seed=3))
    assert full.valid is not None


def test_the_convergence_test_is_jcgm_101_7_9(cutter):
    """Block statistics whose averages scatter by less than half the numerical tolerance
    converge; scatter ten times as large does not; the tolerance is that of the standard
    uncertainty's leading digits."""
    from kinverify.uncertainty.montecarlo import _converged

    rng = np.random.default_rng(5)
    base = np.array([300.0, 100.0, 0.0123, 0.0456, 299.97, 99.9, 300.03, 100.1])
    delta = numerical_tolerance(0.0456, 2)
    assert delta == pytest.approx(0.0005)
    for scatter, expected in ((0.1, True), (10.0, False)):
        h = 50
        stats = base + rng.normal(0.0, scatter * numerical_tolerance(0.0123, 2) * math.sqrt(h),
                                  (h, 8))
        stats[:, 2:4] = [0.0123, 0.0456]
        tol, ok = _converged(stats, 2)
        assert tol == pytest.approx(delta) and ok is expected


def test_threads_do_not_change_the_result(cutter, q6):
    b = position_budget(cutter)
    one = monte_carlo(cutter, b, q6, frame="home", seed=9, trials=60_000, workers=1)
    two = monte_carlo(cutter, b, q6, frame="home", seed=9, trials=60_000, workers=2,
                      batch_size=20_000)
    assert np.array_equal(one.interval, two.interval) and np.array_equal(one.std, two.std)


def test_a_posture_near_a_singularity_is_said_so(capsys):
    """The five-bar close to a singularity: its inputs' Jacobian is ill-conditioned, and the
    budget says the linearisation may not hold; the joint cutter's point 6 is far from it."""
    far = run_json(capsys, "uncertainty", "--at", "24.987,25.354", "--frame", "home")
    assert far["near_singular"] is False and far["condition_number"] < 3
    fb = kv.load_mechanism(FIVE_BAR)
    near = run_json(capsys, "uncertainty", "--device", FIVE_BAR, "--at", "46.26,-41.11")
    assert near["near_singular"] is True and near["condition_number"] > 100
    assert near["condition_number"] == pytest.approx(float(kv._linalg.condition_number(
        fb.jacobian_inputs(fb.checked_inverse(np.array([46.26, -41.11]), "device")))))
    code, out, _ = run(capsys, "uncertainty", "--device", FIVE_BAR, "--at", "46.26,-41.11")
    assert code == 0 and "near a singularity" in out


def test_the_terminal_writes_the_results_uncertainties_with_two_digits_rounded_up(capsys):
    """GUM 7.2.6: u and U of the point, the ellipse's semi-axes and U in the least certain
    direction to two significant digits, never below the full-precision value of --json."""
    import re
    code, out, err = run(capsys, "uncertainty", "--at", "24.987,25.354", "--frame", "home")
    assert code == 0, err
    doc = run_json(capsys, "uncertainty", "--at", "24.987,25.354", "--frame", "home")
    line = next(x for x in out.splitlines() if x.startswith("  combined:"))
    shown = dict(re.findall(r"(U\(\w\)|u\(\w\)) = ([0-9.]+) mm", line))
    full = {"u(x)": doc["u_combined"][0], "u(z)": doc["u_combined"][1], "U(x)": doc["U"][0],
            "U(z)": doc["U"][1]}
    assert set(shown) == set(full)
    for key, text in shown.items():
        assert len(text.replace(".", "").lstrip("0")) == 2, (key, text)
        assert full[key] <= float(text) <= full[key] * 1.1 + 1e-12, (key, text)


def test_the_in_memory_monte_carlo_refuses_more_trials_than_it_can_hold(cutter, q6):
    """3 x 10^8 trials ran 35 s and died of MemoryError (issue 22, item 19): refused at once,
    naming the limit and the streamed function that takes them."""
    b = position_budget(cutter)
    with pytest.raises(InvalidInputError, match=r"trials beyond 10,000,000 are held in memory"
                                                r".*monte_carlo_streamed"):
        monte_carlo(cutter, b, q6, frame="home", trials=3 * 10**8)
