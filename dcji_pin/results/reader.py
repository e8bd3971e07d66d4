"""The one reader of a result folder's ``results.json``, in either layout.

* a plan result (:func:`dcji_pin.save_plan`): ``{"model": "<model file or bundled name>",
  "trajectory": "trajectory.csv", "goal": [...], ...}``: one motion, read back whole by
  :func:`dcji_pin.results.folder.load_result`;
* a paper result (``dcji-pin paper``): ``{"problem": {"goal": [...]}, "cases": [{"name":
  "body_DC", "model": "trident_snake_body", "trajectory": "body_DC.csv", ...}, ...]}``.

:func:`read_results_json` reads the JSON object; :func:`read_targets` says which models and
trajectories a folder shows (``dcji-pin view``), :func:`read_obstacles` its obstacles. The
model is looked for as given if absolute, else next to results.json, else as given (relative
to the working directory, or a bundled model's name). Every problem raises
:class:`~dcji_pin.errors.ResultError` naming the file and the field.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DcjiError, ResultError
from ..obstacles import obstacle_from_dict

__all__ = ["RESULTS_FILE", "TRAJECTORY_FILE", "ViewTarget", "read_obstacles", "read_result",
           "read_results_json", "read_targets", "route_points"]

RESULTS_FILE = "results.json"
"""The file of a result folder that holds its summary (:meth:`PlanResult.to_dict
<dcji_pin.planning.result.PlanResult.to_dict>` for a plan)."""
TRAJECTORY_FILE = "trajectory.csv"
"""A plan result's trajectory."""


@dataclass(frozen=True)
class ViewTarget:
    """What a result folder asks to show.

    Attributes:
        model: the model file path or bundled name, as resolved.
        trajectory: the trajectory CSV.
        case: the case name (paper results), or None (plan results).
        goal: y_d as results.json records it (plan: ``goal``; paper: ``problem.goal``), or
            None.
        folder: the result folder.
        inverse: the Jacobian inverse a plan result names ("dc", "mp", ...), or None.
        obstacles: the obstacles results.json lists under "obstacles" (none if absent).
        route: a global route's XY points (n, 2) [m] (results.json's ``strategy.global``),
            or None.
    """

    model: str
    trajectory: Path
    case: str | None
    goal: tuple[float, ...] | None = None
    folder: Path | None = None
    inverse: str | None = None
    obstacles: tuple = ()
    route: object = None


def route_points(strategy: dict) -> np.ndarray | None:
    """The XY points (n, 2) [m] of a plan's global route, or None when it has none."""
    g = strategy.get("global") if isinstance(strategy, dict) else None
    if not isinstance(g, dict) or not g.get("states"):
        return None
    points = np.asarray(g.get("curve") or g["states"], dtype=float)
    if points.ndim != 2 or points.shape[1] < 2 or not np.all(np.isfinite(points[:, :2])):
        return None
    return points[:, :2]


