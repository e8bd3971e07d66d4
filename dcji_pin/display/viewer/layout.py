"""What the 3-D scene shows, as numbers: paths, traces, ghosts, goal, obstacles, grid, legend,
camera.

Nothing here talks to meshcat: :func:`layout` turns :class:`Motion` objects into a
:class:`Layout` (world coordinates, z up, metres) that :mod:`dcji_pin.display.viewer.scene` draws.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .camera import ASPECT, CAMERA_FOV, Camera, view_axes
from .solids import OBSTACLE_COLOR, footprint, obstacle_height, unique

if TYPE_CHECKING:
    from ...motion.trajectory import Trajectory
    from ...robot.model import RobotModel

__all__ = [
    "ASPECT",
    "CAMERA_FOV",
    "GOAL_COLOR",
    "PALETTE",
    "START_COLOR",
    "Camera",
    "Goal",
    "Layout",
    "LegendEntry",
    "Motion",
    "MotionLayout",
    "constrained_frames",
    "layout",
    "nice_step",
]

PALETTE = ((0.122, 0.467, 0.706), (1.000, 0.498, 0.055), (0.580, 0.404, 0.741),
           (0.549, 0.337, 0.294), (0.890, 0.467, 0.761), (0.090, 0.745, 0.812),
           (0.737, 0.741, 0.133), (0.498, 0.498, 0.498))
"""Colours of the motions, in order (RGB in [0, 1]): matplotlib's C0, C1, C4..C9, as in the
PNG figures; C2 (green) and C3 (red) are left to the start and the goal."""

START_COLOR = (0.173, 0.627, 0.173)
GOAL_COLOR = (0.839, 0.153, 0.157)


# ----------------------------------------------------------------------------- inputs
@dataclass(frozen=True)
class Goal:
    """The output y_d a motion was planned to reach.

    Attributes:
        kind: "base_pose" (value = (x [m], y [m], θ [rad]) of the planar base) or
            "frame_position" (value = a frame's world position (x, y, z) [m]).
        value: y_d, (3,).
    """

    kind: str
    value: tuple[float, float, float]

    def __post_init__(self):
        if self.kind not in ("base_pose", "frame_position"):
            raise ValueError(f"Goal.kind must be 'base_pose' or 'frame_position', "
                             f"got {self.kind!r}")
        v = np.asarray(self.value, dtype=float).ravel()
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"Goal.value must be 3 finite numbers, got {self.value!r}")
        object.__setattr__(self, "value", tuple(float(x) for x in v))

    @classmethod
    def of_output(cls, system, goal) -> Goal | None:
        """The marker of a system's goal y_d (r,), by its output's kind.

        ``base_pose`` and ``frame_pose`` (x, y, heading) and a ``coordinates`` output that
        starts with x, y, theta give a pose marker from the first three values;
        ``frame_position`` a point. Other outputs (a Python k(q), other coordinates) have no
        marker in the plane: None.
        """
        spec, names = system.output_map.spec, list(system.output_map.names)
        y = tuple(float(v) for v in np.asarray(goal, dtype=float).ravel())
        if spec.type in ("base_pose", "frame_pose") or names[:3] == ["x", "y", "theta"]:
            return cls("base_pose", y[:3])
        if spec.type == "frame_position":
            return cls("frame_position", y)
        return None

    @property
    def position(self) -> np.ndarray:
        """Where the marker stands [m], (3,): (x, y, 0) for a base pose."""
        x, y, z = self.value
        return np.array([x, y, 0.0 if self.kind == "base_pose" else z])


@dataclass(frozen=True)
class Motion:
    """One robot moving along a trajectory, as the scene shows it.

    Attributes:
        robot: the robot model (its URDF's visual geometry is drawn).
        trajectory: the motion, c: (N, nv) in the robot's named coordinates.
        label: the legend's text ("" : "base path").
        goal: the goal marker, or None.
        traced_frames: frames whose ground traces are drawn as thin lines (the wheels:
            :func:`constrained_frames`).
        color: the path's colour (RGB in [0, 1]); None: the next of :data:`PALETTE`. In a
            scene of several motions the robots are tinted in it too.
        obstacles: the problem's obstacles (``Circle`` / ``Polygon`` of
            :mod:`dcji_pin.obstacles`), drawn on the ground; motions that share them show
            them once.
    """

    robot: RobotModel
    trajectory: Trajectory
    label: str = ""
    goal: Goal | None = None
    traced_frames: tuple[str, ...] = ()
    color: tuple[float, float, float] | None = None
    obstacles: tuple = ()

    def __post_init__(self):
        traj, robot = self.trajectory, self.robot
        if traj.c.ndim != 2 or traj.c.shape[1] != robot.nv:
            raise ValueError(f"the trajectory has {np.shape(traj.c)[-1]} coordinates "
                             f"({', '.join(traj.coordinate_names)}), the robot nv = {robot.nv} "
                             f"({', '.join(robot.coordinate_names)})")
        if len(traj.t) == 0 or len(traj.t) != len(traj.c):
            raise ValueError(f"the trajectory needs N >= 1 samples with len(t) = len(c), "
                             f"got {len(traj.t)} times and {len(traj.c)} rows")
        for name in self.traced_frames:
            robot.frame_id(name)  # FrameNotFound lists the valid names
        object.__setattr__(self, "traced_frames", tuple(self.traced_frames))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))

    @classmethod
    def from_plan(cls, result, label: str = "", color=None) -> Motion:
        """A plan's motion: its robot and trajectory, its goal y_d, its wheels traced, its
        problem's obstacles.

        Args:
            result: a :class:`~dcji_pin.planning.planner.PlanResult`.
            label: the legend's text.
            color: the path's colour, or None.
        """
        system = result.problem.system
        goal = Goal.of_output(system, result.problem.goal)
        return cls(system.robot, result.trajectory, label, goal, constrained_frames(system),
                   color, tuple(getattr(result.problem, "obstacles", ())))


def constrained_frames(system) -> tuple[str, ...]:
    """The frames of a system's wheel constraints: no_slip frames and rolling joints' frames."""
    names = []
    for spec in system.constraints.specs:
        name = spec.frame if spec.type == "no_slip" else spec.joint
        if name is not None and name not in names:
            names.append(name)
    return tuple(names)


# ----------------------------------------------------------------------------- the layout
@dataclass(frozen=True)
class LegendEntry:
    """A legend row: a colour swatch of ``kind`` ("path", "start", "goal", "obstacle") and
    its text."""

    text: str
    color: tuple[float, float, float]
    kind: str = "path"


@dataclass
class MotionLayout:
    """One motion's part of the scene.

    Attributes:
        motion: the motion.
        color: its colour (RGB in [0, 1]).
        path: the base's path on the ground [m], (N, 3): the trajectory's (x, y) at every
            sample, z = 0; None when the robot has no x, y coordinates.
        traces: traced frame → its ground trace [m], (N, 3) (z = 0).
        c_start, c_final: the named coordinates of the faint copies (nv,).
        points: frame origins at instants of the motion [m], (K, 3) (what the camera frames).
    """

    motion: Motion
    color: tuple[float, float, float]
    path: np.ndarray | None
    traces: dict[str, np.ndarray]
    c_start: np.ndarray
    c_final: np.ndarray
    points: np.ndarray


@dataclass
class Layout:
    """The whole scene as numbers (world frame, z up) [m].

    Attributes:
        motions: one :class:`MotionLayout` per motion.
        goals: the distinct goals.
        starts: the distinct start positions of the bases on the ground, (k, 3).
        bounds: the bounding box of every frame origin over the motions, the goals and
            the obstacles (their footprints, up to ``obstacle_height``), (2, 3): min, max.
        scale: the scene's size L = the largest side of ``bounds`` (>= 0.05 m).
        grid_step: the ground grid's spacing (1, 2 or 5 times 10^k m, about L / 8).
        grid_lines: the grid's segments, (G, 2, 3).
        lift: the height of paths and markers above the grid (no z-fighting).
        pin_height: the height of a base-pose goal's pin (above every robot, so that the
            robot standing on the goal does not hide it).
        path_width: the base path's ribbon width.
        legend: the legend's rows.
        legend_centre: the legend tile's centre, (3,); it lies flat on the ground.
        legend_size: its (width, height) [m].
        legend_yaw: its rotation about z [rad] (text along the screen's x).
        camera: the initial view.
        obstacles: the motions' obstacles, each once (:mod:`~dcji_pin.display.viewer.solids`).
        obstacle_height: their height h [m] (:func:`~dcji_pin.display.viewer.solids.obstacle_height`).
    """

    motions: list[MotionLayout]
    goals: list[Goal]
    starts: np.ndarray
    bounds: np.ndarray
    scale: float
    grid_step: float
    grid_lines: np.ndarray
    lift: float
    pin_height: float
    path_width: float
    legend: list[LegendEntry]
    legend_centre: np.ndarray
    legend_size: tuple[float, float]
    legend_yaw: float
    camera: Camera
    obstacles: tuple = ()
    obstacle_height: float = 0.0

    @property
    def legend_corners(self) -> np.ndarray:
        """The legend tile's four corners [m], (4, 3)."""
        return _tile_corners(self.legend_centre, self.legend_size, self.legend_yaw)


def _tile_corners(centre: np.ndarray, size: tuple[float, float], yaw: float) -> np.ndarray:
    """Corners (4, 3) of a w x h rectangle on the ground, turned by yaw about z."""
    (w, h), c, s = size, math.cos(yaw), math.sin(yaw)
    ex, ey = np.array([c, s, 0.0]), np.array([-s, c, 0.0])
    return np.array([centre + a * w / 2 * ex + b * h / 2 * ey
                     for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


def nice_step(length: float) -> float:
    """The smallest of 1, 2, 5 times 10^k that is >= length (> 0) [m]."""
    k = math.floor(math.log10(length))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10.0**k >= length * (1 - 1e-12):
            return m * 10.0**k
    return 10.0 ** (k + 1)  # pragma: no cover - the loop ends at 10


def _frame_positions(robot: RobotModel, c: np.ndarray, frames: Sequence[int]) -> np.ndarray:
    """Origins of ``frames`` at each row of c, (N, len(frames), 3) [m]."""
    model, data = robot.model, robot.model.createData()
    out = np.empty((len(c), len(frames), 3))
    for i, ci in enumerate(c):
        pin.framesForwardKinematics(model, data, robot.q_from_coordinates(ci))
        for k, fid in enumerate(frames):
            out[i, k] = data.oMf[fid].translation
    return out


def _motion_layout(motion: Motion, color, samples: int = 40) -> MotionLayout:
    robot, traj = motion.robot, motion.trajectory
    names = list(traj.coordinate_names)
    c = np.asarray(traj.c, dtype=float)
    path = None
    if "x" in names and "y" in names:
        xy = traj.xy
        path = np.column_stack([xy, np.zeros(len(xy))])
    traces: dict[str, np.ndarray] = {}
    if motion.traced_frames:
        ids = [robot.frame_id(n) for n in motion.traced_frames]
        pos = _frame_positions(robot, c, ids)
        for k, name in enumerate(motion.traced_frames):
            traces[name] = np.column_stack([pos[:, k, :2], np.zeros(len(c))])
    idx = np.unique(np.linspace(0, len(c) - 1, max(samples, 2)).round().astype(int))
    points = _frame_positions(robot, c[idx], range(robot.model.nframes)).reshape(-1, 3)
    return MotionLayout(motion, tuple(float(v) for v in color), path, traces,
                        c[0].copy(), c[-1].copy(), points)


def _grid(lo: np.ndarray, hi: np.ndarray, step: float) -> np.ndarray:
    x0, y0 = (math.floor(v / step - 1e-9) * step for v in lo[:2])
    x1, y1 = (math.ceil(v / step + 1e-9) * step for v in hi[:2])
    xs = np.arange(round((x1 - x0) / step) + 1) * step + x0
    ys = np.arange(round((y1 - y0) / step) + 1) * step + y0
    lines = [((x, y0, 0.0), (x, y1, 0.0)) for x in xs]
    lines += [((x0, y, 0.0), (x1, y, 0.0)) for y in ys]
    return np.array(lines, dtype=float)


def layout(motions: Sequence[Motion], camera: Camera | None = None, elevation: float = 55.0,
           azimuth: float = -90.0) -> Layout:
    """Lay out the scene of one or several motions.

    Args:
        motions: the motions (at least one).
        camera: the view; None frames everything (:meth:`Camera.framing`) from
            (elevation, azimuth).
        elevation, azimuth: the default camera's direction [deg].

    Raises:
        ValueError: no motion.
    """
    motions = list(motions)
    if not motions:
        raise ValueError("the scene needs at least one motion")
    palette = iter(PALETTE * (len(motions) // len(PALETTE) + 1))
    parts = [_motion_layout(m, m.color if m.color is not None else next(palette))
             for m in motions]
    goals: list[Goal] = []
    for m in motions:
        if m.goal is not None and m.goal not in goals:
            goals.append(m.goal)
    starts: list[np.ndarray] = []
    for p in parts:
        if p.path is not None and not any(np.allclose(p.path[0], s, atol=1e-6) for s in starts):
            starts.append(p.path[0])

    pts = np.vstack([p.points for p in parts] + [g.position[None] for g in goals])
    obstacles = unique(o for m in motions for o in m.obstacles)
    height = 0.0
    if obstacles:  # their footprints on the ground, then their tops at the scene's scale
        ground = np.vstack([footprint(o) for o in obstacles])
        ground = np.column_stack([ground, np.zeros(len(ground))])
        both = np.vstack([pts, ground])
        height = obstacle_height(max(float(pts[:, 2].max()), 0.0),
                                 max(float(np.max(np.ptp(both, axis=0))), 0.05))
        pts = np.vstack([both, ground + np.array([0.0, 0.0, height])])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    scale = max(float(np.max(hi - lo)), 0.05)
    lift = 0.002 * scale
    pin_height = max(float(hi[2]), 0.0) + 0.12 * scale
    pins = [np.r_[g.position[:2], pin_height] for g in goals if g.kind == "base_pose"]
    pts = np.vstack([pts, *pins]) if pins else pts

    # the legend: flat on the ground, below-left of everything as the camera sees it
    legend = [LegendEntry(p.motion.label or "base path", p.color) for p in parts]
    if starts:
        legend.append(LegendEntry("start", START_COLOR, "start"))
    if goals:
        legend.append(LegendEntry("goal", GOAL_COLOR, "goal"))
    if obstacles:
        legend.append(LegendEntry("obstacle" if len(obstacles) == 1 else "obstacles",
                                  OBSTACLE_COLOR, "obstacle"))
    row = 0.05 * scale
    chars = max(len(e.text) for e in legend)
    size = (row * (2.2 + 0.55 * chars), row * (len(legend) + 0.6))
    _, r, _ = view_axes(elevation, azimuth)
    away = np.array([-r[1], r[0], 0.0])  # on the ground, away from the eye
    a, b = pts @ r, pts @ away
    centre = ((a.min() + size[0] / 2) * r + (b.min() - 0.5 * row - size[1] / 2) * away
              + np.array([0.0, 0.0, lift]))
    yaw = math.atan2(r[1], r[0])
    corners = _tile_corners(centre, size, yaw)

    ground = np.vstack([pts, corners])
    step = nice_step(scale / 8)
    grid = _grid(ground.min(axis=0) - step, ground.max(axis=0) + step, step)
    if camera is None:  # everything, and its shadow on the ground
        camera = Camera.framing(np.vstack([ground, pts * [1, 1, 0]]), elevation, azimuth)
    return Layout(parts, goals, np.array(starts).reshape(-1, 3), np.array([lo, hi]), scale,
                  step, grid, lift, pin_height, scale / 100, legend, centre, size, yaw, camera,
                  obstacles, height)
