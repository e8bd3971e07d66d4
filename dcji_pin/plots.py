"""Figures of a planned motion: XY paths with the robot drawn along them, error decay, u(t), c(t).

All figures are plain :class:`matplotlib.figure.Figure` objects rendered by Agg (PNG) and, when
asked, the SVG backend: nothing here touches pyplot's global state, selects a backend, or
shows a window, so the functions are safe in scripts, tests, CI and notebooks alike. Every
function takes either an output path *stem* (``path``: writes ``<stem>.<format>`` for each
of ``formats``, :data:`DEFAULT_FORMATS` = PNG and SVG; ``formats=("png",)`` is the fast
choice) or an existing
:class:`~matplotlib.axes.Axes` to draw into (``ax``), and returns the figure.

Figures have fixed margins (no constrained layout, which draws every figure twice) and plain
tick labels (no mathtext): the four figures of a plan take a fraction of a second
(``benchmarks/bench_plots.py``).

The robot is drawn generically from its Pinocchio kinematics at q = ``robot.q_from_coordinates(c)``,
projected onto the ground plane XY:

* a joint with three or more child joints (the trident snake's body) is drawn as the polygon
  through their origins, filled; one or two child joints are joined to it by segments;
* each joint is joined by a segment to the body frames of its links that lie away from it
  and from its child joints (the trident snake's links end at their wheels);
* each constrained frame is drawn as a short bar along its rolling direction, when a
  :class:`~dcji_pin.system.System` is given: a ``no_slip`` frame across its no-slip axis
  (an axle frame too), a ``rolling`` wheel across its spin axis, both in the ground plane;
  given a robot only, the frames whose name contains "wheel" are drawn, along their local
  x axis — or, when that axis is near vertical (a spinning wheel's link frame), across
  their local y axis. The bar is the wheel's diameter (its visual cylinder or sphere at the
  frame) or :data:`DEFAULT_WHEEL_LENGTH`.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from .errors import DcjiError
from .io import atomic_write_bytes
from .model import RobotModel
from .plots_obstacles import ClearanceMark, clearance_from_report, clearance_mark, draw_obstacles
from .trajectory import Trajectory

__all__ = [
    "DEFAULT_FORMATS",
    "FORMATS",
    "ROBOT_GID",
    "ClearanceMark",
    "RobotSketch",
    "clearance_from_report",
    "clearance_mark",
    "constrained_frames",
    "plot_controls",
    "plot_convergence",
    "plot_coordinates",
    "plot_error",
    "plot_xy",
    "robot_sketch",
    "save_figure",
]

ROBOT_GID = "robot"
"""Prefix of the ``gid`` of every artist that draws the robot (``robot-body``, ``robot-link``,
``robot-wheel``), so that a caller can find them in ``ax.lines`` / ``ax.patches``."""

LINK_COLOR = "0.2"
WHEEL_COLOR = "black"
START_COLOR = "tab:green"
GOAL_COLOR = "tab:red"
SEGMENT_COLOR = "0.55"
DEFAULT_WHEEL_LENGTH = 0.04
"""Wheel bar length [m] when the wheel's visual geometry gives no radius."""

_EPS_XY = 1e-3  # [m]: points closer than this in XY are the same point of the sketch
_PLANAR_BASE = ("x", "y", "theta")


FORMATS = ("png", "svg")
"""The file formats a figure can be saved in."""
DEFAULT_FORMATS = ("png", "svg")
"""The formats written when none are given. SVG costs about as much again as PNG: a caller
that wants the figures fast (``dcji-pin plan`` without ``--svg``) passes ``formats=("png",)``."""


# ----------------------------------------------------------------------------- saving
def save_figure(fig: Figure, path_stem: str | os.PathLike,
                formats: Sequence[str] = DEFAULT_FORMATS) -> tuple[Path, ...]:
    """Write ``<stem>.<format>`` for each format (png at 150 dpi, svg), each atomically.

    A trailing ``.png`` / ``.svg`` on ``path_stem`` is dropped, so ``fig2`` and ``fig2.png``
    both give ``fig2.png`` (and ``fig2.svg``). Missing parent directories are created. SVG
    costs about as much again as PNG: ``formats=("png",)`` leaves it out.

    Returns:
        The paths written, in the order of ``formats``.

    Raises:
        ValueError: an unknown format, or none.
    """
    formats = tuple(formats)
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ValueError(f"formats must be some of {', '.join(FORMATS)}, got {formats!r}")
    stem = Path(path_stem)
    if stem.suffix.lower() in (".png", ".svg"):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in formats:
        target = stem.parent / f"{stem.name}.{fmt}"
        buffer = io.BytesIO()
        # No date in the metadata: the same figure gives the same bytes.
        fig.savefig(buffer, format=fmt, dpi=150, metadata={"Date": None} if fmt == "svg" else {})
        written.append(atomic_write_bytes(target, buffer.getvalue()))
    return tuple(written)


