"""Obstacles in the XY figure: the shapes, their clearance margin, the path's minimum clearance.

:func:`~dcji_pin.display.plots.plot_xy` draws through :func:`draw_obstacles`. The obstacles are the
planar shapes of :mod:`dcji_pin.obstacles` (``Circle(center, radius)``, the convex
counter-clockwise ``Polygon(vertices)``) in the world XY plane [m]. Each is drawn filled and
semi-transparent with a solid edge. With a margin m > 0, its offset outline (the points at
distance m from the shape: a circle of radius r + m, a polygon with rounded corners) is
dashed. A :class:`ClearanceMark` is a short segment from a robot frame to the nearest point
of an obstacle, labelled with the clearance.

Artists carry a ``gid`` (:data:`OBSTACLE_GID`, :data:`MARGIN_GID`, :data:`CLEARANCE_GID`), so
that a caller finds them in ``ax.patches`` / ``ax.lines`` / ``ax.texts``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Polygon as PolygonPatch

from ..obstacles import BASE_FRAME

__all__ = [
    "CLEARANCE_GID",
    "MARGIN_GID",
    "OBSTACLE_GID",
    "ClearanceMark",
    "clearance_from_report",
    "clearance_mark",
    "draw_obstacles",
    "format_clearance",
    "nearest_point",
    "offset_outline",
]

OBSTACLE_GID = "obstacle"
MARGIN_GID = "obstacle-margin"
CLEARANCE_GID = "clearance"

OBSTACLE_COLOR = (0.55, 0.42, 0.36)
"""A muted brown (RGB in [0, 1]): the obstacles' edge; their face is it at alpha 0.35."""
CLEARANCE_COLOR = "tab:purple"
_ARC_STEP = math.radians(10.0)  # the rounded corners of a polygon's margin, every 10°


def _is_circle(obstacle) -> bool:
    return hasattr(obstacle, "radius") and hasattr(obstacle, "center")


def _vertices_ccw(obstacle) -> np.ndarray:
    """The polygon's vertices (k, 2) [m], counter-clockwise (reversed if given clockwise)."""
    V = np.asarray(obstacle.vertices, dtype=float).reshape(-1, 2)
    area2 = np.sum(V[:, 0] * np.roll(V[:, 1], -1) - np.roll(V[:, 0], -1) * V[:, 1])
    return V[::-1] if area2 < 0 else V


def nearest_point(obstacle, p) -> np.ndarray:
    """The point of the obstacle's boundary nearest to p (2,) [m], (2,).

    A circle: c + r (p - c) / ‖p - c‖ (c + (r, 0) when p = c); a polygon: the nearest point
    of its edges (for p inside, too: the boundary point that the clearance is measured to).
    """
    p = np.asarray(p, dtype=float).ravel()[:2]
    if _is_circle(obstacle):
        c = np.asarray(obstacle.center, dtype=float)
        d = p - c
        n = float(np.linalg.norm(d))
        direction = d / n if n > 1e-12 else np.array([1.0, 0.0])
        return c + float(obstacle.radius) * direction
    V = _vertices_ccw(obstacle)
    a, b = V, np.roll(V, -1, axis=0)
    e = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, e) / np.maximum(np.einsum("ij,ij->i", e, e),
                                                               1e-300), 0.0, 1.0)
    candidates = a + t[:, None] * e
    return candidates[np.argmin(np.linalg.norm(candidates - p, axis=1))]


def offset_outline(obstacle, margin: float) -> np.ndarray | None:
    """The closed outline (k, 2) [m] of the points at distance ``margin`` > 0 outside a polygon:
    each edge moved out along its normal, joined by arcs of radius ``margin`` about the
    vertices (the Minkowski sum with a disc). None for margin <= 0."""
    if margin <= 0:
        return None
    V = _vertices_ccw(obstacle)
    e = np.roll(V, -1, axis=0) - V
    normals = np.column_stack([e[:, 1], -e[:, 0]]) / np.linalg.norm(e, axis=1)[:, None]
    points = []
    for i, v in enumerate(V):
        a0 = math.atan2(*normals[i - 1][::-1])  # the edge arriving at v
        sweep = (math.atan2(*normals[i][::-1]) - a0) % (2 * math.pi)  # to the edge leaving v
        k = max(math.ceil(sweep / _ARC_STEP), 1)
        for a in a0 + sweep * np.arange(k + 1) / k:
            points.append(v + margin * np.array([math.cos(a), math.sin(a)]))
    return np.array(points)


def format_clearance(value: float) -> str:
    """A clearance [m] as text: in mm below 1 m (``12.3 mm``), else in m (``1.234 m``)."""
    return f"{value * 1e3:.1f} mm" if abs(value) < 1.0 else f"{value:.3f} m"


