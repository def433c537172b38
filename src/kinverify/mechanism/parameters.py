"""Named quantities of a mechanism: its coordinates (inputs and outputs) and its parameters
(:class:`Parameter`, :class:`ParameterSet`), and how a call resolves ``params``."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any, Literal, TypeAlias, overload

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidInputError
from .shapes import Array, Mask, _last_axis

ToleranceKind = Literal["band", "standard"]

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
        Stable name used in files, JSON and reports (``R``, ``kappa1``, ``l21``; words joined
        by ``.`` for a robot's, ``arm_5_joint.offset``).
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
        if not all(part and part.replace("_", "").isalnum() for part in
                   str(self.name).split(".")):
            raise InvalidInputError(f"a parameter name must be a word of letters, digits and "
                                    f"'_' (or words joined by '.', as a robot's "
                                    f"arm_5_joint.offset), got {self.name!r}", name="name")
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


#: What ``params`` may be: None (nominal), a ParameterSet, or an array (..., n_params).
Params: TypeAlias = "ArrayLike | ParameterSet | None"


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