def _margins(fig: Figure, rows: int = 1) -> None:
    """Fixed margins in inches (room for the tick labels and axis labels), as fractions."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=0.85 / w, right=1 - 0.15 / w, bottom=0.55 / h, top=1 - 0.2 / h,
                        hspace=0.3 / rows if rows > 1 else 0.2)


def _new_axes(ax: Axes | None, figsize: tuple[float, float]) -> tuple[Figure, Axes]:
    if ax is not None:
        return ax.figure, ax
    fig = Figure(figsize=figsize)
    _margins(fig)
    return fig, fig.add_subplot()


def _finish(fig: Figure, path: str | os.PathLike | None,
            formats: Sequence[str] = DEFAULT_FORMATS) -> Figure:
    if path is not None:
        save_figure(fig, path, formats)
    return fig


# ----------------------------------------------------------------------------- robot sketch
class RobotSketch:
    """What :func:`plot_xy` draws of a robot at one configuration, in the ground plane.

    Attributes:
        polygons: closed polygons through ≥ 3 sibling joints' origins, each (k, 2) [m].
        segments: link segments, each (2, 2) [m] (start, end).
        wheels: wheel bars, each (2, 2) [m] (one end, other end).
    """

    def __init__(self, polygons: list[np.ndarray], segments: list[np.ndarray],
                 wheels: list[np.ndarray]):
        self.polygons = polygons
        self.segments = segments
        self.wheels = wheels


def constrained_frames(system) -> list[tuple[str, np.ndarray]]:
    """The frames a system's wheel constraints act on, each with its rolling direction.

    Returns:
        [(frame name, axis (3,))]: the sketch's bar runs along (R axis) × ẑ in the ground
        plane, R the frame's rotation — axis = the no-slip axis of a ``no_slip`` frame, the
        spin axis (in the joint frame) of a ``rolling`` wheel. Rows from Python have none.
    """
    robot = system.robot
    out: list[tuple[str, np.ndarray]] = []
    for spec in system.constraints.specs:
        if spec.type == "no_slip":
            axis = np.eye(3)["xyz".index(spec.axis)]
            out.append((spec.frame, axis))
        elif spec.type == "rolling":
            joint = robot.model.joints[robot.joint_id(spec.joint)]
            axis = _joint_axis(joint)
            if axis is not None:
                out.append((spec.joint, axis))
    return out


def _joint_axis(joint) -> np.ndarray | None:
    """The axis (3,) of a revolute joint in its own frame (None if not revolute)."""
    kind = joint.shortname()
    for suffix, axis in (("X", 0), ("Y", 1), ("Z", 2)):
        if kind in (f"JointModelR{suffix}", f"JointModelRUB{suffix}"):
            return np.eye(3)[axis]
    if "Unaligned" in kind and "Revolute" in kind:
        return np.asarray(joint.axis, dtype=float).copy()
    return None


def _bar_specs(robot: RobotModel, wheel_frames, system) -> list[tuple[int, np.ndarray | None]]:
    """(frame id, axis or None) of every bar: the axis rule with an axis, else the name rule."""
    if wheel_frames is not None:
        return [(robot.frame_id(n), None) for n in wheel_frames]
    if system is not None:
        return [(robot.frame_id(n), axis) for n, axis in constrained_frames(system)]
    return [(i, None) for i, f in enumerate(robot.model.frames) if "wheel" in f.name.lower()]


def _wheel_length(robot: RobotModel, frame_id: int) -> float:
    """Twice the radius of the first cylinder or sphere hung on the frame's link, else default."""
    frame = robot.model.frames[frame_id]
    try:
        geom_model = robot.geometry("visual")
    except (DcjiError, RuntimeError, ValueError, OSError):  # no usable geometry: default bar
        return DEFAULT_WHEEL_LENGTH
    for obj in geom_model.geometryObjects:
        if obj.parentJoint != frame.parentJoint:
            continue
        # The geometry must sit at the wheel frame (within a few mm) to be its tyre.
        frame_pos = frame.placement.translation
        if np.linalg.norm(obj.placement.translation - frame_pos) > 5e-3:
            continue
        radius = getattr(obj.geometry, "radius", None)
        if radius is not None and radius > 0:
            return 2.0 * float(radius)
    return DEFAULT_WHEEL_LENGTH