@dataclass(frozen=True)
class ClearanceMark:
    """Where a path comes closest to an obstacle, as :func:`~dcji_pin.display.plots.plot_xy` marks it.

    Attributes:
        point: the robot frame's position (x, y) [m] at the closest instant.
        obstacle: the index of the obstacle in the ``obstacles`` drawn.
        value: the clearance there [m] (the distance to the obstacle minus ``radius``;
            negative: a collision), written on the mark.
        frame: the frame's name, for the label ("" : none).
        radius: the radius kept clear about the frame [m] (a dotted circle; 0: none).
    """

    point: tuple[float, float]
    obstacle: int
    value: float
    frame: str = ""
    radius: float = 0.0

    @classmethod
    def from_dict(cls, data: Mapping) -> ClearanceMark:
        """A mark from a mapping with the attributes' names as keys."""
        return cls(tuple(float(v) for v in np.asarray(data["point"], dtype=float)[:2]),
                   int(data["obstacle"]), float(data["value"]), str(data.get("frame", "")),
                   float(data.get("radius", 0.0)))


def _frame_xy(robot, c: np.ndarray, frames) -> list[np.ndarray]:
    """World XY (N, 2) [m] of each (name, radius, offset) disc's centre at every row of c.

    ``"base"`` is the planar base's frame ``base_mount``, as for the planner's clearance
    discs (:class:`~dcji_pin.obstacles.ClearanceFrame`).
    """
    model, data = robot.model, robot.model.createData()
    ids = [robot.frame_id("base_mount" if name == BASE_FRAME and model.existFrame("base_mount")
                          else name) for name, _, _ in frames]
    offsets = [np.asarray(o, dtype=float) for _, _, o in frames]
    out = [np.empty((len(c), 2)) for _ in frames]
    for k, ck in enumerate(np.asarray(c, dtype=float)):
        pin.framesForwardKinematics(model, data, robot.q_from_coordinates(ck))
        for xy, fid, o in zip(out, ids, offsets, strict=True):
            xy[k] = data.oMf[fid].act(o)[:2]
    return out


def _discs(frames) -> list[tuple[str, float, tuple]]:
    """(name, radius, offset) of each disc: from {name: radius} or ClearanceFrame-likes."""
    if isinstance(frames, Mapping):
        return [(str(n), float(r), (0.0, 0.0, 0.0)) for n, r in frames.items()]
    return [(f.frame, float(f.radius), tuple(getattr(f, "offset", (0.0, 0.0, 0.0))))
            for f in frames]


def clearance_mark(obstacles: Sequence, traj, robot=None, frames=None,
                   radius: float = 0.0) -> ClearanceMark | None:
    """The minimum clearance over a trajectory's samples, as a :class:`ClearanceMark`.

    The clearance of a disc of radius ρ to obstacle o at sample k is
    o.signed_distance(p_k) - ρ, p_k the disc's centre (x, y) [m] at c_k; the mark is at the
    least over the samples, the discs and the obstacles.

    Args:
        obstacles: the obstacles (``Circle`` / ``Polygon``).
        traj: the trajectory, c: (N, nv).
        robot: a :class:`~dcji_pin.robot.model.RobotModel` or a system (its ``robot``), needed
            with ``frames``.
        frames: the discs kept clear: {frame name: radius ρ [m]}, or
            :class:`~dcji_pin.obstacles.ClearanceFrame` objects (frame, radius, offset:
            ``problem.clearance_frames``; ``"base"`` is the base's ``base_mount``); None:
            the base's (x, y) coordinates (``traj.xy``) with ``radius``.
        radius: ρ of the base [m] when ``frames`` is None.

    Returns:
        The mark, or None without obstacles.
    """
    obstacles = tuple(obstacles)
    if not obstacles:
        return None
    if frames is None:
        points = [("", np.asarray(traj.xy, dtype=float), float(radius))]
    else:
        if robot is None:
            raise ValueError("clearance_mark: frames need a robot")
        discs = _discs(frames)
        xy = _frame_xy(getattr(robot, "robot", robot), traj.c, discs)
        points = [(name, p, rho) for (name, rho, _), p in zip(discs, xy, strict=True)]
    best = None
    for name, p, rho in points:
        for i, obstacle in enumerate(obstacles):
            d = np.asarray(obstacle.signed_distance(p), dtype=float).ravel() - rho
            k = int(np.argmin(d))
            if best is None or d[k] < best.value:
                best = ClearanceMark((float(p[k, 0]), float(p[k, 1])), i, float(d[k]), name, rho)
    return best


