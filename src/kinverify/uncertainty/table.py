"""A budget's declared inputs: the device file's ``[uncertainty]`` table, or the command line.

One entry per input, by name, in the units at the user's edge (degrees for angles)::

    [uncertainty]
    R = { u = 0.02, distribution = "normal", type = "A", dof = 9, source = "CMM, 2026-03" }
    L2 = { half_width = 0.05, distribution = "rectangular" }   # replaces its [parameters] band
    e1 = { half_width = 0.5 }                                   # quantisation, counts
    encoders = { half_width = 1.0, source = "encoder jitter" }  # every commanded input
    temperature = { value = 3.0, half_width = 2.0, distribution = "rectangular",
                    alpha = 11.5e-6, source = "line at 23 +/- 2 degC" }

- a **parameter** (``R``, ``l21``, ...) replaces the input its ``[parameters]`` tolerance gave
  (or adds one); its value stays the parameter's;
- an **input's name** (``e1``; ``q1`` in degrees) or ``encoders`` (all of them) replaces the
  quantisation;
- ``temperature``: K from 20 degC (``value``, default 0) and its uncertainty; ``alpha`` per K
  (default 11.5e-6, steel) stretches every length parameter (unit mm, and a lead in
  mm/count).

Fields: ``u`` (a standard uncertainty) or ``half_width`` (of a bounded distribution; with
``normal``, not allowed), ``distribution`` (normal, rectangular, triangular, u-shaped;
default rectangular with a half-width, else normal), ``type`` (A or B, default B), ``dof``
(default infinite), ``source``. On the command line, ``--input NAME=U[:DISTRIBUTION]`` gives a
standard uncertainty and ``--input NAME=+-A[:DISTRIBUTION]`` a half-width (rectangular by
default).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from ..calibration_record import CalibrationRecord
from ..errors import DeviceFileError, InvalidInputError
from ..mechanism import MechanismBase, display_unit
from .budget import (
    STEEL_ALPHA,
    Budget,
    Distribution,
    Input,
    canonical_distribution,
    half_width_factor,
)
from .position import position_budget

__all__ = ["FIELDS", "apply_table", "checked_table", "cli_table", "device_budget",
           "parse_cli_input", "temperature_targets"]

FIELDS = ("u", "half_width", "distribution", "type", "dof", "source", "value", "alpha")


def temperature_targets(mech: MechanismBase) -> tuple[str, ...]:
    """The parameters a temperature stretches: every length (mm) and lead (mm/count)."""
    return tuple(p.name for p in mech.parameters if p.unit in ("mm", "mm/count"))


def _number(entry: Mapping[str, Any], key: str, where: str) -> float | None:
    if key not in entry:
        return None
    v = entry[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InvalidInputError(f"{where}: {key} must be a finite number, got {v!r}", name=where)
    return float(v)


def _spread(entry: Mapping[str, Any], where: str, factor_to_library: float
            ) -> tuple[float, Distribution]:
    """The standard uncertainty (library units) and distribution of an entry."""
    u = _number(entry, "u", where)
    a = _number(entry, "half_width", where)
    if (u is None) == (a is None):
        raise InvalidInputError(f"{where}: give u (a standard uncertainty) or half_width (of a "
                                "bounded distribution), one of them", name=where)
    default = "rectangular" if a is not None else "normal"
    distribution = entry.get("distribution", default)
    if not isinstance(distribution, str):
        raise InvalidInputError(f"{where}: distribution must be text, got {distribution!r}",
                                name=where)
    try:
        distribution = canonical_distribution(distribution)
    except InvalidInputError as e:
        raise InvalidInputError(f"{where}: {e}", name=where) from None
    factor = half_width_factor(distribution)
    if a is not None:
        if factor is None:
            raise InvalidInputError(f"{where}: a normal distribution has no half-width: give u",
                                    name=where)
        if a < 0:
            raise InvalidInputError(f"{where}: half_width must be >= 0, got {a!r}", name=where)
        u = a / factor
    assert u is not None
    if u < 0:
        raise InvalidInputError(f"{where}: u must be >= 0, got {u!r}", name=where)
    return u / factor_to_library, distribution


def _common(entry: Mapping[str, Any], where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if "type" in entry:
        if entry["type"] not in ("A", "B"):
            raise InvalidInputError(f"{where}: type must be A or B, got {entry['type']!r}",
                                    name=where)
        out["type"] = entry["type"]
    dof = _number(entry, "dof", where)
    if dof is not None:
        if dof < 1:
            raise InvalidInputError(f"{where}: dof must be >= 1, got {dof!r}", name=where)
        out["dof"] = dof
    if "source" in entry:
        if not isinstance(entry["source"], str):
            raise InvalidInputError(f"{where}: source must be text", name=where)
        out["source"] = entry["source"]
    return out


def _with_source(common: dict[str, Any], source: str) -> dict[str, Any]:
    """The common fields, with ``source`` as the default source."""
    return {"source": source, **common}


def apply_table(budget: Budget, mech: MechanismBase,
                table: Mapping[str, Mapping[str, Any]]) -> Budget:
    """The budget with the table's entries applied (see the module).

    Raises
    ------
    InvalidInputError
        An unknown name or field, a negative or non-finite uncertainty, an unknown
        distribution; naming the entry.
    """
    params = mech.parameters
    input_names = mech.input_names
    known = (*params.names, *input_names, "encoders", "temperature")
    inputs = list(budget.inputs)
    correlation = budget.correlation
    # "encoders" first, so that an encoder named on its own has the last word over it
    ordered = sorted(table.items(), key=lambda kv: kv[0] != "encoders")
    for name, entry in ordered:
        where = f"uncertainty.{name}"
        if name not in known:
            raise InvalidInputError(f"{where}: unknown input (known: {', '.join(known)})",
                                    name=name)
        if not isinstance(entry, Mapping):
            raise InvalidInputError(f"{where}: must be a table, e.g. {{ u = 0.02 }}", name=name)
        for field in entry:
            if field not in FIELDS:
                raise InvalidInputError(f"{where}: unknown field {field!r} (fields: "
                                        f"{', '.join(FIELDS)})", name=name)
        common = _common(entry, where)
        if name in params.names:
            p = params[name]
            u, dist = _spread(entry, where, display_unit(p.unit)[1])
            item = Input(name, "parameter", name, p.nominal, u, p.unit, dist,
                         **_with_source(common, f"[uncertainty] {name}"))
            inputs, correlation = _put(inputs, correlation, item)
        elif name in (*input_names, "encoders"):
            for c in mech.inputs:
                if name not in (c.name, "encoders"):
                    continue
                u, dist = _spread(entry, where, display_unit(c.unit)[1])
                item = Input(f"{c.name} step", "input", c.name, 0.0, u, c.unit,
                             dist, **_with_source(common, f"[uncertainty] {name}"))
                inputs, correlation = _put(inputs, correlation, item)
        else:
            u, dist = _spread(entry, where, 1.0)
            given = _number(entry, "value", where)
            value = 0.0 if given is None else given   # no offset stated: 0 K
            alpha = _number(entry, "alpha", where)
            item = Input("temperature", "temperature", ",".join(temperature_targets(mech)),
                         value, u, "K", dist,
                         alpha=STEEL_ALPHA if alpha is None else alpha,
                         **_with_source(common,
                                       "[uncertainty] temperature: deviation from 20 degC"))
            inputs, correlation = _put(inputs, correlation, item)
        if "value" in entry and name != "temperature":
            raise InvalidInputError(f"{where}: only temperature takes a value (a parameter's "
                                    "is its own)", name=name)
        if "alpha" in entry and name != "temperature":
            raise InvalidInputError(f"{where}: only temperature takes alpha", name=name)
    return Budget(tuple(inputs), correlation)


def _put(inputs: list[Input], correlation: np.ndarray, item: Input
         ) -> tuple[list[Input], np.ndarray]:
    """Replace the input of the same name (dropping its correlations: a declared input is
    independent) or append it."""
    names = [i.name for i in inputs]
    if item.name in names:
        k = names.index(item.name)
        inputs = [*inputs[:k], item, *inputs[k + 1:]]
        r = np.array(correlation, dtype=np.float64, copy=True)
        r[k, :] = 0.0
        r[:, k] = 0.0
        r[k, k] = 1.0
        return inputs, r
    n = len(inputs)
    r = np.eye(n + 1)
    r[:n, :n] = correlation
    return [*inputs, item], r


def parse_cli_input(text: str) -> tuple[str, dict[str, Any]]:
    """``NAME=U[:DIST]`` (a standard uncertainty) or ``NAME=+-A[:DIST]`` (a half-width) as a
    table entry.

    Raises
    ------
    InvalidInputError
        Not of that form.
    """
    name, sep, rest = text.partition("=")
    name = name.strip()
    if not sep or not name or not rest.strip():
        raise InvalidInputError(f"`inputs` must be NAME=U[:DISTRIBUTION] or "
                                f"NAME=+-A[:DISTRIBUTION], got {text!r}", name="input")
    value, _, dist = rest.strip().partition(":")
    half = value.startswith(("+-", "±"))
    number_text = value[2:] if value.startswith("+-") else value[1:] if half else value
    try:
        number = float(number_text)
    except ValueError:
        raise InvalidInputError(f"`inputs` {name}: {value!r} is not a number", name="input") \
            from None
    entry: dict[str, Any] = {"half_width" if half else "u": number,
                             "source": f"`inputs` {text}"}
    if _:
        if not dist.strip():
            raise InvalidInputError(f"`inputs` {name}: a distribution after ':' (normal, "
                                    "rectangular, triangular, u-shaped)", name="input")
        entry["distribution"] = dist.strip()
    return name, entry


def cli_table(texts: Sequence[str]) -> dict[str, dict[str, Any]]:
    """The command line's ``--input`` options as a table, refusing a name given twice."""
    table: dict[str, dict[str, Any]] = {}
    for text in texts:
        name, entry = parse_cli_input(text)
        if name in table:
            raise InvalidInputError(f"`inputs` {name} given twice", name="input")
        table[name] = entry
    return table