def _virtual_base_joints(robot: RobotModel) -> set[int]:
    """Ids of the joints that carry only the base's x and/or y coordinates."""
    by_joint: dict[str, set[str]] = {}
    for coord in robot.coordinates:
        by_joint.setdefault(coord.joint, set()).add(coord.name)
    return {robot.model.getJointId(name) for name, coords in by_joint.items()
            if coords and coords <= {"x", "y"}}


def robot_sketch(robot, c: np.ndarray,
                 wheel_frames: Sequence[str] | None = None, *, _bars=None,
                 _lengths=None) -> RobotSketch:
    """The ground-plane sketch of the robot at named coordinates c (nv,).

    Args:
        robot: the robot model, or a :class:`~dcji_pin.system.System` (then its
            constrained frames are drawn: see the module docstring).
        c: named coordinates (nv,) [m, rad].
        wheel_frames: frame names drawn as wheels; default: the system's constrained
            frames, or, for a robot, every frame whose name contains "wheel" (frames at the
            same place are drawn once).

    Raises:
        FrameNotFound: a name of ``wheel_frames`` is not a frame of the model.
    """
    system = None if isinstance(robot, RobotModel) else robot
    robot = robot if system is None else system.robot
    bars = _bars if _bars is not None else _bar_specs(robot, wheel_frames, system)
    lengths = _lengths if _lengths is not None else {
        fid: _wheel_length(robot, fid) for fid, _ in bars}
    model, data = robot.model, robot.model.createData()
    q = robot.q_from_coordinates(np.asarray(c, dtype=float))
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    origin = [data.oMi[j].translation[:2].copy() for j in range(model.njoints)]  # (2,) each

    # The planar base's translation joints (x, y), when they are joints of their own, have no
    # physical extent: the sketch starts at the joint that carries θ.
    virtual = _virtual_base_joints(robot)
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        if j not in virtual:
            children[model.parents[j]].append(j)

    polygons, segments = [], []
    for j in range(1, model.njoints):
        if j in virtual:
            continue
        kids = children[j]
        if len(kids) >= 3:
            pts = np.array([origin[k] for k in kids])
            centre = pts.mean(axis=0)
            order = np.argsort(np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0]))
            polygons.append(pts[order])
        else:
            segments += [np.array([origin[j], origin[k]]) for k in kids
                         if np.linalg.norm(origin[k] - origin[j]) > _EPS_XY]
        # links: body frames of this joint away from it and from its child joints
        anchors = [origin[j]] + [origin[k] for k in kids]
        ends: list[np.ndarray] = []
        for fid, frame in enumerate(model.frames):
            if frame.parentJoint != j or frame.type != pin.FrameType.BODY:
                continue
            p = data.oMf[fid].translation[:2]
            if min(np.linalg.norm(p - a) for a in anchors + ends) > _EPS_XY:
                ends.append(p.copy())
                segments.append(np.array([origin[j], p]))

    wheels: list[np.ndarray] = []
    centres: list[np.ndarray] = []
    for fid, axis in bars:
        M = data.oMf[fid]
        p = M.translation[:2]
        if any(np.linalg.norm(p - o) <= _EPS_XY for o in centres):
            continue
        if axis is not None:  # along (R axis) × ẑ: across the no-slip or spin axis
            a = M.rotation @ axis
            d = np.array([a[1], -a[0]])
            if np.linalg.norm(d) < 0.5:  # the axis is near vertical: no direction to draw
                continue
            d /= np.linalg.norm(d)
        else:
            x_xy, y_xy = M.rotation[:2, 0], M.rotation[:2, 1]
            if np.linalg.norm(x_xy) >= 0.5:
                d = x_xy / np.linalg.norm(x_xy)
            elif np.linalg.norm(y_xy) >= 0.5:
                d = np.array([-y_xy[1], y_xy[0]]) / np.linalg.norm(y_xy)
            else:  # a wheel frame lying flat: no rolling direction in the ground plane
                continue
        half = 0.5 * lengths[fid] * d
        centres.append(p.copy())
        wheels.append(np.array([p - half, p + half]))
    return RobotSketch(polygons, segments, wheels)


