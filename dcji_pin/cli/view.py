"""``dcji-pin view DIR``: show a result folder's motion in meshcat (HTML page or live server).

DIR holds a ``results.json`` in one of two layouts:

* a plan result: ``{"model": "<model file or bundled name>", "trajectory": "trajectory.csv",
  ...}``;
* a paper result: ``{"cases": [{"name": "body-DC", "model": "trident_snake_body",
  "trajectory": "body_DC.csv", ...}, ...]}`` — ``--case NAME`` picks one (default: the first).

The model is looked for as given if absolute, else next to results.json, else as given
(relative to the working directory, or a bundled model's name). The trajectory CSV is relative
to DIR. ``--html FILE`` writes the self-contained page (atomically) and prints its path;
without it a live server starts on 127.0.0.1, its URL is printed, and Ctrl-C stops it.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from .. import viewer
from ..errors import ResultError
from ..io import atomic_write_text
from ..results import read_results_json
from ..system import load
from ..trajectory import Trajectory

__all__ = ["ViewTarget", "read_result", "register", "run"]



@dataclass(frozen=True)
class ViewTarget:
    """What a result folder asks to show.

    Attributes:
        model: the model file path or bundled name, as resolved.
        trajectory: the trajectory CSV.
        case: the case name (paper results), or None (plan results).
    """

    model: str
    trajectory: Path
    case: str | None


def _fps(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def register(subparsers) -> None:
    """Add the ``view`` subcommand."""
    p = subparsers.add_parser(
        "view", help="show a result's motion in meshcat (HTML page or live viewer)",
        description="Show the motion of a result folder (results.json + trajectory CSV) on "
                    "the robot's URDF geometry with meshcat: write a self-contained HTML page "
                    "(--html), or start a live viewer on 127.0.0.1 and wait for Ctrl-C.")
    p.add_argument("dir", metavar="DIR", help="result folder (holds results.json)")
    p.add_argument("--case", metavar="NAME",
                   help="case of a paper result (default: the first case)")
    p.add_argument("--html", metavar="FILE",
                   help="write a self-contained HTML page to FILE instead of serving")
    p.add_argument("--fps", type=_fps, default=30.0, metavar="N",
                   help="animation keyframes per second (default: 30)")
    p.add_argument("--open", action="store_true",
                   help="open the live viewer in the default web browser")
    p.set_defaults(func=run)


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


def read_result(folder: str | os.PathLike, case: str | None = None) -> ViewTarget:
    """Read ``DIR/results.json`` and say which model and trajectory to show.

    Raises:
        ResultError: DIR or results.json is missing, not JSON, has neither layout, the
            case is unknown (the message lists the valid ones) or the CSV is missing.
    """
    folder, path, data = read_results_json(folder)

    if "cases" in data:
        cases = data["cases"]
        if not isinstance(cases, list) or not cases or \
                not all(isinstance(c, dict) for c in cases):
            raise ResultError(path, "'cases' must be a non-empty list of objects")
        names = [_string_field(c, "name", f"cases[{i}].", path) for i, c in enumerate(cases)]
        if case is None:
            index = 0
        elif case in names:
            index = names.index(case)
        else:
            raise ResultError(path, f"no case '{case}'; valid cases: {', '.join(names)}")
        entry, where = cases[index], f"cases[{index}]."
        name: str | None = names[index]
    elif "model" in data or "trajectory" in data:
        if case is not None:
            raise ResultError(path, f"--case {case}: this is a plan result, it has no cases")
        entry, where, name = data, "", None
    else:
        raise ResultError(path, "neither a plan result ('model', 'trajectory') nor a paper "
                                "result ('cases')")
    model = _resolve_model(_string_field(entry, "model", where, path), folder)
    trajectory = folder / _string_field(entry, "trajectory", where, path)
    if not trajectory.is_file():
        raise ResultError(trajectory, f"no such trajectory file (named by {path})")
    return ViewTarget(model, trajectory, name)


def _read_trajectory(target: ViewTarget, coordinate_names: list[str]) -> Trajectory:
    """The CSV as a Trajectory in the robot's coordinates.

    Columns are matched by name; when only the names differ (same count), by position, with a
    note on stderr.
    """
    try:
        traj = Trajectory.from_csv(target.trajectory)
    except (ValueError, OSError, IndexError) as exc:
        raise ResultError(target.trajectory, f"not a trajectory CSV: {exc}") from None
    names = list(traj.coordinate_names)
    if names == coordinate_names:
        return traj
    if len(names) != len(coordinate_names):
        raise ResultError(target.trajectory,
                          f"{len(names)} coordinate columns ({', '.join(names)}), but the "
                          f"model has {len(coordinate_names)} ({', '.join(coordinate_names)})")
    if sorted(names) == sorted(coordinate_names):
        order = [names.index(n) for n in coordinate_names]
        c = traj.c[:, order]
    else:
        print(f"dcji-pin view: note: columns {', '.join(names)} taken as the model's "
              f"coordinates {', '.join(coordinate_names)}, in this order", file=sys.stderr)
        c = traj.c
    return Trajectory(t=traj.t, c=c, u=traj.u, coordinate_names=tuple(coordinate_names),
                      input_names=traj.input_names)


def _write_atomically(path: Path, text: str) -> None:
    parent = path.parent
    if not parent.is_dir():
        raise ResultError(path, f"cannot write: no such folder {parent}")
    try:
        atomic_write_text(path, text)
    except OSError as exc:
        raise ResultError(path, f"cannot write: {exc.strerror or exc}") from None


def run(args: argparse.Namespace) -> int:
    """Run ``dcji-pin view``; returns the exit code (user errors raise DcjiError)."""
    target = read_result(args.dir, args.case)
    robot = load(target.model).robot
    traj = _read_trajectory(target, robot.coordinate_names)
    if args.html:
        out = Path(args.html)
        _write_atomically(out, viewer.animation_html(robot, traj, fps=args.fps))
        print(out)
        return 0
    live = viewer.serve(robot, traj, fps=args.fps, open_browser=args.open)
    try:
        what = f" (case {target.case})" if target.case else ""
        print(f"meshcat viewer{what}: {live.url}", flush=True)
        print("press Ctrl-C to stop", file=sys.stderr, flush=True)
        code = live.wait()
        output = live.server_output()
    except KeyboardInterrupt:
        print("dcji-pin view: stopped the viewer", file=sys.stderr)
        return 0
    finally:
        live.close()
    raise viewer.ViewerError("meshcat server", output or "no output",
                             f"the meshcat server stopped by itself (exit code {code})")
