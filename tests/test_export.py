"""The corrected device file (issue 21, items 2, 8 and 13): it loads in every command whatever
parameter was estimated, its values carry the digits their uncertainty deserves (the same text
on every machine, the model reproduced well below its uncertainty), and it carries the
measuring frame the calibration estimated, which verify and analyze apply."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import kinverify as kv
from calsim import campaign, random_inputs
from clitools import run, run_json
from kinverify.calibration import calibrate
from kinverify.calibration.export import (
    DIGITS_BELOW_UNCERTAINTY,
    REPRODUCTION_FRACTION,
    Export,
    rounded,
)
from kinverify.campaign.files import load_measurements
from kinverify.measuring_frame import MeasuringFrame
from kinverify.mechanism import display_unit
from kinverify.verification.calibrated_frame import calibrated_frame_errors

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FIVE_BAR = EXAMPLES / "five_bar.toml"
JC_CAMPAIGN = EXAMPLES / "joint_cutter_calibration.csv"
FB_CAMPAIGN = EXAMPLES / "five_bar_calibration.csv"
FB_OTHER = EXAMPLES / "five_bar_campaign.csv"


@pytest.fixture(scope="module")
def base_calibrations():
    """One real calibration of each mechanism on its example (no validation: fast)."""
    out = {}
    for kind, device, csv, sigma in (("joint_cutter", None, JC_CAMPAIGN, 0.01),
                                     ("five_bar", FIVE_BAR, FB_CAMPAIGN, 0.02)):
        mech = kv.load_mechanism(device)
        m = load_measurements(csv, inputs=mech.inputs)
        out[kind] = (calibrate(mech, m, instrument_sigma=sigma, validate=False), csv, m.frame)
    return out


def _only(cal, name: str, change: float, u: float):
    """``cal`` as if it had estimated ``name`` alone: nominal + change, standard error u."""
    est = {n: dataclasses.replace(p, estimate=p.nominal, std_error=None, std_error_noise=None,
                                  held=True, reason="held (test)")
           for n, p in cal.parameters.items()}
    p = est[name]
    est[name] = dataclasses.replace(p, estimate=p.nominal + change, std_error=u,
                                    std_error_noise=u, held=False, reason=None)
    values = np.array([est[n].estimate for n in cal.mechanism.parameters.names])
    return dataclasses.replace(cal, parameters=est, estimated=(name,), correlation=np.eye(7),
                               covariance=np.array([[u * u]]),
                               calibrated=cal.mechanism.with_parameters(values))


_PARAMETERS = ([("joint_cutter", n) for n in kv.load_mechanism(None).parameters.names]
               + [("five_bar", n) for n in kv.load_mechanism(FIVE_BAR).parameters.names])


@pytest.mark.parametrize(("kind", "name"), _PARAMETERS, ids=[f"{k}-{n}" for k, n in _PARAMETERS])
def test_every_estimated_parameter_gives_a_file_every_command_loads(
        base_calibrations, kind, name, tmp_path, capsys):
    """Item 2: whatever was estimated (an encoder scale makes the servo's lead / kappa no longer
    a whole number of counts, unless the lead follows), the file loads in device, fk/ik's
    reader, uncertainty and analyze, and writes back to the same text."""
    cal, csv, frame = base_calibrations[kind]
    p = cal.mechanism.parameters[name]
    u = p.standard_uncertainty or 1e-3 * max(abs(p.nominal), 1.0)
    # three standard uncertainties and an awkward tail: a change no file holds exactly
    out = tmp_path / "c.toml"
    export = Export(_only(cal, name, 3.0 * u * (1 + math.pi * 1e-3), u), campaign=csv,
                    force=True, campaign_frame=frame, date="2026-12-14")
    export.write(out)
    device = kv.load_mechanism(out)
    written = device.parameters[name].nominal
    factor = display_unit(p.unit)[1]
    assert abs(written - (p.nominal + 3.0 * u * (1 + math.pi * 1e-3))) <= 5e-5 * u * (1 + 1e-9)
    shown = written * factor
    assert written != p.nominal and shown == pytest.approx(rounded(shown, u * factor),
                                                           rel=1e-13, abs=1e-300)
    assert kv.device_file_text(device, header="") == kv.device_file_text(
        kv.load_mechanism(_write(tmp_path / "again.toml", kv.device_file_text(device))))
    device_args = ["--device", out]
    for args in (["device", *device_args], ["uncertainty", *device_args],
                 ["analyze", csv, *device_args]):
        code, _, err = run(capsys, *args)
        assert code == 0, (args[0], err)
    if kind == "joint_cutter":  # the encoders' counts per revolution are hardware: they stay
        for new, old, kappa, old_kappa in zip(device.servo, cal.mechanism.servo,
                                              (device.geometry.kappa1, device.geometry.kappa2),
                                              (cal.mechanism.geometry.kappa1,
                                               cal.mechanism.geometry.kappa2), strict=True):
            assert new.lead / abs(kappa) == pytest.approx(round(old.lead / abs(old_kappa)),
                                                          rel=1e-11)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_calibrate_free_kappa2_out_loads_in_device(capsys, tmp_path):
    """The issue's own command line: calibrate --free kappa2 --out c.toml && device --device
    c.toml (exit 2 before: lead / kappa2 = 2006.96 counts per revolution)."""
    out = tmp_path / "c.toml"
    code, _, err = run(capsys, "calibrate", JC_CAMPAIGN, "--instrument-sigma", "0.01", "--free",
                       "kappa2", "--out", out, "--date", "2026-12-14")
    assert code == 0, err
    code, _, err = run(capsys, "device", "--device", out)
    assert code == 0, err
    jc = kv.load_mechanism(out)
    assert jc.geometry.kappa2 != 0.0025 and jc.servo[1].lead / jc.geometry.kappa2 == \
        pytest.approx(2000.0, rel=1e-12) and jc.servo[0].lead == 5.0


# ------------------------------------------------------------------ item 13: the digits
def _bumped(cal, ulps: int):
    """The calibration with every estimate, standard error and frame value moved by ``ulps``
    units in the last place: what another machine's BLAS might give."""
    def bump(x):
        x = float(x)
        for _ in range(abs(ulps)):
            x = float(np.nextafter(x, math.inf if ulps > 0 else -math.inf))
        return x

    est = {n: p if p.held else dataclasses.replace(p, estimate=bump(p.estimate),
                                                   std_error=bump(p.std_error))
           for n, p in cal.parameters.items()}
    frame = {"rotation_deg": [bump(v) for v in cal.frame["rotation_deg"]],
             "translation": [bump(v) for v in cal.frame["translation"]],
             "std_errors": {k: None if v is None else bump(v)
                            for k, v in cal.frame["std_errors"].items()}}
    values = np.array([est[n].estimate for n in cal.mechanism.parameters.names])
    return dataclasses.replace(cal, parameters=est, frame=frame,
                               calibrated=cal.mechanism.with_parameters(values))


