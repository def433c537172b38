"""Simulated calibration campaigns with a known truth (shared by the calibration tests)."""

from __future__ import annotations

import math

import numpy as np

import kinverify as kv
from kinverify.campaign.records import MeasurementSet, Plan
from kinverify.campaign.simulate import simulate_measurements

FIVE_BAR = "examples/five_bar.toml"
ROTATION_DEG = (0.3, -0.2, 0.25)
TRANSLATION = (0.4, -0.3, 0.2)


def plan_of(mech: kv.PlanarMechanism, q: np.ndarray, frame: str = "device",
            replicates: int = 1) -> Plan:
    """A plan commanding inputs q (n, 2), each ``replicates`` times, in ``frame``."""
    mech = kv.as_mechanism(mech)
    q = np.repeat(np.asarray(q, dtype=float), replicates, axis=0)
    placed, ok = mech.forward(q)
    assert ok.all()
    n = len(q)
    point = tuple(f"P{k // replicates + 1}" for k in range(n))
    return Plan(run_order=np.arange(1, n + 1), point=point, role=("other",) * n,
                description=("",) * n,
                replicate=np.array([k % replicates + 1 for k in range(n)]),
                nominal=mech.embed(placed - mech.frame_origin(frame)), inputs=q,
                input_columns=mech.inputs, levels={}, frame=frame)


def campaign(mech: kv.PlanarMechanism, true: kv.PlanarMechanism, q: np.ndarray, *,
             noise: float, seed: int, frame: str = "device", replicates: int = 1,
             rotation_deg=ROTATION_DEG, translation=TRANSLATION,
             with_inputs: bool = True) -> MeasurementSet:
    """The campaign a plan of inputs q gives on the true device, through a misaligned frame."""
    mech, true = kv.as_mechanism(mech), kv.as_mechanism(true)
    plan = plan_of(mech, q, frame, replicates)
    measured = simulate_measurements(plan, true, np.random.default_rng(seed),
                                     rotation_deg=rotation_deg, translation=translation,
                                     noise=noise)
    return MeasurementSet.from_arrays(
        plan.point, plan.role, plan.nominal, measured, plan.replicate, frame=frame,
        inputs=plan.inputs if with_inputs else None,
        input_names=mech.input_names if with_inputs else ())


def random_inputs(mech: kv.PlanarMechanism, n: int, seed: int) -> np.ndarray:
    """n valid postures drawn uniformly over the stroke box (joint cutter: counts; five-bar:
    radians in its stroke)."""
    rng = np.random.default_rng(seed)
    if mech.kind == "joint_cutter":
        lo, hi = -11_500, 11_500
        draw = lambda k: np.rint(rng.uniform(lo, hi, (k, 2)))  # noqa: E731
    else:
        lo, hi = math.radians(-5.0), math.radians(185.0)
        draw = lambda k: rng.uniform(lo, hi, (k, 2))  # noqa: E731
    out = np.empty((0, 2))
    while len(out) < n:
        q = draw(4 * n)
        ok = mech.admissible(mech.forward(q)[0], 3.0) & mech.forward(q)[1]
        out = np.vstack([out, q[ok]])
    return out[:n]


def five_bar_in_gauge(values: np.ndarray) -> np.ndarray:
    """A five-bar's parameters as its calibration's gauge sees them: the device frame moved so
    that A1 is at the origin and A2 on the +x axis (lengths unchanged, a2x the base length,
    the offsets turned by the same angle)."""
    a1x, a1y, a2x, a2y, l11, l12, l21, l22, o1, o2 = values
    phi = math.atan2(a2y - a1y, a2x - a1x)
    return np.array([0.0, 0.0, math.hypot(a2x - a1x, a2y - a1y), 0.0, l11, l12, l21, l22,
                     o1 - phi, o2 - phi])
