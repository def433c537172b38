"""The verification of a campaign: the statistics, the frame registration, the analysis.

- :mod:`.stats`: descriptive, gauge, regression, factorial, normality, ISO 9283, tolerance;
  numbers in, result records out;
- :mod:`.registration`: best-fit rigid or similarity transform with lockable DOFs;
- :mod:`.analysis`: every statistic on a campaign, and the conclusions worded from them;
- :mod:`.history`: a device's stored campaigns over time (mean and largest error, AP/RP, the
  EWMA and I-MR charts' data, the run rules), read from a campaign store.

Apart from :mod:`.history`, which predicts each stored campaign through the device file it
was measured with, nothing here knows a mechanism: it works on nominal vs measured points.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .analysis import Analysis, analyze
    from .registration import Registration, register

__all__ = ["Analysis", "Registration", "analyze", "register"]

_WHERE = {"Analysis": ".analysis", "analyze": ".analysis", "Registration": ".registration",
          "register": ".registration"}


def __dir__() -> list[str]:
    """What the package offers (its parts are imported when first asked for): for
    ``dir()`` and a notebook's tab completion."""
    return sorted(__all__)


def __getattr__(name: str) -> Any:
    """Import a part when it is first asked for: the registration alone (a calibration's
    starting frame) does not pay for the analysis's statsmodels and pandas (issue 21, item
    9)."""
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
