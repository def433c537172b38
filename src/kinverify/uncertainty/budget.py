"""The inputs of an uncertainty budget of a mechanism's point (GUM, JCGM 100).

Each input is a quantity with a value, a standard uncertainty, a distribution, a type (A:
from a statistical analysis of repeated observations; B: by other means), degrees of freedom
and a source, and it acts on the point in one of six ways (its ``kind``):

- ``parameter``: a kinematic parameter of the mechanism (its tolerance, or a calibration's
  standard error);
- ``input``: a commanded input's quantisation (a controller commands whole counts: the actual
  position is anywhere within +/- half a count of the reading, rectangular);
- ``temperature``: the deviation from 20 degC, which stretches every length parameter (unit
  mm, or mm/count for a lead) by ``alpha`` per kelvin;
- ``instrument``: the measuring instrument's repeatability on one coordinate of the point;
- ``scale``: the instrument's relative scale error (a gauge study's bias on known distances,
  uncorrected and so counted as uncertainty, ISO 15530-3 style), about the frame's origin;
- ``frame``: one of the measuring frame's six DOFs (rx, ry, rz rad; tx, ty, tz mm), correlated
  as the registration's covariance says.

The first three make the **position budget** (where the device puts its point, given what it
is told); the last three the **measurement budget** (how well an instrument sees it). Values
and uncertainties are held in the library's units (mm, rad, counts, K); ``as_dict`` also
gives them at the user's edge (degrees).

Distributions and their standard uncertainty from a half-width a (GUM 4.3.7, 4.3.9, JCGM 101
6.4): rectangular a / sqrt(3), triangular a / sqrt(6), U-shaped (arcsine) a / sqrt(2); normal
takes u itself.

This module holds the budget's data model: the distributions, :class:`Input` and
:class:`Budget` (its correlations, combining two budgets, changing an input), and the
registration's covariance in the units of the ``frame`` inputs (:func:`frame_covariance_of`).
A mechanism's budgets are built in :mod:`.position` (:func:`~.position.position_budget`) and
:mod:`.measurement` (:func:`~.measurement.instrument_budget`,
:func:`~.measurement.measurement_inputs`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .._display import Table, Tabular, result_repr
from ..errors import InvalidInputError
from ..mechanism import display_unit

__all__ = [
    "DISTRIBUTIONS",
    "KINDS",
    "Budget",
    "Distribution",
    "Input",
    "frame_covariance_of",
    "half_width_factor",
]

Array = NDArray[np.float64]
Distribution = Literal["normal", "rectangular", "triangular", "u-shaped"]
Kind = Literal["parameter", "input", "temperature", "instrument", "scale", "frame"]

#: Distributions, and the ratio of a half-width to the standard uncertainty (None: normal).
DISTRIBUTIONS: dict[str, float | None] = {"normal": None, "rectangular": math.sqrt(3.0),
                                          "triangular": math.sqrt(6.0),
                                          "u-shaped": math.sqrt(2.0)}
KINDS: tuple[Kind, ...] = ("parameter", "input", "temperature", "instrument", "scale", "frame")
#: Linear expansion of steel per kelvin, the default ``alpha`` of a temperature input.
STEEL_ALPHA = 11.5e-6


#: The largest |value| or standard uncertainty an input may have, in its unit: beyond it the
#: propagation overflows (a mm, a count, a radian or a relative scale of 1e9 is no tolerance).
MAX_U = 1e9
#: A temperature input's deviation from 20 degC, K: from -80 degC to +220 degC.
TEMPERATURE_RANGE = (-100.0, 200.0)

#: Other names of the distributions (any case).
ALIASES = {"gaussian": "normal", "gauss": "normal", "rect": "rectangular",
           "rect.": "rectangular", "uniform": "rectangular", "triang": "triangular",
           "triang.": "triangular", "tri": "triangular", "u": "u-shaped", "ushaped": "u-shaped",
           "u_shaped": "u-shaped", "arcsine": "u-shaped"}


def canonical_distribution(name: object) -> Distribution:
    """A distribution's name as the library writes it (any case, and the aliases).

    Raises
    ------
    InvalidInputError
        An unknown distribution.
    """
    key = name.strip().lower() if isinstance(name, str) else name
    key = ALIASES.get(key, key) if isinstance(key, str) else key
    if key not in DISTRIBUTIONS:
        raise InvalidInputError(f"distribution must be one of {', '.join(DISTRIBUTIONS)}, got "
                                f"{name!r}", name="distribution")
    return key  # type: ignore[return-value]


def half_width_factor(distribution: str) -> float | None:
    """a / u of a distribution (None for normal).

    Raises
    ------
    InvalidInputError
        An unknown distribution.
    """
    return DISTRIBUTIONS[canonical_distribution(distribution)]


@dataclasses.dataclass(frozen=True)
class Input:
    """One input quantity of a budget (units of the library: mm, rad, counts, K).

    Attributes
    ----------
    name : str
        As shown in the budget (``R``, ``e1 quantisation``, ``instrument x``, ``frame rz``).
    kind : {"parameter", "input", "temperature", "instrument", "scale", "frame"}
    target : str
        What it acts on: a parameter's or an input's name, a coordinate (``x``), a frame DOF.
    value : float
        Its value: a parameter's (nominal or calibrated), else the deviation it stands for (0,
        or a temperature's offset from 20 degC).
    u : float
        Standard uncertainty, in ``unit``.
    unit : str
    distribution : {"normal", "rectangular", "triangular", "u-shaped"}
    type : {"A", "B"}
    dof : float
        Degrees of freedom (``inf`` for a type B input known exactly as stated).
    source : str
        Where the value and uncertainty come from, in words.
    alpha : float or None
        A temperature input's expansion coefficient, per K.
    """

    name: str
    kind: Kind
    target: str
    value: float
    u: float
    unit: str
    distribution: Distribution = "normal"
    type: Literal["A", "B"] = "B"
    dof: float = math.inf
    source: str = ""
    alpha: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InvalidInputError(f"{self.name}: kind must be one of {', '.join(KINDS)}, got "
                                    f"{self.kind!r}", name=self.name)
        object.__setattr__(self, "distribution", canonical_distribution(self.distribution))
        for what, v in (("value", self.value), ("standard uncertainty", self.u)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InvalidInputError(f"{self.name}: the {what} must be a finite number, "
                                        f"got {v!r}", name=self.name)
        if self.u < 0:
            raise InvalidInputError(f"{self.name}: a standard uncertainty must be >= 0, got "
                                    f"{self.u!r}", name=self.name)
        if self.u > MAX_U or abs(self.value) > MAX_U:
            raise InvalidInputError(f"{self.name}: value {self.value:.6g} and standard "
                                    f"uncertainty {self.u:.6g} must be within +/- {MAX_U:g} "
                                    f"(in {self.unit})", name=self.name)
        low, high = TEMPERATURE_RANGE
        if self.kind == "temperature" and not (low <= self.value <= high and self.u <= high):
            raise InvalidInputError(f"{self.name}: a temperature deviation from 20 degC must lie "
                                    f"in [{TEMPERATURE_RANGE[0]:g}, {TEMPERATURE_RANGE[1]:g}] K "
                                    f"and its u below {TEMPERATURE_RANGE[1]:g} K, got value "
                                    f"{self.value:g} K, u {self.u:g} K", name=self.name)
        if self.type not in ("A", "B"):
            raise InvalidInputError(f"{self.name}: type must be A or B, got {self.type!r}",
                                    name=self.name)
        if isinstance(self.dof, bool) or not isinstance(self.dof, int | float) or \
                math.isnan(self.dof) or self.dof < 1:
            raise InvalidInputError(f"{self.name}: degrees of freedom must be >= 1 (or inf), "
                                    f"got {self.dof!r}", name=self.name)
        if self.kind == "temperature" and (self.alpha is None or not math.isfinite(self.alpha)
                                           or not 0.0 <= self.alpha <= 1e-3):
            raise InvalidInputError(f"{self.name}: a temperature input needs alpha, the linear "
                                    "expansion per K, in [0, 1e-3] (steel 11.5e-6), got "
                                    f"{self.alpha!r}", name=self.name)
        object.__setattr__(self, "value", float(self.value))
        object.__setattr__(self, "u", float(self.u))
        object.__setattr__(self, "dof", float(self.dof))

    @property
    def half_width(self) -> float | None:
        """The half-width of a bounded distribution (None for normal)."""
        factor = DISTRIBUTIONS[self.distribution]
        return None if factor is None else factor * self.u

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the library's units, and ``display`` at the user's edge."""
        unit, factor = display_unit(self.unit)
        hw = self.half_width
        return {"name": self.name, "kind": self.kind, "target": self.target,
                "value": self.value, "u": self.u, "unit": self.unit,
                "distribution": self.distribution, "type": self.type,
                "dof": None if math.isinf(self.dof) else self.dof, "source": self.source,
                "alpha": self.alpha,
                "display": {"unit": unit, "value": self.value * factor, "u": self.u * factor,
                            "half_width": None if hw is None else hw * factor}}