def clearance_from_report(entries: Sequence[Mapping], obstacles: Sequence, traj,
                          robot) -> ClearanceMark | None:
    """The mark of the least clearance a constraint report records (``results.json``'s
    constraints: :func:`dcji_pin.planning.state_constraints.report.report`).

    Of the entries of kind ``"clearance"``, the one of least ``min_clearance`` [m] gives the
    value, the obstacle (its dict form, matched in ``obstacles``, or its index), the disc
    (``frame``, ``radius``, ``offset``) and the time ``t`` [s]; the mark stands at the disc's
    centre at c(t), c interpolated linearly in the trajectory's samples.

    Returns:
        The mark, or None when no entry is a clearance.

    Raises:
        ValueError: the entry's obstacle is not one of ``obstacles``.
    """
    from ..obstacles import obstacle_from_dict

    clearances = [e for e in entries if e.get("kind") == "clearance"]
    if not clearances:
        return None
    worst = min(clearances, key=lambda e: float(e["min_clearance"]))
    obstacles = tuple(obstacles)
    ref = worst["obstacle"]
    if isinstance(ref, int):
        index = ref
    else:
        target = obstacle_from_dict(ref) if isinstance(ref, Mapping) else ref
        matches = [i for i, o in enumerate(obstacles) if o == target]
        if not matches:
            raise ValueError(f"the report's obstacle {ref!r} is not one of the obstacles drawn")
        index = matches[0]
    t = np.asarray(traj.t, dtype=float)
    c = np.array([[np.interp(float(worst["t"]), t, col) for col in np.asarray(traj.c).T]])
    disc = (str(worst.get("frame", BASE_FRAME)), float(worst.get("radius", 0.0)),
            tuple(worst.get("offset", (0.0, 0.0, 0.0))))
    (p,) = _frame_xy(getattr(robot, "robot", robot), c, [disc])[0]
    return ClearanceMark((float(p[0]), float(p[1])), index, float(worst["min_clearance"]),
                         disc[0], disc[1])


def _as_marks(clearance) -> list[ClearanceMark]:
    if clearance is None:
        return []
    if isinstance(clearance, (ClearanceMark, Mapping)):
        clearance = [clearance]
    return [m if isinstance(m, ClearanceMark) else ClearanceMark.from_dict(m) for m in clearance]


def draw_obstacles(ax: Axes, obstacles: Sequence, margin: float = 0.0, clearance=None) -> None:
    """Draw the obstacles (filled, semi-transparent, with an edge), their margin outline
    (dashed, for margin > 0 [m]) and the clearance marks into ``ax``; the axes' data limits
    grow to hold them all.

    Args:
        ax: the axes.
        obstacles: ``Circle`` / ``Polygon`` objects (see the module docstring).
        margin: the clearance margin [m] drawn as an offset outline (0: none).
        clearance: a :class:`ClearanceMark` (or a mapping of its fields), a sequence of
            them, or None.

    Raises:
        ValueError: a mark names an obstacle that is not drawn, or the margin is negative
            or not finite.
    """
    obstacles = tuple(obstacles)
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a finite number >= 0 [m], got {margin!r}")
    face, edge = (*OBSTACLE_COLOR, 0.35), (*OBSTACLE_COLOR, 1.0)
    for i, obstacle in enumerate(obstacles):
        label = "obstacle" if i == 0 else "_nolegend_"
        style = {"facecolor": face, "edgecolor": edge, "lw": 1.4, "zorder": 1.5,
                 "gid": OBSTACLE_GID, "label": label}
        dashed = {"fill": False, "edgecolor": edge, "lw": 1.0, "linestyle": "--",
                  "zorder": 1.6, "gid": MARGIN_GID,
                  "label": f"margin {format_clearance(margin)}" if i == 0 else "_nolegend_"}
        if _is_circle(obstacle):
            centre, r = tuple(float(v) for v in obstacle.center), float(obstacle.radius)
            ax.add_patch(CirclePatch(centre, r, **style))
            if margin > 0:
                ax.add_patch(CirclePatch(centre, r + margin, **dashed))
        else:
            ax.add_patch(PolygonPatch(np.asarray(obstacle.vertices, dtype=float), closed=True,
                                      **style))
            outline = offset_outline(obstacle, margin)
            if outline is not None:
                ax.add_patch(PolygonPatch(outline, closed=True, **dashed))
    for n, mark in enumerate(_as_marks(clearance)):
        if not 0 <= mark.obstacle < len(obstacles):
            raise ValueError(f"the clearance mark names obstacle {mark.obstacle}, but "
                             f"{len(obstacles)} obstacles are drawn")
        p = np.asarray(mark.point, dtype=float)
        q = nearest_point(obstacles[mark.obstacle], p)
        text = (f"{mark.frame}: " if mark.frame else "") + format_clearance(mark.value)
        ax.plot([p[0], q[0]], [p[1], q[1]], "-", color=CLEARANCE_COLOR, lw=1.6, zorder=7,
                marker="o", ms=3.5, gid=CLEARANCE_GID,
                label="min clearance" if n == 0 else "_nolegend_")
        if mark.radius > 0:
            ax.add_patch(CirclePatch(tuple(p), mark.radius, fill=False, lw=1.0, linestyle=":",
                                     edgecolor=CLEARANCE_COLOR, zorder=7,
                                     gid=f"{CLEARANCE_GID}-frame"))
        mid = 0.5 * (p + q)
        ax.annotate(text, xy=tuple(mid), xytext=(4, 4), textcoords="offset points",
                    fontsize="small", color=CLEARANCE_COLOR, zorder=8, gid=CLEARANCE_GID,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none",
                          "alpha": 0.75})
