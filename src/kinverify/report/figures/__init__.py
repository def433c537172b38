"""Figures, drawn with matplotlib's object-oriented API (no pyplot state, no display needed).

Every function takes computed results and returns a :class:`matplotlib.figure.Figure`;
:func:`save_figure` writes it atomically, as PNG or SVG, byte-for-byte reproducibly.
"""

from __future__ import annotations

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
