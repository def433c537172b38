"""The planar capability: a mechanism with two inputs placing a point in a plane of the
measuring instrument's 3-D frame, its workspace, sketch, named frames and controller.

Both built-in mechanisms (the joint cutter and the five-bar) are planar; the analyses do not
need a mechanism to be (see :mod:`kinverify.mechanism.protocol`).
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._arrays import real_array
from ..errors import InvalidInputError
from .base import MechanismBase
from .parameters import Params, _require_number
from .shapes import Array, Mask, one_posture


# ------------------------------------------------------------------ planar devices
@dataclasses.dataclass(frozen=True)
class PlanarWorkspace:
    """Where a planar mechanism can place its point, and how well conditioned it is there.

    Attributes
    ----------
    boundary : ndarray, shape (N, 2)
        Outline of the largest piece of the reachable region, closed polygon (first point not
        repeated), mm, device frame, coordinates in the order of the mechanism's outputs.
    outlines : tuple of ndarray
        Every outline of the region (pieces and holes), the largest first.
    area : float
        Area of the reachable region, mm^2.
    bbox : tuple
        ((min_1, min_2), (max_1, max_2)) of the region, mm, device frame.
    grid : ndarray, shape (m, k, 2)
        Sample points, mm, device frame.
    condition : ndarray, shape (m, k)
        Condition number of d(point)/d(inputs) at the samples (NaN where unreachable).
    label : str
        What limits the region, in words (strokes, input ranges, working mode).
    details : mapping
        Facts of one mechanism's workspace worth reporting, JSON-ready (the joint cutter's:
        whether a singularity lies inside its strokes).
    """

    boundary: Array
    outlines: tuple[Array, ...]
    area: float
    bbox: tuple[tuple[float, float], tuple[float, float]]
    grid: Array
    condition: Array
    label: str
    details: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def contains(self, points: ArrayLike) -> Mask:
        """Whether points (..., 2), mm in the device frame, lie in the region (inside an odd
        number of its outlines: pieces count, holes do not)."""
        from matplotlib.path import Path

        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        count = sum(Path(o).contains_points(flat).astype(int) for o in self.outlines)
        return (np.asarray(count) % 2 == 1).reshape(pts.shape[:-1])

    def as_dict(self) -> dict[str, Any]:
        """Area (mm^2), bounding box and the range of the condition number, JSON-ready."""
        finite = self.condition[np.isfinite(self.condition)]
        return {"area_mm2": self.area, "bbox_device": [list(self.bbox[0]), list(self.bbox[1])],
                "condition_inputs": ([float(finite.min()), float(finite.max())]
                                     if finite.size else None),
                "limited_by": self.label} | dict(self.details)


@dataclasses.dataclass(frozen=True)
class Polyline:
    """A piece of a linkage drawing: a polyline (k, 2), mm, device frame, and its role.

    ``vertex_labels`` names the vertices worth naming (empty strings for the others).
    """

    label: str
    points: Array
    role: Literal["link", "actuator", "base"] = "link"
    vertex_labels: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True)
class ActuatorLimits:
    """Speed and acceleration limits of one actuator, in its own units per s and per s^2
    (the joint cutter's: mm/s and mm/s^2 of actuator length; the five-bar's: rad/s, rad/s^2)."""

    speed: float
    acceleration: float

    def __post_init__(self) -> None:
        for name in ("speed", "acceleration"):
            value = getattr(self, name)
            _require_number(f"actuator {name} limit", value)
            if value <= 0:
                raise InvalidInputError(f"actuator {name} limit must be > 0, got {value!r}",
                                        name=name)
            object.__setattr__(self, name, float(value))


def frame_name(name: object) -> str:
    """A frame's name: a word of letters, digits and '_' (``device`` is every mechanism's own).

    Raises
    ------
    InvalidInputError
        Anything else.
    """
    if not isinstance(name, str) or not name or not name.replace("_", "").isalnum() or \
            not name[0].isalpha():
        raise InvalidInputError(f"a frame's name must be a word of letters, digits and '_', "
                                f"got {name!r}", name="frame")
    if name == "device":
        raise InvalidInputError("'device' is every mechanism's own frame: its origin is (0, 0)",
                                name="frame")
    return name


class PlanarMechanism(MechanismBase):
    """A mechanism with two inputs placing a point in a plane (the base of both built-in ones).

    What every analysis needs comes from :class:`~kinverify.mechanism.base.MechanismBase` (the
    protocol, its embedding in the measuring frame, frames, commands, the checked calls); a
    planar mechanism adds the capability the report and the motion commands draw on: which
    two axes of a 3-D measuring frame its plane occupies (its outputs' names), its workspace
    polygon, the region a plan may use, a sketch of the linkage, the single-point path, the
    actuators' limits and the setpoint file's columns. Named frames (translations of the
    device frame, e.g. the joint cutter's home frame) are fixed when the mechanism is built and
    never move with ``params``: the frame a campaign is expressed in does not follow estimated
    parameters.

    A mechanism is an **immutable value**: once built, assigning or deleting any attribute
    raises :class:`~kinverify.errors.FrozenMechanismError` (it caches constants derived from
    its parameters, which an assignment would leave stale); its arrays are read-only and its
    mappings read-only views. A changed mechanism is a new one: :meth:`with_parameters`.
    Copies (``copy``, ``deepcopy``, ``pickle``) are frozen too. It is the kinematics only: what
    its device file says beside them (acceptance, uncertainty, a calibration's record) is the
    :class:`kinverify.device.Device`'s.

    A subclass gives the protocol's members, ``inverse``, ``with_parameters``, and
    :meth:`workspace`, :meth:`sketch`, :meth:`admissible_region`, :meth:`setpoint_columns`;
    it may override any default (``frames``, ``home_inputs``, ``command``, ``describe``,
    ``summary_rows``, ``posture_details``, ``admissible``, ``checked_forward``,
    ``checked_inverse``, ``calibration_gauge``) with what it knows better.
    """

    @abc.abstractmethod
    def inverse(self, points: ArrayLike, params: Params = None) -> tuple[Array, Mask]:
        """Inputs (..., 2) and ``valid`` that place the point at ``points`` (device frame)."""

    @abc.abstractmethod
    def with_parameters(self, params: Params) -> PlanarMechanism:
        """A copy whose nominal parameters are ``params`` (one vector or ParameterSet), every
        other property kept, named frames pinned where they are (a calibrated device)."""

    # -------------------------------------------------------------- the plane
    @property
    def plane_axes(self) -> tuple[int, int]:
        """Indices into (x, y, z) of the mechanism's plane: (0, 2) for x-z, (0, 1) for x-y."""
        a, b = self.space_axes
        return a, b

    @property
    def normal_axis(self) -> int:
        """Index into (x, y, z) of the axis out of the mechanism's plane."""
        return 3 - sum(self.plane_axes)

    @abc.abstractmethod
    def workspace(self) -> PlanarWorkspace:
        """The reachable region and its conditioning."""

    @abc.abstractmethod
    def sketch(self, q: ArrayLike | None = None) -> list[Polyline]:
        """The linkage at inputs ``q`` (default :attr:`home_inputs`), device frame."""

    @abc.abstractmethod
    def admissible_region(self, margin: float) -> Array:
        """Outline (N, 2), mm in the device frame, of the largest region of admissible points
        (:meth:`admissible` with ``margin``, in :attr:`margin_unit`).

        Raises
        ------
        InvalidInputError
            A margin that leaves no region.
        """

    # -------------------------------------------------------------- the single-point path
    def forward_one(self, q1: float, q2: float) -> tuple[float, float]:
        """The point (two floats, mm, device frame) of one posture's inputs, with the nominal
        parameters: the single-point path, raising as :meth:`checked_forward` does.

        A mechanism may answer faster than a batch of one (the joint cutter does, in about
        half a microsecond); this default goes through :meth:`checked_forward`.
        """
        u, v = self.checked_forward(one_posture("forward_one", q1=q1, q2=q2))
        return float(u), float(v)

    def inverse_one(self, u: float, v: float) -> tuple[float, float]:
        """The inputs (two floats) that place the point at (u, v), mm in the device frame, with
        the nominal parameters: the single-point path, raising as :meth:`checked_inverse`."""
        q1, q2 = self.checked_inverse(one_posture("inverse_one", u=u, v=v))
        return float(q1), float(q2)

    # -------------------------------------------------------------- its actuators
    #: Speed and acceleration limits of the two actuators, in :attr:`actuator_units`.
    limits: tuple[ActuatorLimits, ActuatorLimits] | None = None

    #: Units of the actuators' speeds and accelerations (those of :attr:`limits`).
    actuator_units: tuple[str, str] = ("", "")

    def actuator_rates(self, input_rates: ArrayLike) -> Array:
        """Actuator speeds (..., 2), in :attr:`actuator_units`, from input rates (..., 2) in
        input units per second (the identity unless a mechanism's actuators move otherwise)."""
        return real_array(input_rates, "input_rates")

    #: Columns of the setpoint file holding the commanded inputs, in the inputs' order.
    command_columns: tuple[str, str] = ("", "")

    @abc.abstractmethod
    def setpoint_columns(self, points: Array, inputs: Array, commanded: Array
                         ) -> dict[str, tuple[Array, str]]:
        """The setpoint file's columns after ``t``: ``{name: (values (n,), format)}`` from the
        path's points (n, 2, device frame), the inverse kinematics' inputs (n, 2) and the
        commanded inputs (n, 2); the format is a Python format spec (``.6f``, ``d``)."""
