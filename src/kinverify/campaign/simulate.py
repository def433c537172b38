"""A campaign measured on a simulated device: what a plan would give on a mechanism whose
parameters, measuring frame and instrument noise are known (for examples, tests and
rehearsing a calibration before measuring)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ..errors import InvalidInputError
from ..mechanism import Mechanism, as_mechanism
from .records import Plan

__all__ = ["simulate_measurements"]


def simulate_measurements(plan: Plan, true: Mechanism, rng: np.random.Generator, *,
                          rotation_deg: Sequence[float] = (0.0, 0.0, 0.0),
                          translation: Sequence[float] = (0.0, 0.0, 0.0),
                          noise: float = 0.0) -> NDArray[np.float64]:
    """The points an instrument would measure for each run of ``plan``.

    measured = Rot (E forward_true(q) - E o) + t + N(0, noise^2 I), with ``forward_true`` the
    true device's forward kinematics at the plan's commanded inputs, E the embedding of its
    plane in 3-D, o the origin of the plan's frame, Rot the fixed-axis x-y-z rotation
    ``rotation_deg`` (degrees) and t ``translation`` (mm): the instrument's frame misaligned
    from the plan's.

    Parameters
    ----------
    plan : Plan
        Commanded inputs and the frame of the nominal points.
    true : Mechanism
        The device as it really is (e.g. ``nominal.with_parameters(...)``).
    rng : numpy.random.Generator
        Draws the noise, (n, 3) normal deviates in one call.
    rotation_deg, translation, noise
        The instrument frame's misalignment and the instrument's standard uncertainty per
        coordinate, mm.

    Returns
    -------
    ndarray, shape (n, 3)
        mm, in the plan's frame as the misaligned instrument sees it.

    Raises
    ------
    InvalidInputError
        A negative noise, or a posture the true device cannot take.
    """
    true = as_mechanism(true)
    if not noise >= 0:
        raise InvalidInputError(f"noise must be a standard deviation >= 0 mm, got {noise!r}",
                                name="noise")
    reached, ok = true.forward(plan.inputs)
    if not ok.all():
        k = int(np.argmin(ok))
        raise InvalidInputError(f"run {plan.run_order[k]} (point {plan.point[k]}): the true "
                                "device cannot take these inputs", name="inputs")
    rot = Rotation.from_euler("xyz", list(rotation_deg), degrees=True)
    origin = true.embed(true.frame_origin(plan.frame))
    return np.asarray(rot.apply(true.embed(reached) - origin) + np.asarray(translation)
                      + rng.normal(0.0, noise, (len(plan.point), 3)))
