"""The mechanism seam: one model interface under every analysis.

    predicted point = forward(commanded inputs, parameters)

A :class:`Mechanism` names its parameters (a :class:`ParameterSet`), its commanded inputs and
the coordinates of the point it places, and gives ``forward``, ``inverse`` and the analytic
Jacobians with respect to the inputs and to the parameters. The verification report is
written against it (and the kinematic calibration and uncertainty propagation to come will
be, against this protocol only), so it serves every mechanism that implements it: the joint cutter
(:class:`kinverify.joint_cutter.JointCutter`) and the planar five-bar
(:class:`kinverify.five_bar.FiveBar`).

Conventions of every method (shapes are numpy's; ``...`` is any leading batch shape):

- ``q``: commanded inputs, shape ``(..., n_in)``, in the inputs' units (counts, radians);
- ``points``: shape ``(..., n_out)``, mm, in the mechanism's **device frame**;
- ``params``: ``None`` (the nominal values), a :class:`ParameterSet`, or an array of shape
  ``(..., n_params)`` in the parameter set's order, whose leading shape broadcasts against
  that of ``q`` (Monte Carlo passes one parameter vector per sample);
- an input that the mechanism cannot take (out of reach, out of stroke, not assemblable,
  non-finite) is **masked, never raised**: its outputs are NaN and ``valid`` is False there.

:class:`PlanarMechanism` adds what the command line and the report need of a planar device:
its plane's embedding in 3-D, named frames, the workspace, a sketch of the linkage, and the
inputs a controller can command. Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import abc
import copy
import dataclasses
import math
import numbers
from collections.abc import Iterable, Iterator, Mapping, Sequence
from types import MappingProxyType
from typing import Any, Literal, Protocol, Self, TypeAlias, overload, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._arrays import real_array
from .errors import FrozenMechanismError, InvalidInputError, UnreachableError
from .measuring_frame import FRAME_TABLE, MeasuringFrame

__all__ = [
    "AXES",
    "ActuatorLimits",
    "Coordinate",
    "Mechanism",
    "Parameter",
    "ParameterSet",
    "Params",
    "PlanarMechanism",
    "PlanarWorkspace",
    "Polyline",
    "as_inputs",
    "as_points",
    "one_number",
    "one_posture",
]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]
ToleranceKind = Literal["band", "standard"]

#: The axes of a measuring instrument's 3-D frame; a planar mechanism's outputs are two of them.
AXES = ("x", "y", "z")

# Units shown to people: radians become degrees at the user's edge, everything else as it is.
_DISPLAY = {"rad": ("deg", 180.0 / math.pi), "rad/s": ("deg/s", 180.0 / math.pi),
            "rad/s^2": ("deg/s^2", 180.0 / math.pi)}


def display_unit(unit: str) -> tuple[str, float]:
    """The unit a value is shown in at the user's edge, and the factor to it (deg for rad)."""
    return _DISPLAY.get(unit, (unit, 1.0))