@pytest.mark.parametrize("kind", ["joint_cutter", "five_bar"])
def test_the_file_text_does_not_depend_on_the_last_bits(base_calibrations, kind):
    """The same campaign gives the same file on every machine: the estimates' last bits (1 or
    3 ulps either way) do not reach the text, which the values' repr did before."""
    cal, csv, frame = base_calibrations[kind]
    text = Export(cal, campaign=csv, force=True, campaign_frame=frame, date="2026-12-14").text
    for ulps in (1, -1, 3, -3):
        other = Export(_bumped(cal, ulps), campaign=csv, force=True, campaign_frame=frame,
                       date="2026-12-14").text
        assert other == text, ulps


@pytest.mark.parametrize(("kind", "free"), [("joint_cutter", ()), ("joint_cutter", ("kappa2",)),
                                            ("five_bar", ())])
def test_the_rounded_device_reproduces_the_model_well_below_its_uncertainty(
        base_calibrations, kind, free):
    """At every posture of the campaign (and a spread of others), the corrected device's
    point lies within REPRODUCTION_FRACTION of the point's standard uncertainty (its best-known
    direction, the estimates' correlations included) of the calibrated model's; and each value
    has no more digits than the rule gives (it is its own rounding), fewer than repr's 17."""
    cal, csv, frame = base_calibrations[kind]
    if free:
        mech = cal.mechanism
        cal = calibrate(mech, load_measurements(csv, inputs=mech.inputs), instrument_sigma=0.01,
                        free=free, validate=False)
    device = Export(cal, campaign=csv, force=True, campaign_frame=frame).device.mechanism
    mech = cal.mechanism
    m = load_measurements(csv, inputs=mech.inputs)
    q = np.concatenate([np.asarray(m.inputs), random_inputs(mech, 200, seed=3)])
    exact, ok_exact = cal.calibrated.forward(q)
    placed, ok = device.forward(q)
    keep = ok & ok_exact
    idx = [mech.parameters.index(n) for n in cal.estimated]
    jac = cal.calibrated.jacobian_params(q[keep])[..., idx]
    cov = np.einsum("nij,jk,nlk->nil", jac, cal.covariance, jac)
    moved = placed[keep] - exact[keep]
    # how far each point moved in its own standard uncertainties, in the direction it moved
    # (Mahalanobis: the point's covariance J C J^T, the estimates' correlations included)
    shift = np.sqrt(np.einsum("ni,ni->n", moved, np.linalg.solve(cov, moved[..., None])[..., 0]))
    assert keep.sum() > 150
    assert np.max(shift) < REPRODUCTION_FRACTION
    # the bound the module states: never more than the estimates' own shift
    d = (device.parameters.to_vector() - cal.calibrated.parameters.to_vector())[idx]
    bound = math.sqrt(d @ np.linalg.solve(cal.covariance, d))
    assert np.max(shift) <= bound * (1 + 1e-6) and bound < REPRODUCTION_FRACTION
    assert np.max(np.abs(moved)) > 0  # the values were rounded (not repr's 17 digits)
    for name in cal.estimated:
        p = cal.parameters[name]
        factor = display_unit(p.unit)[1]
        shown = device.parameters[name].nominal * factor
        e = math.floor(math.log10(p.std_error * factor))
        assert shown == pytest.approx(round(shown, DIGITS_BELOW_UNCERTAINTY - e), abs=1e-12 *
                                      max(1.0, abs(shown))), name
        assert abs(shown - p.estimate * factor) <= 0.5 * 10.0 ** (e - DIGITS_BELOW_UNCERTAINTY)


