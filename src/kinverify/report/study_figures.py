"""The figures of an uncertainty study, written into a folder (``kinverify uncertainty
--figures``): the U map over the workspace, the budget at the least certain point (a Pareto
chart) and the coverage ellipses at the points, each drawn in the device frame. The map and
the ellipses are drawn in a mechanism's plane: for a mechanism that is not planar, only the
budget is written."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..mechanism import PlanarMechanism

if TYPE_CHECKING:
    from ..uncertainty.study import UncertaintyStudy

__all__ = ["STUDY_FIGURES", "write_study_figures"]

#: Each figure's name and its file.
STUDY_FIGURES = {"map": "uncertainty_map.png", "budget": "uncertainty_budget.png",
                 "ellipses": "uncertainty_ellipses.png"}
#: The figures drawn in a planar mechanism's plane only.
PLANAR_FIGURES = ("map", "ellipses")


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
    planar = isinstance(mech, PlanarMechanism)
    out = {name: Path(folder) / file for name, file in STUDY_FIGURES.items()
           if planar or name not in PLANAR_FIGURES}
    if isinstance(mech, PlanarMechanism):
        ws = mech.workspace()
        grid, result = gum_map(mech, study.budget, 101)
        save_figure(uncertainty_map_figure(mech, ws, grid, result, points,
                                           points_label="points" if len(names) == 1
                                           else "campaign points"), out["map"])
        save_figure(ellipses_figure(mech, ws, points, results, names), out["ellipses"])
    worst = int(np.argmax(study.U_max))
    save_figure(budget_figure(results[worst], point=names[worst]), out["budget"])
    return out