def _draw_robot(ax: Axes, sketch: RobotSketch, color, alpha: float = 1.0) -> None:
    for poly in sketch.polygons:
        ax.add_patch(Polygon(poly, closed=True, facecolor=color, edgecolor=color,
                             alpha=0.35 * alpha, lw=1.2, zorder=3, gid=f"{ROBOT_GID}-body"))
    for seg in sketch.segments:
        ax.plot(seg[:, 0], seg[:, 1], color=LINK_COLOR, lw=1.6, alpha=alpha,
                solid_capstyle="round", zorder=4, gid=f"{ROBOT_GID}-link")
    for bar in sketch.wheels:
        ax.plot(bar[:, 0], bar[:, 1], color=WHEEL_COLOR, lw=3.5, alpha=alpha,
                solid_capstyle="butt", zorder=5, gid=f"{ROBOT_GID}-wheel")


def _instant_indices(t: np.ndarray, instants: int) -> np.ndarray:
    """Sample indices nearest to ``instants`` evenly spaced times from t[0] to t[-1], (k,)."""
    t = np.asarray(t, dtype=float)
    if instants <= 0 or t.size == 0:
        return np.zeros(0, dtype=int)
    if instants == 1:
        return np.array([0])
    wanted = np.linspace(t[0], t[-1], instants)
    right = np.clip(np.searchsorted(t, wanted), 1, t.size - 1) if t.size > 1 else \
        np.zeros(instants, dtype=int)
    left = np.maximum(right - 1, 0)
    nearest = np.where(np.abs(t[left] - wanted) <= np.abs(t[right] - wanted), left, right)
    return np.unique(nearest)


