"""The mechanism seam: one model interface under every analysis.

    predicted point = forward(commanded inputs, parameters)

A :class:`Mechanism` names its parameters (a :class:`ParameterSet`), its commanded inputs and
the coordinates of the point it places, and gives ``forward``, ``inverse`` and the analytic
Jacobians with respect to the inputs and to the parameters.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..errors import FrozenMechanismError
from .parameters import Coordinate, ParameterSet, Params
from .shapes import Array, Mask

#: The axes of a measuring instrument's 3-D frame; a planar mechanism's outputs are two of them.
AXES = ("x", "y", "z")


#: The keys every mechanism's :meth:`Mechanism.describe` gives (the report and ``kinverify
#: device --json`` show them; a mechanism adds its own geometry's keys beside them).
DESCRIBE_KEYS = ("kind", "kind_label", "name", "inputs", "outputs", "parameters")


@runtime_checkable
class Mechanism(Protocol):
    """A mechanism's forward model with named parameters (see the package's conventions).

    What every analysis needs: the names (``kind``, ``kind_label``, ``name``), the parameters,
    the inputs and their box (``input_bounds``), the outputs (a point in a plane, in space, or
    several points per posture), ``forward`` and the two analytic Jacobians, and ``describe``.
    ``inverse`` is optional: a mechanism without an analytic inverse leaves it out, and the
    analyses that need one say so or fall back on :func:`numeric_inverse`.
    """

    @property
    def kind(self) -> str:
        """The device file's ``[mechanism] kind`` (``joint_cutter``, ``five_bar``, ...)."""
        ...

    @property
    def kind_label(self) -> str:
        """The kind as people write it (``joint cutter``, ``five-bar``)."""
        ...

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
        """The coordinates of the placed points, in order (``x, z`` for the joint cutter; a
        point in space is ``x, y, z``; several points are ``A.x, A.y, A.z, B.x, ...``)."""
        ...

    @property
    def input_bounds(self) -> Array:
        """The box of the inputs, shape (n_in, 2): each input's (lower, upper) limit in its
        unit, +/-inf where unbounded. Inputs outside are invalid (masked by ``forward``)."""
        ...

    def forward(self, q: ArrayLike, params: Params = None) -> tuple[Array, Mask]:
        """Points (..., n_out), mm, device frame, and ``valid`` (...) from inputs (..., n_in)."""
        ...

    def jacobian_params(self, q: ArrayLike, params: Params = None) -> Array:
        """d(point)/d(parameters), shape (..., n_out, n_params), analytic."""
        ...

    def jacobian_inputs(self, q: ArrayLike, params: Params = None) -> Array:
        """d(point)/d(inputs), shape (..., n_out, n_in), analytic."""
        ...

    def describe(self) -> dict[str, Any]:
        """The geometry and its derived values, JSON-ready, with at least
        :data:`DESCRIBE_KEYS`."""
        ...


def has_inverse(mech: object) -> bool:
    """Whether ``mech`` gives an analytic ``inverse(points, params) -> (inputs, valid)``."""
    return callable(getattr(mech, "inverse", None))


class _FrozenOnceBuilt(abc.ABCMeta):
    """The metaclass of :class:`PlanarMechanism`: it freezes an instance once the whole
    construction (the class's ``__init__``, and any ``super().__init__`` it calls) has run."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        instance = super().__call__(*args, **kwargs)
        instance._freeze()
        return instance


class FrozenMechanism(abc.ABC, metaclass=_FrozenOnceBuilt):
    """The base of a mechanism that is an **immutable value**: once built (after the whole
    ``__init__``), assigning or deleting any attribute raises
    :class:`~kinverify.errors.FrozenMechanismError`, stored arrays are read-only and mappings
    should be read-only views; copies (``copy``, ``deepcopy``, ``pickle``) are frozen too. A
    changed mechanism is a new one (``with_parameters``)."""

    #: Set once construction is over (by the metaclass); from then on nothing is assigned.
    _frozen: bool = False
    #: Attributes that hold parameters: the parameters to change instead (for the message).
    _parameter_attributes: Mapping[str, tuple[str, ...]] = MappingProxyType({})
    #: The methods that build a changed copy (named by the message).
    _builders: tuple[str, ...] = ("with_parameters",)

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



def seam_description(mech: Mechanism) -> dict[str, Any]:
    """The :data:`DESCRIBE_KEYS` of a mechanism, JSON-ready: what a ``describe`` starts from
    (inputs with their unit and bounds in that unit, null where unbounded; outputs with their
    unit; the parameters as :meth:`ParameterSet.as_dict`)."""
    bounds = np.asarray(mech.input_bounds, dtype=np.float64)

    def finite(v: float) -> float | None:
        return float(v) if np.isfinite(v) else None

    return {"kind": mech.kind, "kind_label": mech.kind_label, "name": mech.name,
            "inputs": [{"name": c.name, "unit": c.unit, "lower": finite(lo),
                        "upper": finite(hi)} for c, (lo, hi) in zip(mech.inputs, bounds,
                                                                    strict=True)],
            "outputs": [{"name": c.name, "unit": c.unit} for c in mech.outputs],
            "parameters": mech.parameters.as_dict()}
