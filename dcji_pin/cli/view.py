"""``dcji-pin view DIR [DIR ...]``: show result folders' motions in meshcat, in one scene.

Each DIR holds a ``results.json`` in one of two layouts:

* a plan result: ``{"model": "<model file or bundled name>", "trajectory": "trajectory.csv",
  "goal": [...], ...}``: one motion;
* a paper result: ``{"problem": {"goal": [...]}, "cases": [{"name": "body_DC", "model":
  "trident_snake_body", "trajectory": "body_DC.csv", ...}, ...]}``: the cases named by
  ``--case NAME`` (repeatable; default: the first case).

Every motion is drawn in one scene, each in its own colour, with its goal and a legend
(:mod:`dcji_pin.display.viewer`). The model is looked for as given if absolute, else next to
results.json, else as given (relative to the working directory, or a bundled model's name).
The trajectory CSV is relative to DIR. ``--html FILE`` writes the self-contained page
(atomically) and prints its path; without it a live server starts on 127.0.0.1, its URL is
printed, and Ctrl-C stops it.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..display import viewer
from ..errors import ResultError
from ..motion.resources import check_trajectory_file, parse_bytes
from ..motion.trajectory import Trajectory
from ..results.io import atomic_write_text
from ..results.reader import ViewTarget, read_result, read_results_json, read_targets
from ..robot.system import System, load

__all__ = ["MAX_KEYFRAMES", "ViewTarget", "read_result", "read_targets", "register", "run"]

MAX_KEYFRAMES = 100_000
"""The most keyframes a scene may hold (an hour at 30 fps): each is a message to meshcat."""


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
        "view", help="show results' motions in meshcat (HTML page or live viewer)",
        description="Show the motions of result folders (results.json + trajectory CSV) in "
                    "one 3-D scene with meshcat: each robot on its URDF geometry with its base "
                    "path, wheel traces, start and final configuration and goal, each motion "
                    "in its own colour. Write a self-contained HTML page (--html), or start a "
                    "live viewer on 127.0.0.1 and wait for Ctrl-C.")
    p.add_argument("dirs", nargs="+", metavar="DIR",
                   help="result folder (holds results.json); several are shown together")
    p.add_argument("--case", metavar="NAME", action="append",
                   help="case of a paper result; repeat it to compare cases "
                        "(default: the first case)")
    p.add_argument("--html", metavar="FILE",
                   help="write a self-contained HTML page to FILE instead of serving")
    p.add_argument("--fps", type=_fps, default=30.0, metavar="N",
                   help="animation keyframes per second (default: 30)")
    p.add_argument("--open", action="store_true",
                   help="open the live viewer in the default web browser")
    p.add_argument("--memory-limit", metavar="BYTES",
                   help="refuse a trajectory CSV whose reading is estimated to need more "
                        "than BYTES (e.g. 4GiB) (default: half of the available memory)")
    p.set_defaults(func=run)


def _read_trajectory(target: ViewTarget, coordinate_names: list[str],
                     noted: set | None = None) -> Trajectory:
    """The CSV as a Trajectory in the robot's coordinates.

    Columns are matched by name; when only the names differ (same count), by position, with a
    note on stderr (once per pair of name lists in ``noted``).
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
        if noted is None or (tuple(names), tuple(coordinate_names)) not in noted:
            print(f"dcji-pin view: note: columns {', '.join(names)} taken as the model's "
                  f"coordinates {', '.join(coordinate_names)}, in this order", file=sys.stderr)
        if noted is not None:
            noted.add((tuple(names), tuple(coordinate_names)))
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


def _motion(target: ViewTarget, system: System, label: str, noted: set) -> viewer.Motion:
    robot = system.robot
    traj = _read_trajectory(target, robot.coordinate_names, noted)
    goal = None
    if target.goal is not None:
        if len(target.goal) != system.r:
            raise ResultError(target.folder / "results.json",
                              f"the goal has {len(target.goal)} values, the model's output "
                              f"({', '.join(system.output_map.names)}) has {system.r}")
        goal = viewer.Goal.of_output(system, target.goal)
    return viewer.Motion(robot, traj, label, goal, viewer.constrained_frames(system),
                         obstacles=target.obstacles, route=target.route)


def _labels(targets: list[ViewTarget], several_folders: bool) -> list[str]:
    labels = []
    for t in targets:
        name = t.case if t.case is not None else (t.folder.name if t.folder else "plan")
        if t.case is None and t.inverse:
            name += f" ({t.inverse})"
        if several_folders and t.case is not None and t.folder is not None:
            name = f"{t.folder.name}/{t.case}"
        labels.append(name)
    return labels


def run(args: argparse.Namespace) -> int:
    """Run ``dcji-pin view``; returns the exit code (user errors raise DcjiError)."""
    folders = list(dict.fromkeys(args.dirs))
    papers = ["cases" in read_results_json(d)[2] for d in folders]
    # --case picks the cases of paper results; plan results given with them show their motion
    targets = [t for d, paper in zip(folders, papers, strict=True)
               for t in read_targets(d, args.case if paper or not any(papers) else None)]
    systems: dict[str, System] = {}
    for t in targets:
        if t.model not in systems:
            systems[t.model] = load(t.model)
    labels = _labels(targets, len(folders) > 1)
    limit = (parse_bytes(args.memory_limit, "memory_limit")
             if args.memory_limit is not None else None)
    for t in targets:  # a huge CSV is refused before it is read
        check_trajectory_file(t.trajectory, limit, "--memory-limit")
    noted: set = set()
    motions = [_motion(t, systems[t.model], label, noted)
               for t, label in zip(targets, labels, strict=True)]
    for t, motion in zip(targets, motions, strict=True):
        duration = float(motion.trajectory.t[-1] - motion.trajectory.t[0])
        if not duration * args.fps <= MAX_KEYFRAMES:
            raise ResultError(t.trajectory, f"the motion lasts {duration:.4g} s: "
                                            f"{duration * args.fps:.4g} keyframes at --fps "
                                            f"{args.fps:g}, more than {MAX_KEYFRAMES}; lower "
                                            f"--fps")
    if args.html:
        out = Path(args.html)
        _write_atomically(out, viewer.scene_html(motions, fps=args.fps,
                                                 title="dcji-pin: " + ", ".join(labels)))
        print(out)
        return 0
    live = viewer.serve_scene(motions, fps=args.fps, open_browser=args.open)
    try:
        what = f" ({', '.join(labels)})"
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