# ----------------------------------------------------------------------------- figures
def plot_xy(trajectories: Mapping[str, Trajectory] | Trajectory,
            robot=None,
            path: str | os.PathLike | None = None,
            instants: int = 5,
            goal: Sequence[float] | np.ndarray | None = None,
            ax: Axes | None = None,
            wheel_frames: Sequence[str] | None = None,
            formats: Sequence[str] = DEFAULT_FORMATS, *,
            obstacles: Sequence = (),
            margin: float = 0.0,
            clearance=None) -> Figure:
    """The base's XY paths, with the robot drawn at several instants along each.

    Args:
        trajectories: {label: trajectory} (or one trajectory, labelled "path"); each needs
            coordinates named x and y.
        robot: the robot to draw (a :class:`~dcji_pin.model.RobotModel`, or a
            :class:`~dcji_pin.system.System`: then every constrained frame is drawn as a
            bar); ``None`` draws the paths only.
        path: output path stem (writes ``<stem>.<format>`` for each of ``formats``), or
            ``None``.
        instants: the number of instants, evenly spaced in time from the first to the last
            sample (each drawn at the nearest sample), at which the robot is drawn on each
            path (0: none).
        goal: the goal, (x [m], y [m]) or (x [m], y [m], θ [rad]), marked with a star (and its
            heading); the straight segment from the start to it is dashed. ``None``: no goal.
        ax: axes to draw into (a new figure otherwise).
        wheel_frames: frames drawn as wheels (see :func:`robot_sketch`).
        formats: the file formats written with ``path`` (``("png",)``: PNG only, fast).
        obstacles: ``Circle`` / ``Polygon`` obstacles (:mod:`dcji_pin.obstacles`), drawn
            filled under the paths; the axes hold the paths and the obstacles.
        margin: the clearance margin [m], drawn as each obstacle's dashed offset outline
            (0: none).
        clearance: the minimum clearance to mark, a
            :class:`~dcji_pin.plots_obstacles.ClearanceMark` (e.g. from
            :func:`~dcji_pin.plots_obstacles.clearance_mark`), a mapping of its fields, a
            sequence of them, or None: a segment from the frame to the obstacle, labelled
            with the value in mm (m from 1 m).

    Returns:
        The figure. Robot artists carry a ``gid`` starting with :data:`ROBOT_GID`; the
        obstacles', the margins' and the marks' are in :mod:`dcji_pin.plots_obstacles`.

    Raises:
        ValueError: ``instants`` < 0, a trajectory without x and y coordinates or with
            other than nv coordinates, a goal that is not (x, y[, θ]), a negative margin,
            or a clearance mark of an obstacle that is not given.
        FrameNotFound: a name of ``wheel_frames`` is not a frame of the model.
    """
    if isinstance(trajectories, Trajectory):
        trajectories = {"path": trajectories}
    if instants < 0:
        raise ValueError(f"instants must be >= 0, got {instants}")
    fig, ax = _new_axes(ax, (6.0, 6.0))
    draw_obstacles(ax, obstacles, margin, clearance)
    system = None if robot is None or isinstance(robot, RobotModel) else robot
    model = robot if system is None else system.robot
    bars = lengths = None
    if model is not None:
        bars = _bar_specs(model, wheel_frames, system)
        lengths = {fid: _wheel_length(model, fid) for fid, _ in bars}
    starts: list[np.ndarray] = []
    for k, (label, traj) in enumerate(trajectories.items()):
        if "x" not in traj.coordinate_names or "y" not in traj.coordinate_names:
            raise ValueError(f"trajectory '{label}' has no x, y coordinates "
                             f"(coordinates: {', '.join(traj.coordinate_names)})")
        xy = traj.xy
        color = f"C{k % 10}"
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.8, label=label, zorder=2, gid="path")
        if len(xy) and not any(np.linalg.norm(xy[0] - s) <= _EPS_XY for s in starts):
            starts.append(xy[0])
        if model is not None:
            if traj.c.shape[1] != model.nv:
                raise ValueError(f"trajectory '{label}' has {traj.c.shape[1]} coordinates, "
                                 f"the robot nv = {model.nv}")
            idx = _instant_indices(traj.t, instants)
            for n, i in enumerate(idx):
                alpha = 0.45 + 0.55 * (n + 1) / len(idx)
                _draw_robot(ax, robot_sketch(model, traj.c[i], _bars=bars, _lengths=lengths),
                            color, alpha)
    for n, s in enumerate(starts):
        ax.plot(*s, "o", color=START_COLOR, ms=8, zorder=6, gid="start",
                label="start" if n == 0 else "_nolegend_")
    if goal is not None:
        g = np.asarray(goal, dtype=float).ravel()
        if g.size < 2 or not np.all(np.isfinite(g)):
            raise ValueError(f"goal must be (x, y[, theta]) and finite, got {goal!r}")
        for n, s in enumerate(starts):
            ax.plot([s[0], g[0]], [s[1], g[1]], "--", color=SEGMENT_COLOR, lw=1.2, zorder=1,
                    label="straight segment" if n == 0 else "_nolegend_", gid="segment")
        ax.plot(g[0], g[1], "*", color=GOAL_COLOR, ms=13, zorder=6, label="goal", gid="goal")
        if g.size >= 3:
            span = max(np.ptp(ax.dataLim.intervalx), np.ptp(ax.dataLim.intervaly), 0.1)
            ax.annotate("", xy=(g[0] + 0.08 * span * np.cos(g[2]),
                                g[1] + 0.08 * span * np.sin(g[2])),
                        xytext=(g[0], g[1]),
                        arrowprops={"arrowstyle": "->", "color": GOAL_COLOR, "lw": 1.5})
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _finish(fig, path, formats)


def _log_label(y: float, _pos=None) -> str:
    """A decade's tick label as plain text, 1e-06 (mathtext costs more than the figure)."""
    return f"{y:.0e}" if y > 0 else ""


def plot_error(errors: Sequence[float] | np.ndarray | Mapping[str, Sequence[float]],
               path: str | os.PathLike | None = None,
               ax: Axes | None = None,
               label: str | None = None,
               formats: Sequence[str] = DEFAULT_FORMATS) -> Figure:
    """The error norm ‖e‖ per iteration, log scale (``formats``: as :func:`plot_xy`).

    Args:
        errors: one series (‖e_k‖ for k = 0, 1, ..., (K,), in the output's units), or
            {label: series} for several.
        path: output path stem, or ``None``.
        ax: axes to draw into (a new figure otherwise).
        label: the legend label of a single series.

    Returns:
        The figure. Non-positive values are left out by the log scale.
    """
    series = dict(errors) if isinstance(errors, Mapping) else {label: errors}
    fig, ax = _new_axes(ax, (6.0, 4.0))
    for name, values in series.items():
        e = np.asarray(values, dtype=float).ravel()
        ax.plot(np.arange(e.size), e, marker=".", label=name)
    _log_per_iteration(ax, "‖e‖")
    if any(name is not None for name in series):
        ax.legend(loc="best", fontsize="small")
    return _finish(fig, path, formats)


