"""Serial robots (issue 24, begun): a chain of joints as a URDF gives it, the robot as a
mechanism through the seam, checked by the contract kit, against a textbook arm and an
independent composition of the URDF's transforms, and calibrated on the real motion-capture
sessions of a TIAGo arm to FIGAROH's published figures."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import kinverify as kv
from kinverify.campaign.records import MeasurementSet
from kinverify.errors import InvalidInputError
from kinverify.serial import SerialRobot, chain_from_table
from kinverify.testing import CHECK_NAMES, mechanism_checks

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real" / "tiago"
CHAIN = REAL / "tiago48_schunk_chain_to_arm7.json"
TRAINING = REAL / "qualisys_2021-11-30_static_postures.csv"
VALIDATION = REAL / "qualisys_2021-11-26_static_postures.csv"
needs_tiago = pytest.mark.skipif(not CHAIN.exists(), reason=f"the TIAGo sessions (FIGAROH's, "
                                                           f"Apache-2.0) are not at {REAL}")


def _two_link(l1: float = 0.3, l2: float = 0.2) -> dict:
    """A planar 2R arm in the x-y plane, as a URDF writes it (metres)."""
    limit = {"lower": -3.0, "upper": 3.0}
    return {"root_link": "base", "tip_link": "link2", "joints": [
        {"name": "j1", "type": "revolute", "parent": "base", "child": "link1",
         "origin_xyz": [0, 0, 0], "origin_rpy": [0, 0, 0], "axis": [0, 0, 1], "limit": limit},
        {"name": "j2", "type": "revolute", "parent": "link1", "child": "link2",
         "origin_xyz": [l1, 0, 0], "origin_rpy": [0, 0, 0], "axis": [0, 0, 1],
         "limit": limit}]}


def test_a_two_link_arm_places_its_tip_as_the_textbook_says():
    robot = SerialRobot(chain_from_table(_two_link()), ("tip", (200.0, 0.0, 0.0)))
    q = np.random.default_rng(1).uniform(-3, 3, (100, 2))
    p, ok = robot.forward(q)
    assert ok.all()
    np.testing.assert_allclose(p[:, 0], 300 * np.cos(q[:, 0]) + 200 * np.cos(q.sum(axis=1)),
                               atol=1e-9)
    np.testing.assert_allclose(p[:, 1], 300 * np.sin(q[:, 0]) + 200 * np.sin(q.sum(axis=1)),
                               atol=1e-9)
    np.testing.assert_array_equal(p[:, 2], 0.0)
    assert robot.parameters.names[:6] == ("base.x", "base.y", "base.z", "base.rz", "base.ry",
                                          "base.rx")
    assert "j2.offset" in robot.parameters and "marker.tip.x" in robot.parameters
    # beyond a limit (and its 1 % slack) or not finite: masked, never raised
    p, ok = robot.forward([[3.2, 0.0], [np.nan, 0.0], [3.05, 0.0]])
    assert ok.tolist() == [False, False, True] and np.isnan(p[:2]).all()


@pytest.mark.parametrize("check", CHECK_NAMES)
def test_the_two_link_arm_keeps_the_contract(check):
    robot = SerialRobot(chain_from_table(_two_link()), ("tip", (200.0, 10.0, 5.0)))
    dict(mechanism_checks(robot))[check]()


@pytest.mark.parametrize(("change", "message"), [
    (lambda t: t["joints"].append(dict(t["joints"][1], name="j3")), "child of two joints"),
    (lambda t: t.update(tip_link="nowhere"), "not below link base"),
    (lambda t: t["joints"][0].pop("limit"), "needs limits"),
    (lambda t: t["joints"][0].update(type="planar"), "type must be one of"),
    (lambda t: t["joints"][0].update(axis=[0, 0, 0]), "its axis is zero"),
    (lambda t: t["joints"][0].update(parent="link2"), "loop"),
])
def test_a_chain_that_is_not_one_is_refused_in_one_line(change, message):
    table = _two_link()
    change(table)
    with pytest.raises(InvalidInputError, match=message):
        chain_from_table(table)


# ------------------------------------------------------------------ the real TIAGo
def _tiago() -> SerialRobot:
    return SerialRobot(chain_from_table(json.loads(CHAIN.read_text())), ("BL", (0.0, 0.0, 0.0)),
                       name="TIAGo")


@needs_tiago
@pytest.mark.parametrize("check", CHECK_NAMES)
def test_the_tiago_chain_keeps_the_contract(check):
    dict(mechanism_checks(_tiago()))[check]()


@needs_tiago
def test_the_tiago_chain_is_the_urdfs_transforms_composed():
    """An independent composition: each joint's origin (scipy's fixed-axis rpy) then its motion,
    posture by posture, in metres as the URDF states them."""
    table = json.loads(CHAIN.read_text())
    robot = _tiago()
    rng = np.random.default_rng(7)
    b = robot.input_bounds
    q = rng.uniform(b[:, 0] * 0.99, b[:, 1] * 0.99, (20, len(b)))
    p, ok = robot.forward(q)
    assert ok.all()
    for k in range(len(q)):
        t = np.eye(4)
        i = 0
        for j in table["joints"]:
            step = np.eye(4)
            step[:3, :3] = Rotation.from_euler("xyz", j["origin_rpy"]).as_matrix()
            step[:3, 3] = j["origin_xyz"]
            t = t @ step
            if j["type"] != "fixed":
                motion = np.eye(4)
                axis = np.asarray(j["axis"], dtype=float)
                if j["type"] == "prismatic":
                    motion[:3, 3] = axis * q[k, i] / 1000.0
                else:
                    motion[:3, :3] = Rotation.from_rotvec(axis * q[k, i]).as_matrix()
                t = t @ motion
                i += 1
        np.testing.assert_allclose(p[k], 1000.0 * t[:3, 3], atol=1e-9)


def _session(robot: SerialRobot, path: Path) -> tuple[MeasurementSet, np.ndarray, np.ndarray]:
    """A FIGAROH static-posture file as a campaign: BL (x1, y1, z1, m -> mm), the joints (rad;
    the torso's m -> mm)."""
    with path.open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    q = np.array([[float(r[n]) * (1000.0 if n == "torso_lift_joint" else 1.0)
                   for n in robot.input_names] for r in rows])
    measured = np.array([[1000.0 * float(r[c]) for c in ("x1", "y1", "z1")] for r in rows])
    nominal, ok = robot.forward(q)
    assert ok.all()
    n = len(rows)
    m = MeasurementSet.from_arrays(tuple(f"P{k + 1}" for k in range(n)), ("other",) * n,
                                   nominal, measured, np.ones(n, dtype=int), frame="device",
                                   inputs=q, input_names=robot.input_names)
    return m, q, measured


def _rms(cal, q: np.ndarray, measured: np.ndarray) -> float:
    """The rms of BL's 3-D error, mm, of the calibrated robot in its estimated frame."""
    f = cal.frame
    rot = Rotation.from_euler("xyz", f["rotation_deg"], degrees=True)
    p, ok = cal.calibrated.forward(q)
    assert ok.all()
    d = np.linalg.norm(rot.apply(p) + np.asarray(f["translation"]) - measured, axis=1)
    return float(np.sqrt(np.mean(d ** 2)))


@needs_tiago
def test_figarohs_published_calibration_of_the_tiago_is_reproduced():
    """FIGAROH's held-out protocol (fit on the 2021-11-30 session, predict the 2021-11-26 one
    with the training estimate), least squares as it fits: registration only (the frame and BL
    on arm_7_link) 3.37 / 4.87 mm, then the offsets of arm_2 .. arm_6 too 2.88 / 4.23 mm and
    arm_5's offset -49.8 +/- 10.1 mrad (its README's table). The offsets' fit starts where the
    registration left BL: at BL's nominal (arm_7's origin, the wrist's centre) the wrist's
    offsets move nothing, and the identifiability would rightly hold them."""
    robot = _tiago()
    train, qt, mt = _session(robot, TRAINING)
    _, qv, mv = _session(robot, VALIDATION)
    names = robot.parameters.names

    def fit(start: SerialRobot, free: tuple[str, ...]):
        return kv.calibrate(train, start, free=free, loss="linear", instrument_sigma=0.3,
                            fix=tuple(p for p in names if p not in free))

    markers = tuple(p for p in names if p.startswith("marker."))
    registration = fit(robot, markers)
    assert _rms(registration, qt, mt) == pytest.approx(3.37, abs=0.05)
    assert _rms(registration, qv, mv) == pytest.approx(4.87, abs=0.05)
    offsets = markers + tuple(f"arm_{k}_joint.offset" for k in range(2, 7))
    joint = fit(robot.with_parameters(registration.calibrated.parameters), offsets)
    assert set(joint.estimated) == set(offsets)
    assert _rms(joint, qt, mt) == pytest.approx(2.88, abs=0.05)
    assert _rms(joint, qv, mv) == pytest.approx(4.23, abs=0.05)
    arm5 = joint.parameters["arm_5_joint.offset"]
    assert 1000 * arm5.estimate == pytest.approx(-49.8, abs=0.5)
    assert 1000 * arm5.std_error == pytest.approx(10.1, abs=0.5)
    assert math.isfinite(joint.parameters["arm_2_joint.offset"].estimate)
    # the figures README states
    stated = (f"{_rms(registration, qt, mt):.3f} / {_rms(registration, qv, mv):.3f} mm",
              f"{_rms(joint, qt, mt):.3f} / {_rms(joint, qv, mv):.3f} mm",
              f"{1000 * arm5.estimate:.2f} +/- {1000 * arm5.std_error:.2f} mrad")
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    flat = " ".join(readme.split())
    for figure in stated:
        assert figure in flat, figure