def test_rounded_follows_the_leading_digit_of_the_uncertainty():
    assert rounded(100.3487163995165, 0.0411334) == 100.348716
    assert rounded(-59.41798882578945, 9.67457) == -59.418
    assert rounded(0.0024913269123, 1.608e-6) == 0.0024913269
    assert rounded(1234.5678, 2500.0) == 1234.6
    assert rounded(1.23456789012345678, None) == 1.23456789012
    assert rounded(1.23456789012345678, math.inf) == 1.23456789012
    assert str(rounded(-1e-12, 0.5)) == "0.0"  # no "-0.0" in a file


# ------------------------------------------------------------------ item 8: the frame
def test_the_frame_maps_as_scipy_says():
    """An independent check of the convention: R = scipy's extrinsic "xyz" (fixed-axis
    x-y-z), measured = R p + t; to_campaign inverts it."""
    rng = np.random.default_rng(5)
    angles, t = (0.3, -0.2, 40.0), (0.4, -0.3, 12.0)
    f = MeasuringFrame("calibrated", "home", angles, t)
    p = rng.normal(0, 100, (20, 3))
    measured = Rotation.from_euler("xyz", angles, degrees=True).apply(p) + np.array(t)
    np.testing.assert_allclose(f.from_campaign(p), measured, atol=1e-12)
    np.testing.assert_allclose(f.to_campaign(measured), p, atol=1e-12)