@dataclasses.dataclass(frozen=True)
class Coordinate:
    """A named coordinate: a commanded input or a coordinate of the placed point.

    Attributes
    ----------
    name : str
        Stable name used in files, JSON and reports (``e1``, ``q1``, ``x``).
    unit : str
        Unit inside the library (``count``, ``rad``, ``mm``).
    description : str
    """

    name: str
    unit: str
    description: str = ""

    @property
    def display_unit(self) -> str:
        """The unit at the user's edge: degrees for radians, else :attr:`unit`."""
        return display_unit(self.unit)[0]

    def to_display(self, value: ArrayLike) -> Any:
        """A value (or array) in :attr:`display_unit`."""
        return np.asarray(value, dtype=np.float64) * display_unit(self.unit)[1]

    def from_display(self, value: ArrayLike) -> Any:
        """A value given in :attr:`display_unit`, in :attr:`unit`."""
        return np.asarray(value, dtype=np.float64) / display_unit(self.unit)[1]


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One named parameter of a mechanism's model.

    Attributes
    ----------
    name : str
        Stable name used in files, JSON and reports (``R``, ``kappa1``, ``l21``).
    unit : str
        Unit inside the library (``mm``, ``mm/count``, ``count``, ``rad``).
    nominal : float
        The value the model uses unless told otherwise, in ``unit``.
    tolerance : float or None
        How well the value is known, in ``unit``: the half-width of a +/- band
        (``tolerance_kind="band"``, a drawing's tolerance) or a standard uncertainty
        (``tolerance_kind="standard"``); None when not stated.
    tolerance_kind : {"band", "standard"}
    fixed : bool
        Held at its nominal value by a calibration (True) or free to be adjusted (False).
    description : str
    """

    name: str
    unit: str
    nominal: float
    tolerance: float | None = None
    tolerance_kind: ToleranceKind = "band"
    fixed: bool = False
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum():
            raise InvalidInputError(f"a parameter name must be a word of letters, digits and "
                                    f"'_', got {self.name!r}", name="name")
        _require_number(f"parameter {self.name}", self.nominal)
        object.__setattr__(self, "nominal", float(self.nominal))
        if self.tolerance is not None:
            _require_number(f"tolerance of {self.name}", self.tolerance)
            if self.tolerance < 0:
                raise InvalidInputError(f"tolerance of {self.name} must be >= 0, got "
                                        f"{self.tolerance!r}", name=self.name)
            object.__setattr__(self, "tolerance", float(self.tolerance))
        if self.tolerance_kind not in ("band", "standard"):
            raise InvalidInputError(f"tolerance kind of {self.name} must be 'band' or "
                                    f"'standard', got {self.tolerance_kind!r}", name=self.name)

    @property
    def standard_uncertainty(self) -> float | None:
        """The standard uncertainty the tolerance implies, in ``unit``: a band's half-width
        over sqrt(3) (a rectangular distribution over the band, GUM 4.3.7), a stated standard
        uncertainty as it is; None when no tolerance is stated."""
        if self.tolerance is None:
            return None
        return self.tolerance / math.sqrt(3.0) if self.tolerance_kind == "band" else self.tolerance

    @property
    def uncertain(self) -> bool:
        """Whether a standard uncertainty above 0 is stated (a tolerance of 0 states none)."""
        u = self.standard_uncertainty
        return u is not None and u > 0.0

    def display(self) -> tuple[float, float | None, str]:
        """Nominal value, tolerance and unit at the user's edge (degrees for radians)."""
        unit, factor = display_unit(self.unit)
        return (self.nominal * factor, None if self.tolerance is None else
                self.tolerance * factor, unit)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: nominal, unit, tolerance, tolerance_kind, fixed, description, and the
        nominal value and tolerance in the unit shown to people (``display_*``)."""
        nominal, tolerance, unit = self.display()
        return {"nominal": self.nominal, "unit": self.unit, "tolerance": self.tolerance,
                "tolerance_kind": self.tolerance_kind, "fixed": self.fixed,
                "description": self.description, "display_nominal": nominal,
                "display_tolerance": tolerance, "display_unit": unit}


def _require_number(what: str, value: object) -> None:
    """Refuse anything but a finite real number (numpy's included; booleans are not numbers)."""
    if (isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real)
            or not math.isfinite(value)):
        raise InvalidInputError(f"{what} must be a finite number, got {value!r}", name=what)


@dataclasses.dataclass(frozen=True)
class ParameterSet(Sequence[Parameter]):
    """Ordered, named parameters: the vector a calibration adjusts and Monte Carlo perturbs.

    Index by position or by name (``ps["R"]``); :meth:`to_vector` gives the nominal values in
    order, :meth:`with_vector` a copy with new ones. Names are unique.
    """

    parameters: tuple[Parameter, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "parameters", tuple(self.parameters))
        seen: set[str] = set()
        for p in self.parameters:
            if not isinstance(p, Parameter):
                raise InvalidInputError(f"a ParameterSet holds Parameter values, got {p!r}",
                                        name="parameters")
            if p.name in seen:
                raise InvalidInputError(f"parameter {p.name!r} appears twice", name=p.name)
            seen.add(p.name)

    # ------------------------------------------------------------------ sequence and names
    def __len__(self) -> int:
        return len(self.parameters)

    def __iter__(self) -> Iterator[Parameter]:
        return iter(self.parameters)

    @overload
    def __getitem__(self, key: int | str) -> Parameter: ...

    @overload
    def __getitem__(self, key: slice) -> Sequence[Parameter]: ...

    def __getitem__(self, key: int | str | slice) -> Parameter | Sequence[Parameter]:
        if isinstance(key, str):
            return self.parameters[self.index(key)]
        return self.parameters[key]

    def __contains__(self, key: object) -> bool:
        return any(p.name == key or p is key for p in self.parameters)

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, in order."""
        return tuple(p.name for p in self.parameters)

    @property
    def units(self) -> tuple[str, ...]:
        """Parameter units, in order."""
        return tuple(p.unit for p in self.parameters)

    def index(self, key: object, start: int = 0, stop: int | None = None) -> int:
        """Position of a parameter, given by its name or as the Parameter itself.

        Raises
        ------
        InvalidInputError
            An unknown name or parameter; the message lists the known names.
        """
        for i, p in enumerate(self.parameters[start:stop], start):
            if p.name == key or p == key:
                return i
        shown = key.name if isinstance(key, Parameter) else key
        raise InvalidInputError(f"unknown parameter {shown!r} (known: {', '.join(self.names)})",
                                name=str(shown))

    # ------------------------------------------------------------------ values
    def to_vector(self) -> Array:
        """Nominal values, shape (n,), in order and in the parameters' units."""
        return np.array([p.nominal for p in self.parameters], dtype=np.float64)

    def with_vector(self, values: ArrayLike) -> ParameterSet:
        """A copy whose nominal values are ``values``, shape (n,), in order.

        Raises
        ------
        InvalidInputError
            A wrong length or a non-finite value.
        """
        v = np.asarray(values, dtype=np.float64)
        if v.shape != (len(self),):
            raise InvalidInputError(f"expected {len(self)} parameter values "
                                    f"({', '.join(self.names)}), got shape {v.shape}",
                                    name="values")
        return ParameterSet(tuple(dataclasses.replace(p, nominal=float(x))
                                  for p, x in zip(self.parameters, v, strict=True)))

    def with_values(self, **values: float) -> ParameterSet:
        """A copy with some nominal values changed by name, e.g. ``ps.with_values(R=150.1)``."""
        for name in values:
            self.index(name)
        return ParameterSet(tuple(dataclasses.replace(p, nominal=float(values[p.name]))
                                  if p.name in values else p for p in self.parameters))

    def standard_uncertainties(self) -> Array:
        """Standard uncertainty of each parameter, shape (n,), NaN where none is stated."""
        return np.array([np.nan if p.standard_uncertainty is None else p.standard_uncertainty
                         for p in self.parameters], dtype=np.float64)

    # ------------------------------------------------------------------ fixed and free
    @property
    def free(self) -> Mask:
        """True for each parameter a calibration may adjust, shape (n,)."""
        return np.array([not p.fixed for p in self.parameters], dtype=bool)

    def fix(self, *names: str) -> ParameterSet:
        """A copy with the named parameters held at their nominal values."""
        return self._flag(names, fixed=True)

    def release(self, *names: str) -> ParameterSet:
        """A copy with the named parameters free to be adjusted."""
        return self._flag(names, fixed=False)

    def _flag(self, names: Iterable[str], *, fixed: bool) -> ParameterSet:
        chosen = set(names)
        for name in chosen:
            self.index(name)
        return ParameterSet(tuple(dataclasses.replace(p, fixed=fixed) if p.name in chosen else p
                                  for p in self.parameters))

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """JSON-ready: ``{name: {nominal, unit, tolerance, tolerance_kind, fixed, ...}}``."""
        return {p.name: p.as_dict() for p in self.parameters}

    def __repr__(self) -> str:
        rows = []
        for p in self.parameters:
            tol = "" if p.tolerance is None else (
                f"+/- {p.tolerance:g}" if p.tolerance_kind == "band" else f"u = {p.tolerance:g}")
            rows.append(f"  {p.name:<10} {p.nominal:>14.8g} {p.unit:<9} {tol:<16}"
                        f"{'fixed' if p.fixed else 'free'}")
        return "ParameterSet(\n" + "\n".join(rows) + "\n)"


# ------------------------------------------------------------------ the protocol
#: What ``params`` may be: None (nominal), a ParameterSet, or an array (..., n_params).
Params: TypeAlias = "ArrayLike | ParameterSet | None"


@runtime_checkable
class Mechanism(Protocol):
    """A mechanism's forward model with named parameters (see the module's conventions)."""

    @property
    def name(self) -> str:
        """A label shown in reports."""
        ...

    @property
    def parameters(self) -> ParameterSet:
        """The model's parameters, nominal values and tolerances."""
        ...

    @property
    def inputs(self) -> tuple[Coordinate, ...]:
        """The commanded inputs, in order (``e1, e2`` counts for the joint cutter)."""
        ...

    @property
    def outputs(self) -> tuple[Coordinate, ...]:
        """The coordinates of the placed point, in order (``x, z`` for the joint cutter)."""
        ...

    def forward(self, q: ArrayLike, params: Params = None) -> tuple[Array, Mask]:
        """Points (..., n_out), mm, device frame, and ``valid`` (...) from inputs (..., n_in)."""
        ...

    def inverse(self, points: ArrayLike, params: Params = None) -> tuple[Array, Mask]:
        """Inputs (..., n_in) and ``valid`` (...) that place the point at ``points``."""
        ...

    def jacobian_params(self, q: ArrayLike, params: Params = None) -> Array:
        """d(point)/d(parameters), shape (..., n_out, n_params), analytic."""
        ...

    def jacobian_inputs(self, q: ArrayLike, params: Params = None) -> Array:
        """d(point)/d(inputs), shape (..., n_out, n_in), analytic."""
        ...


def one_number(name: str, value: object, where: str) -> float:
    """``value`` as a float; InvalidInputError for anything that is not one real number (a
    bool, a text, a list, a complex number) or is an integer beyond the float range.
    ``where`` says, in the message, which single-point path asked."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInputError(f"{name} must be one number ({where}), got {value!r}",
                                name=name)
    try:
        return float(value)
    except OverflowError:
        raise InvalidInputError(f"{name} is beyond the range of a float", name=name) from None


def one_posture(method: str, **values: object) -> Array:
    """Two real numbers as a float array (2,) (:func:`one_number` each)."""
    where = f"{method} is the single-point path; forward and inverse take arrays"
    return np.array([one_number(name, v, where) for name, v in values.items()])


def as_inputs(q: ArrayLike, n: int, names: Sequence[str] = ()) -> Array:
    """Commanded inputs as a float array (..., n), checked for shape only.

    Raises
    ------
    InvalidInputError
        Not numeric, or a last axis of another length.
    """
    return _last_axis(q, n, "inputs", names)


def as_points(points: ArrayLike, n: int, names: Sequence[str] = ()) -> Array:
    """Points as a float array (..., n), checked for shape only.

    Raises
    ------
    InvalidInputError
        Not numeric, or a last axis of another length.
    """
    return _last_axis(points, n, "points", names)


def _last_axis(value: ArrayLike, n: int, what: str, names: Sequence[str]) -> Array:
    a = real_array(value, what)   # texts, bools, masks, objects, None refused by name
    if a.ndim == 0 or a.shape[-1] != n:
        listed = f" ({', '.join(names)})" if names else ""
        raise InvalidInputError(f"{what} must have shape (..., {n}){listed}, got {a.shape}",
                                name=what)
    return a


def check_broadcast(params: Array, q: Array, what: str = "inputs") -> None:
    """Refuse a batch of parameter vectors (..., n) whose leading shape does not broadcast
    against that of the inputs or points (..., k).

    Raises
    ------
    InvalidInputError
        Naming both shapes.
    """
    try:
        np.broadcast_shapes(params.shape[:-1], q.shape[:-1])
    except ValueError:
        raise InvalidInputError(f"params of shape {params.shape} do not broadcast against "
                                f"{what} of shape {q.shape} (their leading shapes "
                                f"{params.shape[:-1]} and {q.shape[:-1]})", name="params"
                                ) from None


def parameter_set(nominal: Mapping[str, tuple[float, str, str]], given: ParameterSet | None,
                  owner: str) -> ParameterSet:
    """A mechanism's parameters: ``{name: (nominal value, unit, description)}`` in order, with
    the tolerances and fixed flags of ``given`` (matched by name). The nominal values come from
    the mechanism's geometry; ``given`` must agree with them (to 1e-12 relative).

    Raises
    ------
    InvalidInputError
        ``given`` names a parameter ``owner`` does not have, or states another nominal value
        (change the geometry instead, or use ``with_parameters``).
    """
    spec = {p.name: p for p in given} if given is not None else {}
    for name, p in spec.items():
        if name not in nominal:
            raise InvalidInputError(f"unknown parameter {name!r} of the {owner} (known: "
                                    f"{', '.join(nominal)})", name=name)
        value = nominal[name][0]
        if abs(p.nominal - value) > 1e-12 * max(1.0, abs(value)):
            raise InvalidInputError(f"parameter {name} = {p.nominal!r} disagrees with the "
                                    f"{owner}'s geometry ({value!r}): change the geometry, or "
                                    "build the new one with with_parameters", name=name)
    return ParameterSet(tuple(
        Parameter(name, unit, value,
                  tolerance=spec[name].tolerance if name in spec else None,
                  tolerance_kind=spec[name].tolerance_kind if name in spec else "band",
                  fixed=spec[name].fixed if name in spec else False, description=text)
        for name, (value, unit, text) in nominal.items()))


def one_parameter_vector(parameters: ParameterSet, params: Params) -> Array:
    """The one parameter vector (n,) a copy of a mechanism is built with.

    Raises
    ------
    InvalidInputError
        A batch of vectors, or any fault :func:`resolve_parameters` refuses.
    """
    values = resolve_parameters(parameters, params)
    if values.ndim != 1:
        raise InvalidInputError(f"a mechanism is built from one parameter vector, got shape "
                                f"{values.shape}", name="params")
    return values


def resolve_parameters(parameters: ParameterSet, params: Params) -> Array:
    """The parameter values a call uses: (n,) nominal for None, else the given (..., n).

    Raises
    ------
    InvalidInputError
        A ParameterSet with other names, an array whose last axis is not n, or non-finite
        values.
    """
    if params is None:
        return parameters.to_vector()
    if isinstance(params, ParameterSet):
        if params.names != parameters.names:
            raise InvalidInputError(f"parameters ({', '.join(params.names)}) are not this "
                                    f"mechanism's ({', '.join(parameters.names)})",
                                    name="params")
        return params.to_vector()
    v = _last_axis(params, len(parameters), "params", parameters.names)
    if not np.isfinite(v).all():
        raise InvalidInputError("params must be finite", name="params")
    return v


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


class _FrozenOnceBuilt(abc.ABCMeta):
    """The metaclass of :class:`PlanarMechanism`: it freezes an instance once the whole
    construction (the class's ``__init__``, and any ``super().__init__`` it calls) has run."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        instance = super().__call__(*args, **kwargs)
        instance._freeze()
        return instance


class PlanarMechanism(abc.ABC, metaclass=_FrozenOnceBuilt):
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
    mappings read-only views. A changed mechanism is a new one: :meth:`with_parameters`,
    :meth:`with_provenance`, :meth:`with_uncertainty_table`, :meth:`with_acceptance_table`.
    Copies (``copy``, ``deepcopy``, ``pickle``) are frozen too.
    """

    #: Set once construction is over (by the metaclass); from then on nothing is assigned.
    _frozen: bool = False
    #: Attributes that hold parameters: the parameters to change instead (for the message).
    _parameter_attributes: Mapping[str, tuple[str, ...]] = MappingProxyType({})
    #: The methods that build a changed copy (named by the message).
    _builders: tuple[str, ...] = ("with_parameters", "with_provenance",
                                  "with_uncertainty_table", "with_acceptance_table")

    # -------------------------------------------------------------- an immutable value
    def _freeze(self) -> None:
        """Make the stored arrays read-only and refuse every later assignment."""
        for value in vars(self).values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
        object.__setattr__(self, "_frozen", True)

    def _refusal(self, name: str, verb: str) -> FrozenMechanismError:
        kind = type(self).__name__
        parameters = self._parameter_attributes.get(name)
        if parameters:
            values = ", ".join(f"{p}=..." for p in parameters)
            hint = (f"use mech.with_parameters(mech.parameters.with_values({values})) for a new "
                    "mechanism")
        elif name in ("_parameters", "parameters"):
            hint = "use mech.with_parameters(...) for a new mechanism"
        else:
            hint = f"build a new mechanism with {', '.join(self._builders)}"
        return FrozenMechanismError(f"{kind} is immutable: {name} cannot be {verb}; {hint}",
                                    mechanism=kind, attribute=name)

    def __setattr__(self, name: str, value: Any) -> None:
        if self._frozen:
            raise self._refusal(name, "assigned")
        object.__setattr__(self, name, value)

    def __delattr__(self, name: str) -> None:
        if self._frozen:
            raise self._refusal(name, "deleted")
        object.__delattr__(self, name)

    def __getstate__(self) -> tuple[dict[str, Any], tuple[str, ...]]:
        """The attributes, read-only mappings as plain dicts (``pickle`` cannot take a
        mapping proxy), and the names of those mappings."""
        proxies = tuple(k for k, v in vars(self).items() if isinstance(v, MappingProxyType))
        return ({k: dict(v) if k in proxies else v for k, v in vars(self).items()}, proxies)

    def __setstate__(self, state: tuple[dict[str, Any], tuple[str, ...]]) -> None:
        """Restore a copy or an unpickled mechanism, as frozen as the original."""
        attributes, proxies = state
        for k, v in attributes.items():
            object.__setattr__(self, k, MappingProxyType(v) if k in proxies else v)
        self._freeze()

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

    _provenance: Mapping[str, Any] = MappingProxyType({})

    @property
    def provenance(self) -> dict[str, Any]:
        """The device file's ``[calibration]`` table: where its parameter values come from
        (``{}`` for a file no calibration wrote). A new parameter vector
        (:meth:`with_parameters`) drops it: it described the old values."""
        return copy.deepcopy(dict(self._provenance))

    def with_provenance(self, record: Mapping[str, Any]) -> Self:
        """A copy carrying ``record`` as its :attr:`provenance`."""
        twin = copy.copy(self)
        object.__setattr__(twin, "_provenance", MappingProxyType(copy.deepcopy(dict(record))))
        return twin

    @property
    def calibrated_frame(self) -> MeasuringFrame | None:
        """The measuring frame the calibration that wrote this device estimated (its
        ``[calibration.frame]``), or None: the rigid motion from the campaign frame it names to
        the instrument's (:mod:`kinverify.measuring_frame`). Dropped with the provenance by
        :meth:`with_parameters`.

        Raises
        ------
        DeviceFileError
            A malformed table, or a campaign frame this mechanism lacks.
        """
        table = self._provenance.get(FRAME_TABLE)
        if table is None:
            return None
        return MeasuringFrame.from_table(table, self.source, self.frames)

    _uncertainty: Mapping[str, Any] = MappingProxyType({})

    @property
    def uncertainty_table(self) -> dict[str, dict[str, Any]]:
        """The device file's ``[uncertainty]`` table: the inputs of its uncertainty budget it
        declares beyond its tolerances ({} when none; see
        :mod:`kinverify.uncertainty.table`). Kept by :meth:`with_parameters`."""
        return {k: copy.deepcopy(dict(v)) for k, v in self._uncertainty.items()}

    def with_uncertainty_table(self, table: Mapping[str, Mapping[str, Any]]) -> Self:
        """A copy carrying ``table`` as its :attr:`uncertainty_table`."""
        twin = copy.copy(self)
        object.__setattr__(twin, "_uncertainty", MappingProxyType(
            {k: copy.deepcopy(dict(v)) for k, v in table.items()}))
        return twin

    _acceptance: Mapping[str, Any] = MappingProxyType({})

    @property
    def acceptance_table(self) -> dict[str, Any]:
        """The device file's ``[acceptance]`` table: the limits its verification is judged by
        ({} when none; see :mod:`kinverify.verification.acceptance`). Kept by
        :meth:`with_parameters`."""
        return copy.deepcopy(dict(self._acceptance))

    def with_acceptance_table(self, table: Mapping[str, Any]) -> Self:
        """A copy carrying ``table`` as its :attr:`acceptance_table`."""
        twin = copy.copy(self)
        object.__setattr__(twin, "_acceptance", MappingProxyType(copy.deepcopy(dict(table))))
        return twin

    def _keeping_tables(self, twin: Self) -> Self:
        """``twin`` with this mechanism's [uncertainty] and [acceptance] tables."""
        if self._uncertainty:
            twin = twin.with_uncertainty_table(self._uncertainty)
        if self._acceptance:
            twin = twin.with_acceptance_table(self._acceptance)
        return twin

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
