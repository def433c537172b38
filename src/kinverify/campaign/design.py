"""The measurement plan: a randomized 2^2 factorial campaign with centre points, for any planar
mechanism.

Factors are the two coordinates of the mechanism's plane (x and z for the joint cutter, as in
the paper; x and y for the five-bar), in the plan's frame (the home frame when the mechanism
has one). The levels are chosen inside the workspace at a margin
(:attr:`~kinverify.mechanism.PlanarMechanism.margin_unit`: mm of actuator stroke for the joint
cutter, degrees from the strokes and singular alignments for the five-bar): the largest
rectangle, centred on the centroid of the admissible region and with its bounding box's
aspect ratio, whose sampled edges and centre stay admissible. Or they are given. Each design
point is commanded in what the controller can command (whole counts; the five-bar's
resolution); its nominal position is the forward kinematics of those inputs, so the plan
states exactly what is commanded. Runs are in a random order drawn from ``rng``.

The plan CSV (:func:`kinverify.campaign.files.write_plan`) has the measurement schema's
columns with the commanded inputs and empty measured cells: fill them in and
``kinverify analyze`` reads the file as it is.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from ..mechanism import PlanarMechanism
from .records import Plan

__all__ = ["design_campaign"]

Array = NDArray[np.float64]
_CORNERS = ((-1, -1), (1, -1), (1, 1), (-1, 1))


def _centroid(poly: Array) -> Array:
    """Centroid of a simple polygon (N, 2) by the shoelace formula."""
    x, z = poly[:, 0], poly[:, 1]
    cross = x * np.roll(z, -1) - np.roll(x, -1) * z
    area = 0.5 * cross.sum()
    return np.array([np.sum((x + np.roll(x, -1)) * cross),
                     np.sum((z + np.roll(z, -1)) * cross)]) / (6.0 * area)


def _rectangle_fits(mech: PlanarMechanism, centre: Array, half: Array, margin: float,
                    origin: Array) -> bool:
    """Whether the rectangle's sampled edges and its centre are admissible, in the frame whose
    origin (device frame) is ``origin``."""
    s = np.linspace(-1.0, 1.0, 41)
    edges = np.concatenate([np.column_stack([s, np.full_like(s, v)]) for v in (-1.0, 1.0)]
                           + [np.column_stack([np.full_like(s, v), s]) for v in (-1.0, 1.0)]
                           + [np.zeros((1, 2))])
    return bool(mech.admissible(centre + edges * half + origin, margin).all())


def _auto_levels(mech: PlanarMechanism, margin: float, origin: Array
                 ) -> dict[str, tuple[float, float]]:
    poly = mech.admissible_region(margin) - origin
    centre = _centroid(poly)
    aspect = np.ptp(poly, axis=0) / 2
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if _rectangle_fits(mech, centre, mid * aspect, margin, origin):
            lo = mid
        else:
            hi = mid
    half = lo * aspect
    if not half.min() > 0:
        raise InvalidInputError(f"no rectangle of levels fits inside the workspace at a margin "
                                f"of {margin:g} {mech.margin_unit}", name="margin")
    return {axis: (round(float(centre[k] - half[k]), 2), round(float(centre[k] + half[k]), 2))
            for k, axis in enumerate(mech.output_names)}


#: The most runs at one design point (ISO 9283 asks 30 cycles; 10,000 is a week's measuring).
MAX_RUNS_PER_POINT = 10_000


def design_campaign(mech: PlanarMechanism, *, replicates: int = 5, center: int | None = None,
                    rng: np.random.Generator | None = None, margin: float = 5.0,
                    levels: Mapping[str, tuple[float, float]] | None = None,
                    frame: str | None = None) -> Plan:
    """Design a randomized 2^2 campaign with centre points over a mechanism's workspace.

    Parameters
    ----------
    mech : PlanarMechanism
    replicates : int
        Runs per corner (the paper: 5).
    center : int, optional
        Runs at the centre point (default: ``replicates``).
    rng : numpy.random.Generator, optional
        Draws the run order; a fresh unseeded one when not given (pass
        ``numpy.random.default_rng(seed)`` for a plan that can be drawn again).
    margin : float
        Kept free at every limit when levels are chosen, in ``mech.margin_unit``.
    levels : mapping, optional
        ``{axis: (low, high)}`` for both axes of the mechanism's plane, mm in ``frame``;
        chosen automatically when not given.
    frame : str, optional
        The plan's frame: ``home`` when the mechanism has one, else ``device``, by default.

    Raises
    ------
    InvalidInputError
        Fewer than 2 replicates, levels not low < high or for other axes, a margin that leaves
        no room.
    UnreachableError
        A given level puts a design point out of the device's reach or strokes.
    """
    if not 2 <= replicates <= MAX_RUNS_PER_POINT:
        raise InvalidInputError(f"a factorial campaign needs 2 to {MAX_RUNS_PER_POINT:,} "
                                f"replicates per point, got {replicates}", name="replicates")
    n_center = replicates if center is None else center
    if not 0 <= n_center <= MAX_RUNS_PER_POINT:
        raise InvalidInputError(f"centre runs must be 0 to {MAX_RUNS_PER_POINT:,}, got "
                                f"{n_center}", name="center")
    frame = frame or ("home" if "home" in mech.frames else "device")
    origin = mech.frame_origin(frame)
    axes = mech.output_names
    if levels is None:
        levels = _auto_levels(mech, margin, origin)
    elif set(levels) != set(axes):
        raise InvalidInputError(f"give the levels of both {axes[0]} and {axes[1]} (the "
                                f"{mech.kind_label}'s plane), or neither; got "
                                f"{', '.join(levels) or 'none'}", name=f"{axes[0]}_levels")
    ordered = {axis: (float(levels[axis][0]), float(levels[axis][1])) for axis in axes}
    for axis, (lo, hi) in ordered.items():
        if not lo < hi:
            raise InvalidInputError(f"{axis} levels must be low < high, got {lo:g}, {hi:g}",
                                    name=f"{axis}_levels")
    (a_lo, a_hi), (b_lo, b_hi) = ordered.values()
    ca, cb = 0.5 * (a_lo + a_hi), 0.5 * (b_lo + b_hi)
    design = [(str(k + 1), "corner", a, b) for k, (a, b) in enumerate(_CORNERS)]
    if n_center:
        design.append(("5", "center", 0, 0))
    targets = np.array([[(a_lo, a_hi)[(a + 1) // 2] if a else ca,
                         (b_lo, b_hi)[(b + 1) // 2] if b else cb] for _, _, a, b in design])
    q = mech.checked_inverse(targets, frame)  # raises for an unreachable level
    commanded = mech.command(q)
    placed = mech.checked_forward(commanded)
    nominal = mech.embed(placed - origin)
    rows = []
    for k, (pid, role, a, b) in enumerate(design):
        label = ("centre" if role == "center" else
                 f"{axes[0]} {'low' if a < 0 else 'high'}, {axes[1]} {'low' if b < 0 else 'high'}")
        for rep in range(1, (n_center if role == "center" else replicates) + 1):
            rows.append((pid, role, label, rep, k))
    order = (rng if rng is not None else np.random.default_rng()).permutation(len(rows))
    rows = [rows[i] for i in order]
    index = [r[4] for r in rows]
    return Plan(run_order=np.arange(1, len(rows) + 1), point=tuple(r[0] for r in rows),
                role=tuple(r[1] for r in rows), description=tuple(r[2] for r in rows),
                replicate=np.array([r[3] for r in rows]), nominal=nominal[index],
                inputs=commanded[index], input_columns=mech.inputs, levels=ordered, frame=frame)
