"""Result folders of a plan: save a :class:`~dcji_pin.planning.result.PlanResult`, load it back.

A result folder holds::

    results.json        the summary: model, goal, inverse, scheme, final error, λ, λ0, q0,
                        T, basis, options, metrics, events, history (one entry per iteration)
    trajectory.csv      t, the model's named coordinates (x, y, theta, ... — θ continuous),
                        u1..um (:meth:`Trajectory.to_csv
                        <dcji_pin.motion.trajectory.Trajectory.to_csv>`), tau_<actuator>
                        when the model has actuators
    xy.png              the base's XY path with the robot drawn along it (planar base only),
                        the obstacles, their margin and the least clearance
    error.png           ‖e‖ and σ_min of the mobility matrix per iteration (log scale)
    controls.png        u(t)
    coordinates.png     the joint coordinates and θ against t
    torques.png         the actuators' τ(t), when the model has actuators
    (each figure also as .svg with ``svg=True``, ``dcji-pin plan --svg``)

:func:`save_plan` builds the folder under a temporary name and renames it into place
(:func:`dcji_pin.results.io.atomic_directory`): an error or Ctrl-C leaves either the old folder or
the new one, never a partial one. It refuses to replace a folder that is not a result folder.

:func:`load_result` reads it back as the :class:`~dcji_pin.planning.result.PlanResult` it saved
(results.json's object is :meth:`PlanResult.to_dict
<dcji_pin.planning.result.PlanResult.to_dict>`, read back by :meth:`PlanResult.from_dict
<dcji_pin.planning.result.PlanResult.from_dict>`): λ bit-identical (JSON keeps every float's
shortest round-trip repr), the trajectory, the history, and the problem rebuilt on the model
with the saved goal, T, basis, q0 and λ0.

The ``model`` field is the bundled model's name (``"trident_snake_body"``) when the model file
is one of the bundled ones, otherwise the model file's absolute path, so that
``dcji-pin view`` and :func:`load_result` find it from any working directory.

Every problem with a folder (missing, not JSON, a missing or mistyped field, a CSV that does
not match) raises :class:`ResultError` (one class with :mod:`dcji_pin.display.viewer`'s) naming the
file and the field.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ResultError
from ..motion.resources import check_trajectory_file
from ..motion.trajectory import Trajectory
from ..planning.problem import model_reference
from ..planning.result import FORMAT, PlanResult
from .io import atomic_directory, atomic_write_text
from .lock import folder_lock
from .reader import RESULTS_FILE, TRAJECTORY_FILE, read_results_json

__all__ = [
    "FORMAT",
    "RESULTS_FILE",
    "TRAJECTORY_FILE",
    "ResultError",
    "check_output_folder",
    "load_result",
    "model_reference",
    "save_result",
]



# ----------------------------------------------------------------------------- helpers
def _jsonable(x: Any) -> Any:
    """x with numpy scalars/arrays made plain and non-finite floats made ``None`` (JSON null)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def check_output_folder(out_dir: str | os.PathLike) -> Path:
    """Check that ``out_dir`` may be (re)placed by a result folder; returns it, absolute.

    It may be missing, an empty folder, or a result folder (it holds results.json). Anything
    else — a file, a folder with other contents, the working directory or one of its parents —
    is refused, since saving replaces the whole folder.

    Raises:
        ResultError: the folder would not be safe to replace.
    """
    target = Path(out_dir).expanduser().resolve()
    if not target.exists():
        return target
    if not target.is_dir():
        raise ResultError(target, "exists and is not a folder; not replacing it")
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents:
        raise ResultError(target, "is the working directory or one of its parents; "
                                  "choose another output folder")
    if any(target.iterdir()) and not (target / RESULTS_FILE).is_file():
        raise ResultError(target, f"exists and is not a result folder (no {RESULTS_FILE}); "
                                  f"not replacing it")
    return target


def save_result(result: PlanResult, out_dir: str | os.PathLike, model: str | None = None,
                figures: Callable[[Path], list[str]] | None = None) -> Path:
    """Write a plan's result folder (results.json, trajectory.csv, figures), atomically.

    Args:
        result: what :func:`~dcji_pin.planning.planner.plan` returned.
        out_dir: the result folder; created, or replaced if it is already a result folder.
        figures: writes the figures into the folder being built and returns their file
            names (:func:`dcji_pin.display.result_plots.save_plan` passes the plots), or
            None for none.
        model: what to record as ``model`` (default: :func:`model_reference` of the
            problem's model file).

    Returns:
        The folder's absolute path.

    Raises:
        ResultError: ``out_dir`` is not safe to replace (:func:`check_output_folder`), the
            problem names no model file, or the folder cannot be written.
        FolderLocked: another process is writing the folder (:mod:`dcji_pin.results.lock`).
    """
    target = check_output_folder(out_dir)
    if model is None:
        if not result.problem.model:
            raise ResultError(target, "the problem has no model file to record; pass model=")
        model = model_reference(result.problem.model)
    summary = result.to_dict(model)
    try:
        with folder_lock(target), atomic_directory(target) as tmp:
            result.trajectory.to_csv(tmp / TRAJECTORY_FILE)
            summary["plots"] = figures(tmp) if figures is not None else []
            text = json.dumps(_jsonable(summary), indent=2, allow_nan=False)
            atomic_write_text(tmp / RESULTS_FILE, text + "\n")
    except OSError as exc:
        raise ResultError(target, f"cannot write the result folder: "
                                  f"{exc.strerror or exc}") from None
    return target


# ----------------------------------------------------------------------------- loading
def load_result(folder: str | os.PathLike, system=None) -> PlanResult:
    """Read a result folder written by :func:`save_plan` back as the
    :class:`~dcji_pin.planning.result.PlanResult` it saved (:meth:`PlanResult.from_dict
    <dcji_pin.planning.result.PlanResult.from_dict>`): λ bit-identical, the trajectory, the
    history, the certificate (without the motion), the problem rebuilt on the model.

    Args:
        folder: the result folder (holds results.json and trajectory.csv).
        system: the system to rebuild the problem on (default: the recorded model, loaded).

    Raises:
        ResultError: the folder or a file is missing, results.json is not JSON or lacks a
            field (or has one of the wrong type or size), the CSV does not match it, or the
            model's coordinates differ from the saved ones.
        ModelError and subclasses: the model cannot be loaded.
    """
    folder, path, data = read_results_json(folder)
    if "cases" in data:
        raise ResultError(path, "this is a paper result (it has 'cases'), not a plan result")
    csv_name = data.get("trajectory")
    if not isinstance(csv_name, str):
        raise ResultError(path, "'trajectory' must name the trajectory CSV")
    csv = folder / csv_name
    if not csv.is_file():
        raise ResultError(csv, f"no such trajectory file (named by {path})")
    inputs = data.get("inputs")
    check_trajectory_file(csv)  # a huge CSV is refused before it is read
    try:
        traj = Trajectory.from_csv(csv, input_names=tuple(inputs) if isinstance(inputs, list)
                                   else None)
    except (ValueError, OSError, IndexError) as exc:
        raise ResultError(csv, f"not a trajectory CSV: {exc}") from None
    return PlanResult.from_dict(data, traj, system=system, path=path, folder=folder)