def read_results_json(folder: str | os.PathLike) -> tuple[Path, Path, dict]:
    """Read ``folder/results.json``: returns (folder, its path, the JSON object).

    Raises:
        ResultError: the folder or the file is missing, unreadable, not JSON, or not an object.
    """
    folder = Path(folder).expanduser().resolve()
    if not folder.is_dir():
        raise ResultError(folder, "no such result folder")
    path = folder / RESULTS_FILE
    if not path.is_file():
        raise ResultError(path, "no such file (a result folder holds results.json)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ResultError(path, f"not valid JSON: {exc.msg} (line {exc.lineno}, "
                                f"column {exc.colno})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultError(path, f"cannot be read: {exc}") from None
    if not isinstance(data, dict):
        raise ResultError(path, f"must hold a JSON object, got {type(data).__name__}")
    return folder, path, data


def read_obstacles(data: Mapping, path: str | os.PathLike = RESULTS_FILE) -> tuple:
    """The obstacles a ``results.json`` records under ``"obstacles"`` (none if absent).

    Each entry is an obstacle's dict form (``{"type": "circle", "center": [x, y], "radius":
    r}``, ``{"type": "polygon", "vertices": [[x, y], ...]}``), read with
    :func:`dcji_pin.obstacles.obstacle_from_dict`.

    Raises:
        ResultError: "obstacles" is not a list, or an entry is not a valid obstacle (the
            message gives its index and why).
    """
    entries = data.get("obstacles", [])
    if entries is None:
        return ()
    if not isinstance(entries, list):
        raise ResultError(path, f"'obstacles' must be a list of obstacles, got {entries!r}")
    out = []
    for i, entry in enumerate(entries):
        try:
            out.append(obstacle_from_dict(entry))
        except DcjiError as exc:
            raise ResultError(path, f"obstacles[{i}]: {exc}") from None
    return tuple(out)


def _string_field(entry: dict, key: str, where: str, path: Path) -> str:
    value = entry.get(key)
    if not isinstance(value, str) or not value:
        raise ResultError(path, f"{where}'{key}' must be a non-empty string, got {value!r}")
    return value


def _resolve_model(model: str, folder: Path) -> str:
    given = Path(model)
    if not given.is_absolute() and (folder / given).is_file():
        return str(folder / given)
    return model


def _goal(value, path: Path, where: str) -> tuple[float, ...] | None:
    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and
                                              not isinstance(v, bool) for v in value):
        raise ResultError(path, f"'{where}' must be a list of numbers, got {value!r}")
    return tuple(float(v) for v in value)


def read_targets(folder: str | os.PathLike, cases: list[str] | None = None) -> list[ViewTarget]:
    """Read ``DIR/results.json`` and say which models and trajectories to show.

    Args:
        folder: the result folder.
        cases: the cases of a paper result (default: its first case); must be None or empty
            for a plan result.

    Raises:
        ResultError: DIR or results.json is missing, not JSON, has neither layout, a case is
            unknown (the message lists the valid ones) or a CSV is missing.
    """
    folder, path, data = read_results_json(folder)
    if "cases" in data:
        entries = data["cases"]
        if not isinstance(entries, list) or not entries or \
                not all(isinstance(c, dict) for c in entries):
            raise ResultError(path, "'cases' must be a non-empty list of objects")
        names = [_string_field(c, "name", f"cases[{i}].", path) for i, c in enumerate(entries)]
        for case in cases or []:
            if case not in names:
                raise ResultError(path, f"no case '{case}'; valid cases: {', '.join(names)}")
        problem = data.get("problem")
        goal = _goal(problem.get("goal") if isinstance(problem, dict) else None, path,
                     "problem.goal")
        picked = [(names.index(c), c) for c in dict.fromkeys(cases)] if cases \
            else [(0, names[0])]
        chosen = [(entries[i], f"cases[{i}].", name, goal) for i, name in picked]
    elif "model" in data or "trajectory" in data:
        if cases:
            raise ResultError(path, f"--case {cases[0]}: this is a plan result, it has no cases")
        chosen = [(data, "", None, _goal(data.get("goal"), path, "goal"))]
    else:
        raise ResultError(path, "neither a plan result ('model', 'trajectory') nor a paper "
                                "result ('cases')")
    inverse = data.get("inverse") if isinstance(data.get("inverse"), str) and \
        "cases" not in data else None
    obstacles = read_obstacles(data, path)  # ResultError on a malformed list
    targets = []
    for entry, where, name, goal in chosen:
        model = _resolve_model(_string_field(entry, "model", where, path), folder)
        trajectory = folder / _string_field(entry, "trajectory", where, path)
        if not trajectory.is_file():
            raise ResultError(trajectory, f"no such trajectory file (named by {path})")
        targets.append(ViewTarget(model, trajectory, name, goal, folder, inverse, obstacles,
                                  route_points(data.get("strategy"))))
    return targets


def read_result(folder: str | os.PathLike, case: str | None = None) -> ViewTarget:
    """The one target of ``DIR`` (:func:`read_targets` with at most one case)."""
    return read_targets(folder, [case] if case is not None else None)[0]
