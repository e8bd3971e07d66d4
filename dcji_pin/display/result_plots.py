"""A plan's figures in its result folder, and :func:`save_plan`: the folder with them.

The figures (PNG, and SVG with ``svg=True``): ``xy`` (the base's XY path with the robot drawn
along it, planar base only; the obstacles, their margin and the least clearance), ``error``
(‖e‖ and σ_min of the mobility matrix per iteration), ``controls`` (u(t)) and
``coordinates`` (the joint coordinates and θ against t). The folder itself is written by
:func:`dcji_pin.results.folder.save_result`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from ..results.folder import save_result

if TYPE_CHECKING:
    from ..planning.result import PlanResult

__all__ = ["LABELS", "PLOTS", "save_plan", "write_plots"]

PLOTS = ("xy", "error", "controls", "coordinates")
"""The plot stems a result folder may hold (each as .png and .svg)."""
LABELS = {"dc": "DCJI", "mp": "MPJI", "damped": "damped"}
"""Legend labels of the inverses in the plots."""


def write_plots(result: PlanResult, folder: Path, formats: tuple[str, ...]) -> list[str]:
    """The figures of a plan into ``folder`` in ``formats``; returns the file names written."""
    from . import plots  # matplotlib only when plots are asked for
    from .plots_obstacles import clearance_from_report

    problem = result.problem
    system = problem.system
    traj = result.trajectory
    label = LABELS.get(result.options.inverse, result.options.inverse)
    stems: list[str] = []
    if system.robot.has_planar_base and {"x", "y"} <= set(traj.coordinate_names):
        # the goal marks the XY plot when the output starts with the base pose (x, y, θ)
        names = list(system.output_map.names)
        goal = problem.goal[:3] if names[:3] == ["x", "y", "theta"] else None
        mark = None
        if problem.obstacles and result.constraints:
            mark = clearance_from_report(result.constraints, problem.obstacles, traj,
                                         system.robot)
        plots.plot_xy({label: traj}, system, folder / "xy", goal=goal, formats=formats,
                      obstacles=problem.obstacles,
                      margin=problem.margin if problem.obstacles else 0.0, clearance=mark)
        stems.append("xy")
    plots.plot_convergence(result.errors, [h.sigma_min for h in result.history],
                           folder / "error", label=label, formats=formats)
    plots.plot_controls(traj, folder / "controls", formats=formats)
    plots.plot_coordinates(traj, folder / "coordinates", formats=formats)
    stems += ["error", "controls", "coordinates"]
    return [f"{stem}.{ext}" for stem in stems for ext in formats]


def save_plan(result: PlanResult, out_dir: str | os.PathLike, plots: bool = True,
              model: str | None = None, svg: bool = False) -> Path:
    """Write a plan's result folder (results.json, trajectory.csv, plots), atomically
    (:func:`~dcji_pin.results.folder.save_result` with the figures of :func:`write_plots`).

    Args:
        result: what :func:`~dcji_pin.planning.planner.plan` returned.
        out_dir: the result folder; created, or replaced if it is already a result folder.
        plots: also write the figures (PNG; see the module docstring).
        svg: write every figure as SVG too.
        model: what to record as ``model`` (default: the problem's model file, see
            :func:`~dcji_pin.planning.problem.model_reference`).

    Returns:
        The folder's absolute path.

    Raises:
        ResultError: ``out_dir`` is not safe to replace, the problem names no model file, or
            the folder cannot be written.
    """
    formats = ("png", "svg") if svg else ("png",)
    figures = (lambda folder: write_plots(result, folder, formats)) if plots else None
    return save_result(result, out_dir, model=model, figures=figures)
