"""The figures of an uncertainty study, written into a folder (``kinverify uncertainty
--figures``): the U map over the workspace, the budget at the least certain point (a Pareto
chart) and the coverage ellipses at the points, each drawn in the device frame."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..uncertainty.study import UncertaintyStudy

__all__ = ["STUDY_FIGURES", "write_study_figures"]

#: Each figure's name and its file.
STUDY_FIGURES = {"map": "uncertainty_map.png", "budget": "uncertainty_budget.png",
                 "ellipses": "uncertainty_ellipses.png"}


def write_study_figures(study: UncertaintyStudy, folder: str | Path) -> dict[str, Path]:
    """Draw the study's figures and write them into ``folder`` (made if missing), each PNG
    atomically; return each figure's path by name (:data:`STUDY_FIGURES`).

    Raises
    ------
    WriteError
        A file that cannot be written.
    """
    from ..uncertainty import gum_map
    from .figures import save_figure
    from .figures.uncertainty import budget_figure, ellipses_figure, uncertainty_map_figure

    mech, results, names = study.mechanism, list(study.gum), list(study.names)
    points = (study.device_points if study.device_points is not None else
              mech.to_device(study.nominal, study.frame))
    ws = mech.workspace()
    grid, result = gum_map(mech, study.budget, 101)
    out = {name: Path(folder) / file for name, file in STUDY_FIGURES.items()}
    save_figure(uncertainty_map_figure(mech, ws, grid, result, points,
                                       points_label="points" if len(names) == 1
                                       else "campaign points"), out["map"])
    worst = int(np.argmax(study.U_max))
    save_figure(budget_figure(results[worst], point=names[worst]), out["budget"])
    save_figure(ellipses_figure(mech, ws, points, results, names), out["ellipses"])
    return out