def plot_controls(traj: Trajectory, path: str | os.PathLike | None = None,
                  ax: Axes | None = None, formats: Sequence[str] = DEFAULT_FORMATS) -> Figure:
    """The controls u_i(t) against t [s], one line per input (traj.u: (N, m)), each labelled
    with its name (``[[inputs]] name``) — ``formats``: as :func:`plot_xy`."""
    fig, ax = _new_axes(ax, (6.0, 4.0))
    for i in range(traj.u.shape[1]):
        name = traj.input_names[i] if i < len(traj.input_names) else ""
        label = f"u{i + 1}" + (f" ({name})" if name and name != f"u{i + 1}" else "")
        ax.plot(traj.t, traj.u[:, i], label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("u(t)")
    ax.grid(True, alpha=0.3)
    if traj.u.shape[1]:
        ax.legend(loc="best", fontsize="small")
    return _finish(fig, path, formats)


def plot_coordinates(traj: Trajectory, path: str | os.PathLike | None = None,
                     formats: Sequence[str] = DEFAULT_FORMATS) -> Figure:
    """The joint coordinates (all but x, y, θ) and θ against t [s], in two panels
    (``formats``: as :func:`plot_xy`).

    Joint angles are in rad (a prismatic joint's length in m); a panel with nothing to show
    (no joints, or no θ) is left out.
    """
    names = traj.coordinate_names
    joints = [n for n in names if n not in _PLANAR_BASE]
    panels = (["joints"] if joints else []) + (["theta"] if "theta" in names else [])
    fig = Figure(figsize=(6.0, 2.6 * max(len(panels), 1) + 0.6))
    _margins(fig, max(len(panels), 1))
    axes = fig.subplots(max(len(panels), 1), 1, sharex=True, squeeze=False)[:, 0]
    for ax, panel in zip(axes, panels, strict=False):
        if panel == "joints":
            for n in joints:
                ax.plot(traj.t, traj.column(n), label=n)
            ax.set_ylabel("joint coordinates [rad]")
        else:
            ax.plot(traj.t, traj.column("theta"), color="C3", label="theta")
            ax.set_ylabel("θ [rad]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    return _finish(fig, path, formats)


def plot_convergence(errors: Sequence[float] | np.ndarray,
                     sigma_min: Sequence[float] | np.ndarray,
                     path: str | os.PathLike | None = None,
                     label: str | None = None,
                     formats: Sequence[str] = DEFAULT_FORMATS) -> Figure:
    """‖e‖ per iteration beside σ_min of the mobility matrix per iteration (why a plan is
    hard: σ_min falls where the motion nears a singular endogenous configuration).

    Args:
        errors: ‖e_k‖ per iteration, (K,), in the output's units.
        sigma_min: σ_min of the mobility matrix per iteration, (K,) (nan where the scheme
            did not compute it; left out).
        path: output path stem, or ``None``; label: the legend label; formats: as
            :func:`plot_xy`.

    Returns:
        The figure: two axes side by side, both log scale.
    """
    fig = Figure(figsize=(10.0, 4.0))
    _margins(fig)
    ax_e, ax_s = fig.subplots(1, 2)
    plot_error(errors, ax=ax_e, label=label)
    s = np.asarray(sigma_min, dtype=float).ravel()
    it = np.arange(s.size)
    keep = np.isfinite(s) & (s > 0)
    ax_s.plot(it[keep], s[keep], marker=".", color="tab:orange", label=label)
    _log_per_iteration(ax_s, "σ_min of the mobility matrix")
    return _finish(fig, path, formats)


def _log_per_iteration(ax: Axes, ylabel: str) -> None:
    """A log-scale y against integer iterations, with plain labels (no mathtext: fast)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10.0, numticks=8))
    ax.yaxis.set_major_formatter(FuncFormatter(_log_label))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="major", alpha=0.3)