@pytest.fixture(scope="module")
def jc_corrected(tmp_path_factory):
    """calibrate --instrument-sigma 0.01 --out c.toml on the joint cutter's example, and its
    Calibration as the library gives it."""
    folder = tmp_path_factory.mktemp("jc")
    out = folder / "c.toml"
    from kinverify.cli import main

    assert main(["calibrate", str(JC_CAMPAIGN), "--instrument-sigma", "0.01", "--out",
                 str(out), "--date", "2026-12-14"]) == 0
    mech = kv.load_mechanism(None)
    cal = calibrate(mech, load_measurements(JC_CAMPAIGN, inputs=mech.inputs),
                    instrument_sigma=0.01)
    return out, cal


def test_the_corrected_file_carries_the_frame_the_calibration_estimated(jc_corrected):
    out, cal = jc_corrected
    frame = kv.load_device(out).calibration.frame
    assert frame is not None and frame.name == "calibrated" and frame.campaign_frame == "home"
    se = cal.frame["std_errors"]
    for k, (v, w) in enumerate(zip(frame.rotation_deg, cal.frame["rotation_deg"], strict=True)):
        assert abs(v - w) <= 5e-5 * se[("rx", "ry", "rz")[k]]
    for k, (v, w) in enumerate(zip(frame.translation, cal.frame["translation"], strict=True)):
        assert abs(v - w) <= 5e-5 * se[("tx", "ty", "tz")[k]]
    # new parameter values drop the calibration record: it described the old ones
    dev = kv.load_device(out)
    mech = dev.mechanism
    values = mech.parameters.to_vector()
    values[1] += 1e-3
    assert dev.with_mechanism(mech.with_parameters(values)).calibration is None
    assert kv.load_mechanism(out).parameters == mech.parameters   # the kinematics alone


def test_verify_on_the_calibration_campaign_shows_its_residuals(jc_corrected, capsys,
                                                                tmp_path):
    """The acceptance check of item 8: verify --device corrected.toml on the calibration's own
    campaign gives, in the calibrated frame, the calibration's in-sample residuals (largest and
    mean, and each observation's), far below the errors as measured."""
    out, cal = jc_corrected
    doc = run_json(capsys, "verify", JC_CAMPAIGN, "--device", out, "--out-dir",
                   tmp_path / "r")
    s = doc["summary"]
    cf = s["calibrated_frame"]
    assert cf["applied"] and cf["same_campaign"] is True and cf["name"] == "calibrated"
    assert cf["largest_error"]["error"] == pytest.approx(cal.after.max(), abs=2e-4)
    assert cf["mean_error"] == pytest.approx(cal.after.mean(), abs=2e-4)
    assert s["largest_error"]["error"] > 0.7 and s["mean_error"] > 0.6  # as measured
    assert cf["largest_error"]["error"] < 0.06 * s["largest_error"]["error"]
    results = json.loads((tmp_path / "r" / "results.json").read_text())
    per = results["analysis"]["calibrated_frame"]["errors"]
    np.testing.assert_allclose(per, cal.after, atol=2e-4)
    assert results["summary"]["calibrated_frame"]["mean_error"] == cf["mean_error"]
    html = (tmp_path / "r" / "report.html").read_text()
    assert "error in the calibrated frame" in html
    code, text, err = run(capsys, "verify", JC_CAMPAIGN, "--device", out, "--out-dir",
                          tmp_path / "r2")
    assert code == 0, err
    line = next(x for x in text.splitlines() if "in the calibrated frame" in x)
    assert f"largest error {cal.after.max():.3f} mm" in line
    assert f"mean {cal.after.mean():.3f} mm" in line
    assert "largest error 0.748 mm" in text  # as measured, still shown


