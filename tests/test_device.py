"""The device apart from its mechanism (issue 23, items 1 and 4): ``kinverify.load_device`` gives
a frozen record of the mechanism and what its file says about it (the acceptance, the checked
[uncertainty] table, a typed calibration record, the text and its SHA-256); every section writes
back; the calibration record is read once, in library units; the registry of kinds is open and
a kind reads only its own sections."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib

import numpy as np
import pytest

import kinverify as kv
import kinverify.device_file as device_file
from kinverify.calibration_record import CalibrationRecord
from kinverify.device import Device, as_device, device_from_text
from kinverify.errors import InvalidInputError
from kinverify.five_bar import device_file as five_bar_file
from test_device_file import CUSTOM, FIVE_BAR, _same

CALIBRATION = """
[acceptance]
max_position_error_mm = 2.5
ap_mm = 1.5

[uncertainty]
R = { u = 0.02, type = "A", dof = 9, source = "CMM" }
encoders = { half_width = 1.0 }

[calibration]
date = "2026-12-14"
campaign = "c.csv"
estimated = ["L2", "R1"]
held = ["R", "L", "r1_home", "Rc", "kappa1", "kappa2", "e1_offset", "e2_offset"]
std_errors = [0.04, 0.05]
correlation = [[1.0, 0.2], [0.2, 1.0]]
notes = [["a", 1], ["b", 2.5]]

