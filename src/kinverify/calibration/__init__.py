"""Kinematic calibration of any mechanism: identify its parameters from a campaign, say
what can and cannot be identified, prove the gain on held-out points, write the corrected
device file, and design the postures that identify it best.

- :mod:`.problem`: the measurement model (commanded inputs -> measured points through the
  mechanism's forward kinematics and a 6-DOF measuring frame) and its analytic Jacobian;
- :mod:`.identifiability`: rank, singular values, the base set by QR with column pivoting, the
  unidentifiable combinations in words, correlations, observability indices;
- :mod:`.solver`: one robust least-squares solve and its covariance;
- :mod:`.fit`: :func:`calibrate`, the whole procedure;
- :mod:`.result`: its :class:`Calibration` result (every parameter's estimate, the evidence,
  the verdict) as text, tables and JSON;
- :mod:`.validation`: leave-one-point-out and k-fold held-out errors;
- :mod:`.export`: the corrected device file, its provenance and its diff;
- :mod:`.design`: optimal postures for a calibration (D, A or E criterion).

Built on the :class:`~kinverify.mechanism.Mechanism` protocol only (``forward``,
``jacobian_params``, ``with_parameters``, the outputs' axes and the frames, seen through
:class:`~kinverify.mechanism.MechanismBase`): nothing here knows a particular mechanism, nor
whether it is planar.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .fit import calibrate, instrument_sigma_of
    from .identifiability import Identifiability, analyse
    from .problem import Observations, Problem, observations
    from .result import Calibration, ParameterEstimate
    from .validation import HoldOut, Validation

__all__ = ["Calibration", "HoldOut", "Identifiability", "Observations", "ParameterEstimate",
           "Problem", "Validation", "analyse", "calibrate", "instrument_sigma_of",
           "observations"]

_WHERE = {"Calibration": ".result", "ParameterEstimate": ".result", "calibrate": ".fit",
          "instrument_sigma_of": ".fit", "Identifiability": ".identifiability",
          "analyse": ".identifiability", "Observations": ".problem", "Problem": ".problem",
          "observations": ".problem", "HoldOut": ".validation", "Validation": ".validation"}


def __dir__() -> list[str]:
    """What the package offers (its parts are imported when first asked for): for
    ``dir()`` and a notebook's tab completion."""
    return sorted(__all__)


def __getattr__(name: str) -> Any:
    """Import a part (and scipy.optimize with :mod:`.fit`) when it is first asked for: a
    command that only reads a calibration's dates or hashes does not pay for the solver."""
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
