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
from ..errors import InvalidInputError, UnreachableError
from .base import MechanismBase
from .parameters import Coordinate, ParameterSet, Params, _require_number
from .protocol import AXES
from .shapes import Array, Mask, as_points, one_posture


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

    Besides the :class:`Mechanism` protocol it knows: its kind (the device file's
    ``[mechanism] kind``), which two axes of a 3-D measuring frame its plane occupies (its
    outputs' names), named frames (translations of the device frame, e.g. the joint cutter's
    home frame), its workspace, a sketch of the linkage, and the inputs a controller can
    command. Frames are fixed when the mechanism is built and never move with ``params``: the
    frame a campaign is expressed in does not follow estimated parameters.

    A mechanism is an **immutable value**: once built, assigning or deleting any attribute
    raises :class:`~kinverify.errors.FrozenMechanismError` (it caches constants derived from
    its parameters, which an assignment would leave stale); its arrays are read-only and its
    mappings read-only views. A changed mechanism is a new one: :meth:`with_parameters`.
    Copies (``copy``, ``deepcopy``, ``pickle``) are frozen too. It is the kinematics only: what
    its device file says beside them (acceptance, uncertainty, a calibration's record) is the
    :class:`kinverify.device.Device`'s.
    """

    #: The device file's ``[mechanism] kind``.
    kind: str = ""
    #: The device file it was read from, or ``<memory>``.
    source: str = "<memory>"
    #: The device file's free text.
    description: str = ""
    #: The kind as people write it ("joint cutter", "five-bar").
    kind_label: str = ""

    # -------------------------------------------------------------- the protocol
    @property
    @abc.abstractmethod
    def name(self) -> str:
        """A label shown in reports."""

    @property
    @abc.abstractmethod
    def parameters(self) -> ParameterSet:
        """The model's parameters."""

    @property
    @abc.abstractmethod
    def inputs(self) -> tuple[Coordinate, ...]:
        """The commanded inputs."""

    @property
    @abc.abstractmethod
    def outputs(self) -> tuple[Coordinate, ...]:
        """The placed point's coordinates: two of ``x, y, z``."""

    @abc.abstractmethod
    def forward(self, q: ArrayLike, params: Params = None) -> tuple[Array, Mask]:
        """Points (..., 2), mm, device frame, and ``valid`` from inputs (..., 2)."""

    @abc.abstractmethod
    def inverse(self, points: ArrayLike, params: Params = None) -> tuple[Array, Mask]:
        """Inputs (..., 2) and ``valid`` that place the point at ``points`` (device frame)."""

    @abc.abstractmethod
    def jacobian_params(self, q: ArrayLike, params: Params = None) -> Array:
        """d(point)/d(parameters), shape (..., 2, n_params)."""

    @abc.abstractmethod
    def jacobian_inputs(self, q: ArrayLike, params: Params = None) -> Array:
        """d(point)/d(inputs), shape (..., 2, 2)."""

    # -------------------------------------------------------------- what a device adds
    @property
    @abc.abstractmethod
    def frames(self) -> Mapping[str, tuple[float, float]]:
        """Named frames: each one's origin, mm in the device frame (``device`` is (0, 0))."""

    @property
    @abc.abstractmethod
    def home_inputs(self) -> Array:
        """Inputs of the reference posture drawn in sketches, shape (2,)."""

    @abc.abstractmethod
    def workspace(self) -> PlanarWorkspace:
        """The reachable region and its conditioning."""

    @abc.abstractmethod
    def sketch(self, q: ArrayLike | None = None) -> list[Polyline]:
        """The linkage at inputs ``q`` (default :attr:`home_inputs`), device frame."""

    @abc.abstractmethod
    def command(self, q: ArrayLike) -> Array:
        """The inputs a controller can command nearest to ``q`` (e.g. whole counts)."""

    @property
    def command_resolution(self) -> tuple[float | None, float | None]:
        """The step of each commanded input, in input units (one count; the five-bar's
        resolution), or None where the inputs are continuous: an uncertainty budget's
        quantisation (+/- half a step, rectangular)."""
        return (None, None)

    @abc.abstractmethod
    def describe(self) -> dict[str, Any]:
        """The geometry and its derived values, JSON-ready (the ``device`` command)."""

    @abc.abstractmethod
    def summary_rows(self) -> list[tuple[str, str, str]]:
        """Derived values worth showing beside the parameters: (quantity, value, meaning)."""

    @abc.abstractmethod
    def posture_details(self, q: ArrayLike) -> dict[str, tuple[Array, str, str]]:
        """Other coordinates of postures ``q`` (..., 2) worth showing: ``{key: (values,
        unit, label)}`` (e.g. the joint cutter's joint angles and actuator lengths)."""

    #: What a design margin keeps clear, in words (e.g. "mm of actuator stroke").
    margin_unit: str = ""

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

    @abc.abstractmethod
    def admissible(self, points: ArrayLike, margin: float) -> Mask:
        """Whether points (..., 2), mm in the device frame, are reachable with ``margin`` (in
        :attr:`margin_unit`) to spare from every limit: where a measurement plan may go."""

    @abc.abstractmethod
    def admissible_region(self, margin: float) -> Array:
        """Outline (N, 2), mm in the device frame, of the largest region of admissible points.

        Raises
        ------
        InvalidInputError
            A margin that leaves no region.
        """

    @abc.abstractmethod
    def checked_forward(self, q: ArrayLike) -> Array:
        """:meth:`forward` with the nominal parameters that raises, naming the input and the
        limit, where a posture is invalid (for the command line)."""

    @abc.abstractmethod
    def checked_inverse(self, points: ArrayLike, frame: str = "device") -> Array:
        """:meth:`inverse` of points (..., 2) given in ``frame``, with the nominal parameters,
        that raises, naming the point (in that frame) and the limit, where a target is
        unreachable (for the command line)."""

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

    @abc.abstractmethod
    def with_parameters(self, params: Params) -> PlanarMechanism:
        """A copy whose nominal parameters are ``params`` (one vector or ParameterSet), every
        other property kept, named frames pinned where they are (a calibrated device)."""

    def calibration_gauge(self) -> dict[str, str]:
        """Parameters a calibration holds to make its problem well posed, with the reason.

        A calibration estimates the measuring frame (a rigid motion) with the parameters: a
        parameter whose change is itself a rigid motion of the whole mechanism (e.g. where the
        base sits in the plane) cannot be told apart from the frame at any postures, and is
        held by this gauge. None by default.
        """
        return {}

    # -------------------------------------------------------------- shared behaviour
    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the commanded inputs."""
        return tuple(c.name for c in self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the placed point's coordinates."""
        return tuple(c.name for c in self.outputs)

    @property
    def plane_axes(self) -> tuple[int, int]:
        """Indices into (x, y, z) of the mechanism's plane: (0, 2) for x-z, (0, 1) for x-y."""
        a, b = (AXES.index(n) for n in self.output_names)
        return a, b

    @property
    def normal_axis(self) -> int:
        """Index into (x, y, z) of the axis out of the mechanism's plane."""
        return 3 - sum(self.plane_axes)

    def embed(self, points: ArrayLike) -> Array:
        """Planar points (..., 2) as 3-D points (..., 3): out-of-plane coordinate 0."""
        p = as_points(points, 2, self.output_names)
        out = np.zeros((*p.shape[:-1], 3))
        out[..., list(self.plane_axes)] = p
        return out

    def project(self, points: ArrayLike) -> Array:
        """3-D points (..., 3) onto the mechanism's plane, (..., 2) (drops the normal axis)."""
        p = as_points(points, 3, AXES)
        return p[..., list(self.plane_axes)]

    def frame_origin(self, frame: str) -> Array:
        """The origin of a named frame, shape (2,), mm in the device frame.

        Raises
        ------
        InvalidInputError
            A frame this mechanism does not know.
        """
        origins = self.frames
        if frame not in origins:
            raise InvalidInputError(f"frame must be one of {', '.join(origins)} for the "
                                    f"{self.kind_label} \"{self.name}\", got {frame!r}",
                                    name="frame")
        return np.asarray(origins[frame], dtype=np.float64)

    def to_device(self, points: ArrayLike, frame: str) -> Array:
        """Points (..., 2) given in ``frame`` into the device frame (a translation)."""
        return as_points(points, 2, self.output_names) + self.frame_origin(frame)

    def from_device(self, points: ArrayLike, frame: str) -> Array:
        """Points (..., 2) in the device frame into ``frame``."""
        return as_points(points, 2, self.output_names) - self.frame_origin(frame)

    def commands_for(self, points: ArrayLike, frame: str = "device") -> tuple[Array, Array,
                                                                                Mask]:
        """What to command to reach points (..., 2) given in ``frame``: the commandable inputs
        (:meth:`command` of the inverse), the point they actually place (device frame), and
        ``valid``."""
        q, ok = self.inverse(self.to_device(points, frame))
        with np.errstate(invalid="ignore"):
            qc = np.where(ok[..., None], self.command(np.where(ok[..., None], q, 0.0)), np.nan)
        placed, ok2 = self.forward(qc)
        return qc, placed, ok & ok2

    def unreachable(self, message: str, point: ArrayLike, limit: str,
                    excess: float) -> UnreachableError:
        """An :class:`UnreachableError` for one point or posture (for :meth:`checked_inverse`)."""
        return UnreachableError(message, point=tuple(float(v) for v in np.ravel(point)),
                                limit=limit, excess=max(float(excess), 0.0))