[calibration.frame]
name = "calibrated"
campaign_frame = "home"
rotation_deg = [0.3, -0.2, 0.25]
translation_mm = [0.4, -0.3, 0.2]
"""


def _write(path, text):
    path.write_text(text)
    return path


def test_a_device_holds_its_file(tmp_path):
    path = _write(tmp_path / "d.toml", CUSTOM + CALIBRATION)
    dev = kv.load_device(path)
    assert isinstance(dev, Device) and dev.source == str(path)
    assert dev.text == path.read_text()
    assert dev.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert dev.mechanism.parameters == kv.load_mechanism(path).parameters
    assert dev.acceptance.as_table() == {"max_position_error_mm": 2.5, "ap_mm": 1.5}
    assert dev.acceptance.source == f"{path} [acceptance]"
    assert dev.uncertainty == {"R": {"u": 0.02, "type": "A", "dof": 9, "source": "CMM"},
                               "encoders": {"half_width": 1.0}}
    assert dev.calibration.date == "2026-12-14" and dev.calibration.get("campaign") == "c.csv"
    # the built-in device: the text a campaign store records for it, and its hash
    built_in = kv.load_device()
    assert built_in.text == device_file.device_source_text(None)
    assert built_in.sha256 == device_file.device_sha256(built_in.text)
    assert built_in.source == "<built-in default_device.toml>"
    assert (built_in.acceptance, built_in.calibration, dict(built_in.uncertainty)) == (
        None, None, {})
    assert device_from_text(dev.text, "campaign 1's device").sha256 == dev.sha256


@pytest.mark.parametrize("text", [CUSTOM + CALIBRATION, FIVE_BAR + CALIBRATION.replace(
    '["L2", "R1"]', '["l21", "q1_offset"]').replace("R = { u", "l11 = { u").replace(
    'held = ["R", "L", "r1_home", "Rc", "kappa1", "kappa2", "e1_offset", "e2_offset"]',
    'held = ["a1x", "a1y", "a2y"]')], ids=["joint cutter", "five-bar"])
def test_every_section_writes_back(tmp_path, text):
    dev = kv.load_device(_write(tmp_path / "d.toml", text))
    written = kv.device_file_text(dev)
    _same(tomllib.loads(text), tomllib.loads(written))
    assert list(tomllib.loads(written))[-1] == "calibration"      # the record last
    assert written.rstrip().endswith('translation_mm = [0.4, -0.3, 0.2]')   # its frame last
    again = kv.load_device(_write(tmp_path / "again.toml", written))
    assert kv.device_file_text(again) == written                    # a fixed point
    assert again.calibration == dev.calibration and again.uncertainty == dev.uncertainty
    assert again.acceptance.as_table() == dev.acceptance.as_table()
    assert dev.file_text() == written
    # the mechanism alone writes its kinematics only
    alone = kv.device_file_text(dev.mechanism)
    assert set(tomllib.loads(alone)) == set(tomllib.loads(written)) - {
        "acceptance", "uncertainty", "calibration"}


def test_the_calibration_record_is_typed_once_in_library_units(tmp_path):
    """Standard errors in the file are in units at the user's edge (degrees for an offset):
    the record's are in the library's (rad); the joint correlation of the estimates and the held
    parameters that reach them, by hand."""
    fb = kv.load_mechanism(_write(tmp_path / "fb.toml", FIVE_BAR))
    table = {"date": "2026-12-14", "estimated": ["l21", "q2_offset"], "held": ["a1x"],
             "std_errors": [0.02, 0.01], "correlation": [[1.0, 0.5], [0.5, 1.0]],
             "held_correlated": ["q1_offset"],
             "held_correlation": [[0.3], [0.1]], "held_uncertainty": [0.02]}
    record = CalibrationRecord.from_table(table, "t", fb.parameters, fb.frames)
    assert record.estimated == ("l21", "q2_offset") and record.held == ("a1x",)
    assert record.estimates == {"l21": 160.0, "q2_offset": math.radians(-0.059)}
    np.testing.assert_array_equal(record.std_errors, [0.02, math.radians(0.01)])
    np.testing.assert_allclose(record.correlation, [[1.0, 0.5, 0.3], [0.5, 1.0, 0.1],
                                                    [0.3, 0.1, 1.0]], atol=1e-15)
    assert record.held_correlated == ("q1_offset",)
    assert record.held_uncertainty == {"q1_offset": pytest.approx(math.radians(0.02))}
    assert record.frame is None and record.date == "2026-12-14"
    for bad, message in ((dict(table, estimated=["l99"]), r"calibration\.estimated = \['l99'\]: "
                          r"must list parameters by name \(of a1x, a1y"),
                         (dict(table, correlation=[[1.0, 1.5], [1.5, 1.0]]),
                          "not a correlation matrix"),
                         (dict(table, std_errors=[0.1]), r"calibration\.std_errors = \[0\.1\]: "
                          "must be 2 numbers, one per estimated parameter"),
                         (dict(table, notes={"a": 1}), r"calibration\.notes = \{'a': 1\}: must "
                          "be text")):
        with pytest.raises(kv.DeviceFileError, match=message):
            CalibrationRecord.from_table(bad, "t", fb.parameters, fb.frames)


def test_a_device_is_frozen_and_reaches_no_callers_table(tmp_path):
    dev = kv.load_device(_write(tmp_path / "d.toml", CUSTOM + CALIBRATION))
    with pytest.raises(dataclasses.FrozenInstanceError):
        dev.acceptance = None  # type: ignore[misc]
    with pytest.raises(TypeError):
        dev.uncertainty["R"]["u"] = 1.0
    with pytest.raises(TypeError):
        dev.calibration.table["date"] = "never"
    assert not dev.calibration.std_errors.flags.writeable
    got = dev.calibration.get("notes")
    got[0].append("x")                                   # a copy: the record keeps its own
    assert dev.calibration.get("notes") == [["a", 1], ["b", 2.5]]
    table = {"R": {"u": 0.5}}
    mine = Device(dev.mechanism, uncertainty=table)
    table["R"]["u"] = 9.0
    assert mine.uncertainty == {"R": {"u": 0.5}} and mine.source == "<memory>"
    assert mine.text == kv.device_file_text(mine) and "u = 0.5" in mine.text
    assert mine.sha256 == device_file.device_sha256(mine.text)
    with pytest.raises(InvalidInputError, match="a Device's acceptance must be an Acceptance"):
        Device(dev.mechanism, acceptance={"max_position_error_mm": 1.0})  # type: ignore[arg-type]


def test_a_mechanism_alone_is_a_device_without_tables():
    jc = kv.load_mechanism(None)
    dev = as_device(jc)
    assert dev.mechanism is jc and dev.source == "<memory>"
    assert (dev.acceptance, dev.calibration, dict(dev.uncertainty)) == (None, None, {})
    assert dev.text == kv.device_file_text(jc) and as_device(dev) is dev

    class Elsewhere(kv.FiveBar):
        kind = "elsewhere"          # a kind no DeviceKind reads or writes

    odd = Elsewhere(a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150))
    assert as_device(odd).text == ""
    with pytest.raises(kv.DeviceFileError, match="no device file format for kind 'elsewhere' "
                                                 r"\(known: joint_cutter, five_bar"):
        kv.device_file_text(odd)


# ------------------------------------------------------------------ the registry of kinds
def test_the_built_in_kinds_are_registered_records():
    fb = device_file.kind_of("five_bar")
    assert fb.read is five_bar_file.from_document and fb.label == "five-bar"
    assert fb.sections == five_bar_file.SECTIONS and fb.mechanism_keys == ("working_mode",
                                                                          "leg_modes")
    assert fb.parameter_keys["l21"] == "geometry.distal"
    assert device_file.register_kind(fb) is fb                # the same record again: nothing
    other = dataclasses.replace(fb, label="another five-bar")
    with pytest.raises(InvalidInputError, match="'five_bar' is registered already"):
        device_file.register_kind(other)
    for bad, message in ((dict(sections=("geometry", "calibration")), "calibration is the "
                          "seam's"), (dict(kind="five bar"), "a word"),
                         (dict(read=None), "read must be callable")):
        with pytest.raises(InvalidInputError, match=message):
            dataclasses.replace(fb, **bad)


def test_a_kind_reads_only_its_own_sections(tmp_path, monkeypatch):
    """The seam reads the generic sections once and hands a kind its own: here a spy on the
    five-bar's reader, registered as another kind."""
    given = []

    def spy(sections, source):
        given.append(dict(sections))
        return five_bar_file.from_document(sections, source)

    monkeypatch.setattr(device_file, "_KINDS", dict(device_file._KINDS))
    device_file.register_kind(device_file.DeviceKind(
        "spy", spy, five_bar_file.to_document, sections=five_bar_file.SECTIONS,
        mechanism_keys=five_bar_file.MECHANISM_KEYS))
    text = FIVE_BAR.replace('kind = "five_bar"', 'kind = "spy"') + CALIBRATION.replace(
        '["L2", "R1"]', '["l21"]').replace("[0.04, 0.05]", "[0.04]").replace(
        "[[1.0, 0.2], [0.2, 1.0]]", "[[1.0]]").replace("R = { u", "l11 = { u").replace(
        'held = ["R", "L", "r1_home", "Rc", "kappa1", "kappa2", "e1_offset", "e2_offset"]',
        'held = ["a1x"]')
    dev = kv.load_device(_write(tmp_path / "spy.toml", text))
    assert set(given[0]) == {"name", "mechanism", "geometry", "encoders", "stroke", "frames",
                             "parameters", "limits"}
    assert given[0]["mechanism"] == {"working_mode": -1, "leg_modes": [-1, 1]}   # no kind
    assert dev.calibration.estimated == ("l21",) and dev.acceptance is not None
    path = _write(tmp_path / "odd.toml", text + "\n[servo]\nkp = 1.0\n")
    with pytest.raises(kv.DeviceFileError, match=r"servo = .*unknown key \(expected one of: name, "
                                                 r"description, mechanism, geometry, encoders, "
                                                 r"stroke, frames, parameters, limits, "
                                                 r"acceptance, uncertainty, calibration\)"):
        kv.load_mechanism(path)
