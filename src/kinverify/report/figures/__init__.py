"""Figures, drawn with matplotlib's object-oriented API (no pyplot state, no display needed).

Every function takes computed results and returns a :class:`matplotlib.figure.Figure`;
:func:`save_figure` writes it atomically, as PNG or SVG, byte-for-byte reproducibly.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ._save import save_figure
    from .motion import servo_counts_figure, servo_path_figure
    from .statistics import effects_normal_figure, effects_pareto_figure, residual_plots_figure
    from .verification import (
        effects_figure,
        error_map_figure,
        error_order_figure,
        error_vectors_figure,
        measured_hull,
        normal_probability_figure,
        point_spread_figure,
    )
    from .workspace import workspace_figure

__all__ = [
    "effects_figure",
    "effects_normal_figure",
    "effects_pareto_figure",
    "error_map_figure",
    "error_order_figure",
    "error_vectors_figure",
    "measured_hull",
    "normal_probability_figure",
    "point_spread_figure",
    "residual_plots_figure",
    "save_figure",
    "servo_counts_figure",
    "servo_path_figure",
    "workspace_figure",
]

_WHERE = {
    "save_figure": "._save",
    **dict.fromkeys(("servo_counts_figure", "servo_path_figure"), ".motion"),
    **dict.fromkeys(("effects_normal_figure", "effects_pareto_figure",
                     "residual_plots_figure"), ".statistics"),
    **dict.fromkeys(("effects_figure", "error_map_figure", "error_order_figure",
                     "error_vectors_figure", "measured_hull", "normal_probability_figure",
                     "point_spread_figure"), ".verification"),
    "workspace_figure": ".workspace",
}


def __dir__() -> list[str]:
    """What the package offers (its parts are imported when first asked for): for
    ``dir()`` and a notebook's tab completion."""
    return sorted(__all__)


def __getattr__(name: str) -> Any:
    """Import a figure's module when it is first asked for: a report does not import the
    motion figures' modules (nor a command drawing the workspace the statistics')."""
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