def _plain(value: object) -> object:
    """A read-only table as a dict again (as the message shows it)."""
    return {k: _plain(v) for k, v in value.items()} if isinstance(value, Mapping) else value


def device_budget(mech: MechanismBase,
                  table: Mapping[str, Mapping[str, Any]] | None = None, *,
                  uncertainty: Mapping[str, Mapping[str, Any]] | None = None,
                  calibration: CalibrationRecord | None = None) -> Budget:
    """A device's position budget (:func:`.position.position_budget`, with its device file's
    ``calibration`` record) with its device file's ``[uncertainty]`` table applied
    (``uncertainty``), then ``table`` (e.g. the command line's inputs: it has the last word).

    A :class:`kinverify.device.Device` holds both: ``device_budget(dev.mechanism, table,
    uncertainty=dev.uncertainty, calibration=dev.calibration)``.
    """
    budget = position_budget(mech, calibration)
    for declared in (uncertainty or {}, table or {}):
        if declared:
            budget = apply_table(budget, mech, declared)
    return budget


def checked_table(value: object, mech: MechanismBase, source: str,
                  calibration: CalibrationRecord | None = None
                  ) -> Mapping[str, Mapping[str, Any]]:
    """A device file's ``[uncertainty]`` table, checked by building the budget it declares
    (on the device's ``calibration`` record): the table itself, read-only.

    Raises
    ------
    DeviceFileError
        Not a table of tables, or an entry :func:`apply_table` refuses; naming the file, the
        key and the value.
    """
    if not isinstance(value, Mapping) or not all(isinstance(v, Mapping)
                                                 for v in value.values()):
        raise DeviceFileError("must be a table of inline tables, e.g. R = { u = 0.02 }",
                              key="uncertainty", value=_plain(value), source=source)
    try:
        apply_table(position_budget(mech, calibration), mech, value)
    except InvalidInputError as e:
        text = str(e)
        if text.startswith("uncertainty."):
            key, _, detail = text.partition(": ")
        else:
            key = f"uncertainty.{e.name}" if e.name in value else "uncertainty"
            detail = text
        raise DeviceFileError(detail, key=key, value=_plain(value.get(key.split(".", 1)[-1])),
                              source=source) from None
    return MappingProxyType({k: MappingProxyType(dict(v)) for k, v in value.items()})