def test_analyze_shows_the_errors_in_the_calibrated_frame(jc_corrected, capsys):
    out, cal = jc_corrected
    doc = run_json(capsys, "analyze", JC_CAMPAIGN, "--device", out)
    assert doc["calibrated_frame"]["applied"]
    np.testing.assert_allclose(doc["calibrated_frame"]["errors"], cal.after, atol=2e-4)
    code, text, _ = run(capsys, "analyze", JC_CAMPAIGN, "--device", out)
    assert code == 0 and "in the calibrated frame" in text
    # the nominal device carries no calibrated frame: nothing is said
    assert run_json(capsys, "analyze", JC_CAMPAIGN)["calibrated_frame"] is None


def test_another_campaign_is_said_to_be_another_and_another_frame_is_not_mapped(capsys,
                                                                                tmp_path):
    out = tmp_path / "fb.toml"
    run_json(capsys, "calibrate", FB_CAMPAIGN, "--device", FIVE_BAR, "--instrument-sigma",
             "0.02", "--out", out, "--date", "2026-12-14")
    code, text, err = run(capsys, "verify", FB_OTHER, "--device", out, "--out-dir",
                          tmp_path / "r")
    assert code == 0, err
    assert "in the calibrated frame" in text and "it holds while the instrument" in text
    device = kv.load_device(out)
    m = load_measurements(FB_OTHER, inputs=device.mechanism.inputs)
    assert device.calibration.frame is not None
    cf = calibrated_frame_errors(dataclasses.replace(m, frame="home"), device.calibration, None)
    assert cf is not None and not cf["applied"] and "given as measured only" in cf["note"]
    assert "largest_error" not in cf


def test_the_frame_is_the_simulated_misalignment(tmp_path):
    """On a simulated campaign with a known measuring frame, the corrected file's frame is
    that frame to within 3 standard errors, and the errors in it are the noise's."""
    fb = kv.load_mechanism(FIVE_BAR)
    q = random_inputs(fb, 40, seed=11)
    m = campaign(fb, fb, q, noise=0.005, seed=11, rotation_deg=(0.5, -0.3, 1.5),
                 translation=(2.0, -1.0, 0.5))
    cal = calibrate(fb, m, instrument_sigma=0.005, validate=False)
    csv = tmp_path / "c.csv"
    csv.write_text("simulated\n")  # the file the record hashes
    corrected = Export(cal, campaign=csv, force=True, campaign_frame=m.frame).device
    device = corrected.mechanism
    frame = corrected.calibration.frame
    assert frame is not None and frame.rotation_std_deg is not None
    assert frame.translation_std is not None
    for got, true, se in zip((*frame.rotation_deg, *frame.translation),
                             (0.5, -0.3, 1.5, 2.0, -1.0, 0.5),
                             (*frame.rotation_std_deg, *frame.translation_std), strict=True):
        assert abs(got - true) < 3 * se + 1e-9
    cf = calibrated_frame_errors(dataclasses.replace(m, nominal=device.embed(
        device.forward(np.asarray(m.inputs))[0] - device.frame_origin(m.frame))),
        corrected.calibration)
    assert cf is not None and cf["applied"] and cf["same_campaign"] is None
    assert cf["rms_error"] < 3 * math.sqrt(3) * 0.005


def test_the_corrected_file_keeps_the_acceptance_and_uncertainty_tables(capsys, tmp_path):
    """Every section of the input is kept: [acceptance] and [uncertainty] too (the writer of the
    corrected file dropped them before, so verify --device corrected.toml lost its tolerance)."""
    device = tmp_path / "dev.toml"
    device.write_text(kv.device_file_text(kv.load_mechanism(None))
                      + "\n[acceptance]\nmax_position_error_mm = 2.5\n"
                      + "\n[uncertainty]\nR = { u = 0.02 }\n")
    out = tmp_path / "c.toml"
    code, _, err = run(capsys, "calibrate", JC_CAMPAIGN, "--device", device,
                       "--instrument-sigma", "0.01", "--out", out, "--date", "2026-12-14")
    assert code == 0, err
    corrected = kv.load_device(out)
    assert corrected.acceptance.as_table() == {"max_position_error_mm": 2.5}
    assert corrected.uncertainty == {"R": {"u": 0.02}}
    assert corrected.calibration.frame is not None