@dataclasses.dataclass(frozen=True)
class Budget(Tabular):
    """The inputs of a budget and their correlations (in a notebook: one row per input, in
    its unit inside the library, ``to_frame()`` indexed by name).

    Attributes
    ----------
    inputs : tuple of Input
    correlation : ndarray, shape (N, N)
        Symmetric, unit diagonal, positive semi-definite; identity when every input is
        independent. Correlated inputs must be normal (a Monte Carlo draws them jointly).

    Raises
    ------
    InvalidInputError
        Duplicate names, a correlation matrix of the wrong shape, not symmetric, not
        positive semi-definite, or correlating a non-normal input.
    """

    inputs: tuple[Input, ...]
    correlation: Array

    def __post_init__(self) -> None:
        inputs = tuple(self.inputs)
        object.__setattr__(self, "inputs", inputs)
        names = [i.name for i in inputs]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise InvalidInputError(f"input {sorted(dup)[0]!r} given twice", name="budget")
        r = np.array(self.correlation, dtype=np.float64, copy=True)
        n = len(inputs)
        if r.shape != (n, n):
            raise InvalidInputError(f"a correlation matrix of {n} inputs must be {n} x {n}, got "
                                    f"shape {r.shape}", name="correlation")
        if not np.isfinite(r).all():
            raise InvalidInputError("a correlation matrix must be finite", name="correlation")
        if not np.allclose(r, r.T, rtol=0.0, atol=1e-12):
            raise InvalidInputError("a correlation matrix must be symmetric", name="correlation")
        if n and not np.allclose(np.diag(r), 1.0, atol=1e-12):
            raise InvalidInputError("a correlation matrix has ones on its diagonal",
                                    name="correlation")
        if n and float(np.linalg.eigvalsh(0.5 * (r + r.T))[0]) < -1e-9:
            raise InvalidInputError("the correlation matrix is not positive semi-definite (no "
                                    "joint distribution has it)", name="correlation")
        off = np.abs(r - np.eye(n)) > 1e-15
        for i in range(n):
            if off[i].any() and inputs[i].distribution != "normal":
                raise InvalidInputError(f"{inputs[i].name} is correlated with another input: "
                                        "correlated inputs must be normal", name=inputs[i].name)
        r.setflags(write=False)
        object.__setattr__(self, "correlation", r)

    def __len__(self) -> int:
        return len(self.inputs)

    @classmethod
    def independent(cls, inputs: Sequence[Input]) -> Budget:
        """A budget of uncorrelated inputs."""
        return cls(tuple(inputs), np.eye(len(inputs)))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(i.name for i in self.inputs)

    @property
    def u(self) -> Array:
        """Standard uncertainties, (N,)."""
        return np.array([i.u for i in self.inputs], dtype=np.float64)

    @property
    def covariance(self) -> Array:
        """The inputs' covariance, (N, N), in their units."""
        u = self.u
        with np.errstate(all="ignore"):
            return np.asarray(self.correlation * np.outer(u, u))

    @property
    def correlated(self) -> bool:
        """Whether any two inputs correlate."""
        return bool((np.abs(self.correlation - np.eye(len(self))) > 1e-15).any())

    def plus(self, other: Budget) -> Budget:
        """This budget and another's inputs (uncorrelated between the two)."""
        n, m = len(self), len(other)
        r = np.eye(n + m)
        r[:n, :n] = self.correlation
        r[n:, n:] = other.correlation
        return Budget(self.inputs + other.inputs, r)

    def replace(self, name: str, **changes: Any) -> Budget:
        """A copy with one input changed (e.g. ``u=0.05``)."""
        if name not in self.names:
            raise InvalidInputError(f"no input {name!r} in the budget (inputs: "
                                    f"{', '.join(self.names)})", name=name)
        inputs = tuple(dataclasses.replace(i, **changes) if i.name == name else i
                       for i in self.inputs)
        return Budget(inputs, self.correlation)

    def __repr__(self) -> str:
        kinds = {k: sum(i.kind == k for i in self.inputs) for k in KINDS}
        return result_repr("Budget", [
            f"{len(self)} inputs ("
            + ", ".join(f"{n} {k}" for k, n in kinds.items() if n)
            + f"); {'correlated' if self.correlated else 'independent'}"])

    def _table(self) -> Table:
        i = self.inputs
        return Table(
            "Uncertainty budget: each input, in its unit inside the library (angles in rad)",
            {"input": list(self.names), "kind": [x.kind for x in i],
             "target": [x.target for x in i], "value": [x.value for x in i],
             "u": self.u, "unit": [x.unit for x in i],
             "distribution": [x.distribution for x in i], "type": [x.type for x in i],
             "dof": [x.dof for x in i], "source": [x.source for x in i]},
            [("inputs", str(len(self))),
             ("correlated", "yes" if self.correlated else "no (independent inputs)")],
            index="input")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"inputs": [i.as_dict() for i in self.inputs],
                "correlation": self.correlation.tolist() if self.correlated else None}


def frame_covariance_of(registration: Any) -> Array:
    """A registration's covariance of the frame's six DOFs in rad and mm, (6, 6), in the order
    rx, ry, rz, tx, ty, tz (a locked DOF, or the scale, contributes nothing)."""
    order = ("rx", "ry", "rz", "tx", "ty", "tz")
    names = list(registration.covariance_names)
    cov = np.asarray(registration.covariance, dtype=np.float64)
    out = np.zeros((6, 6))
    factor = np.array([math.radians(1.0)] * 3 + [1.0] * 3)
    for i, a in enumerate(order):
        for j, b in enumerate(order):
            if a in names and b in names:
                out[i, j] = cov[names.index(a), names.index(b)] * factor[i] * factor[j]
    if not np.isfinite(out).all():
        raise InvalidInputError("the registration's covariance is not finite (its points do not "
                                "determine the frame)", name="frame_covariance")
    return out
