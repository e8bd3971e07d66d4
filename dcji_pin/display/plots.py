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
(``benchmarks/bench_plots.py``). The robot along a path is drawn from
:func:`dcji_pin.display.sketch.robot_sketch` (its kinematics, projected onto the ground plane).
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from ..motion.trajectory import Trajectory
from ..results.io import atomic_write_bytes
from ..robot.model import RobotModel
from .plots_obstacles import ClearanceMark, clearance_from_report, clearance_mark, draw_obstacles
from .sketch import (
    EPS_XY,
    ROBOT_GID,
    RobotSketch,
    bar_specs,
    constrained_frames,
    draw_robot,
    robot_sketch,
    wheel_length,
)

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

START_COLOR = "tab:green"
GOAL_COLOR = "tab:red"
SEGMENT_COLOR = "0.55"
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
        robot: the robot to draw (a :class:`~dcji_pin.robot.model.RobotModel`, or a
            :class:`~dcji_pin.robot.system.System`: then every constrained frame is drawn as a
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
            :class:`~dcji_pin.display.plots_obstacles.ClearanceMark` (e.g. from
            :func:`~dcji_pin.display.plots_obstacles.clearance_mark`), a mapping of its fields, a
            sequence of them, or None: a segment from the frame to the obstacle, labelled
            with the value in mm (m from 1 m).

    Returns:
        The figure. Robot artists carry a ``gid`` starting with :data:`ROBOT_GID`; the
        obstacles', the margins' and the marks' are in :mod:`dcji_pin.display.plots_obstacles`.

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
        bars = bar_specs(model, wheel_frames, system)
        lengths = {fid: wheel_length(model, fid) for fid, _ in bars}
    starts: list[np.ndarray] = []
    for k, (label, traj) in enumerate(trajectories.items()):
        if "x" not in traj.coordinate_names or "y" not in traj.coordinate_names:
            raise ValueError(f"trajectory '{label}' has no x, y coordinates "
                             f"(coordinates: {', '.join(traj.coordinate_names)})")
        xy = traj.xy
        color = f"C{k % 10}"
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.8, label=label, zorder=2, gid="path")
        if len(xy) and not any(np.linalg.norm(xy[0] - s) <= EPS_XY for s in starts):
            starts.append(xy[0])
        if model is not None:
            if traj.c.shape[1] != model.nv:
                raise ValueError(f"trajectory '{label}' has {traj.c.shape[1]} coordinates, "
                                 f"the robot nv = {model.nv}")
            idx = _instant_indices(traj.t, instants)
            for n, i in enumerate(idx):
                alpha = 0.45 + 0.55 * (n + 1) / len(idx)
                draw_robot(ax, robot_sketch(model, traj.c[i], _bars=bars, _lengths=lengths),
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
